//! Offscreen pictures of bodies for the docs: a small CPU rasteriser (z-buffer, Lambert light,
//! floor grid, contact shadow) that writes PNG. Native only; the app draws on the GPU.

use std::path::Path;

use glam::{Vec3, Vec4, Vec4Swizzles};

use crate::figures::camera::OrbitCamera;
use crate::motion::body::Body;
use crate::motion::kinematics::{Pose, forward};

pub struct Image {
    pub width: usize,
    pub height: usize,
    pub rgb: Vec<[u8; 3]>,
}

const SKIN: Vec3 = Vec3::new(0.80, 0.62, 0.52);
const LIGHT: Vec3 = Vec3::new(0.35, 0.85, 0.45);

fn background(v: f32) -> Vec3 {
    Vec3::new(0.17, 0.18, 0.21).lerp(Vec3::new(0.30, 0.32, 0.36), v)
}

/// Floor and sky as seen by `camera`, and the floor's depth: a ray through each pixel, the
/// floor darkened under `joints`.
fn backdrop(camera: &OrbitCamera, joints: &[Vec3], width: usize, height: usize) -> (Vec<[u8; 3]>, Vec<f32>) {
    let vp = camera.view_proj(width as f32 / height as f32);
    let inv = vp.inverse();
    let eye = camera.eye();
    let mut depth = vec![f32::INFINITY; width * height];
    let mut rgb = vec![[0u8; 3]; width * height];
    for y in 0..height {
        for x in 0..width {
            let ndc = Vec3::new(
                (x as f32 + 0.5) / width as f32 * 2.0 - 1.0,
                1.0 - (y as f32 + 0.5) / height as f32 * 2.0,
                1.0,
            );
            let far = inv.project_point3(ndc);
            let dir = (far - eye).normalize();
            let mut c = background(1.0 - y as f32 / height as f32);
            if dir.y < -1e-4 {
                let t = -eye.y / dir.y;
                let p = eye + dir * t;
                let grid = grid_line(p.x).max(grid_line(p.z));
                let fade = (-(p.x * p.x + p.z * p.z) / 40.0).exp();
                let mut floor = Vec3::splat(0.36).lerp(Vec3::splat(0.5), grid * fade);
                floor *= 1.0 - 0.55 * contact_shadow(p, joints);
                c = c.lerp(floor, fade.max(0.15));
                let clip = vp * p.extend(1.0);
                depth[y * width + x] = clip.z / clip.w;
            }
            rgb[y * width + x] = to_u8(c);
        }
    }
    (rgb, depth)
}

/// A skeleton drawn as bones (lines from each joint to its parent) over the floor, as seen by
/// `camera`: what a motion file draws before it is put on a body.
pub fn skeleton(joints: &[Vec3], parents: &[Option<usize>], camera: &OrbitCamera, width: usize, height: usize) -> Image {
    let (mut rgb, _) = backdrop(camera, joints, width, height);
    let vp = camera.view_proj(width as f32 / height as f32);
    let screen = |p: Vec3| {
        let c = vp * p.extend(1.0);
        (c.w > 0.0).then(|| ((c.x / c.w + 1.0) * 0.5 * width as f32, (1.0 - c.y / c.w) * 0.5 * height as f32))
    };
    let mut dot = |x: f32, y: f32, r: f32, c: [u8; 3]| {
        let (x0, x1) = ((x - r).floor().max(0.0) as usize, ((x + r).ceil() as usize).min(width - 1));
        let (y0, y1) = ((y - r).floor().max(0.0) as usize, ((y + r).ceil() as usize).min(height - 1));
        for py in y0..=y1 {
            for px in x0..=x1 {
                if (px as f32 + 0.5 - x).powi(2) + (py as f32 + 0.5 - y).powi(2) <= r * r {
                    rgb[py * width + px] = c;
                }
            }
        }
    };
    const BONE: [u8; 3] = [235, 196, 120];
    for (j, p) in parents.iter().enumerate() {
        let (Some(p), Some(a)) = (p, screen(joints[j])) else { continue };
        let Some(b) = screen(joints[*p]) else { continue };
        let steps = ((a.0 - b.0).hypot(a.1 - b.1).ceil() as usize).clamp(1, 4 * (width + height));
        for s in 0..=steps {
            let t = s as f32 / steps as f32;
            dot(b.0 + (a.0 - b.0) * t, b.1 + (a.1 - b.1) * t, 1.6, BONE);
        }
    }
    for p in joints {
        if let Some((x, y)) = screen(*p) {
            dot(x, y, 2.6, [250, 250, 250]);
        }
    }
    Image { width, height, rgb }
}

/// Renders `body` in `pose` as seen by `camera`.
pub fn render(body: &Body, pose: &Pose, camera: &OrbitCamera, width: usize, height: usize) -> Image {
    let fk = forward(&body.rest, pose);
    let (pos, nrm) = body.skin(&fk);
    let vp = camera.view_proj(width as f32 / height as f32);
    let eye = camera.eye();
    let (mut rgb, mut depth) = backdrop(camera, &fk.positions, width, height);

    let screen: Vec<Vec4> = pos
        .iter()
        .map(|p| {
            let c = vp * p.extend(1.0);
            let n = c.xyz() / c.w;
            Vec4::new((n.x + 1.0) * 0.5 * width as f32, (1.0 - n.y) * 0.5 * height as f32, n.z, c.w)
        })
        .collect();
    for tri in body.indices.chunks_exact(3) {
        let [a, b, c] = [tri[0] as usize, tri[1] as usize, tri[2] as usize];
        let (pa, pb, pc) = (screen[a], screen[b], screen[c]);
        if pa.w <= 0.0 || pb.w <= 0.0 || pc.w <= 0.0 {
            continue;
        }
        let area = edge(pa, pb, pc);
        if area.abs() < 1e-9 {
            continue;
        }
        let minx = pa.x.min(pb.x).min(pc.x).floor().max(0.0) as usize;
        let maxx = (pa.x.max(pb.x).max(pc.x).ceil() as usize).min(width - 1);
        let miny = pa.y.min(pb.y).min(pc.y).floor().max(0.0) as usize;
        let maxy = (pa.y.max(pb.y).max(pc.y).ceil() as usize).min(height - 1);
        for y in miny..=maxy {
            for x in minx..=maxx {
                let p = Vec4::new(x as f32 + 0.5, y as f32 + 0.5, 0.0, 0.0);
                let (w0, w1, w2) = (edge(pb, pc, p) / area, edge(pc, pa, p) / area, edge(pa, pb, p) / area);
                if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                    continue;
                }
                let z = w0 * pa.z + w1 * pb.z + w2 * pc.z;
                let i = y * width + x;
                if z >= depth[i] {
                    continue;
                }
                depth[i] = z;
                let n = (nrm[a] * w0 + nrm[b] * w1 + nrm[c] * w2).normalize_or_zero();
                let world = pos[a] * w0 + pos[b] * w1 + pos[c] * w2;
                let view = (eye - world).normalize();
                let n = if n.dot(view) < 0.0 { -n } else { n };
                let diffuse = n.dot(LIGHT.normalize()).max(0.0);
                let rim = (1.0 - n.dot(view).max(0.0)).powi(3) * 0.25;
                let sky = 0.5 + 0.5 * n.y;
                rgb[i] = to_u8(SKIN * (0.22 + 0.18 * sky + 0.7 * diffuse) + Vec3::splat(rim));
            }
        }
    }
    Image { width, height, rgb }
}

fn edge(a: Vec4, b: Vec4, p: Vec4) -> f32 {
    (b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x)
}

fn grid_line(v: f32) -> f32 {
    let d = (v - v.round()).abs();
    (1.0 - d / 0.012).clamp(0.0, 1.0)
}

/// Darkening under the body: each joint near the floor casts a soft blob, as the app does.
pub fn contact_shadow(p: Vec3, joints: &[Vec3]) -> f32 {
    let mut s = 0.0f32;
    for j in joints {
        let h = j.y.max(0.0);
        let r = 0.12 + 0.35 * h;
        let d2 = (p.x - j.x).powi(2) + (p.z - j.z).powi(2);
        s += (-d2 / (r * r)).exp() * (1.0 - h / 1.2).clamp(0.0, 1.0) * 0.22;
    }
    s.min(1.0)
}

fn to_u8(c: Vec3) -> [u8; 3] {
    let s = |v: f32| (v.clamp(0.0, 1.0).powf(1.0 / 2.2) * 255.0 + 0.5) as u8;
    [s(c.x), s(c.y), s(c.z)]
}

/// Lays panels out in a grid, left to right, top to bottom.
pub fn sheet(panels: &[Image], cols: usize) -> Image {
    let (w, h) = (panels[0].width, panels[0].height);
    let rows = panels.len().div_ceil(cols);
    let mut out = Image { width: w * cols, height: h * rows, rgb: vec![[20, 20, 24]; w * cols * h * rows] };
    for (k, p) in panels.iter().enumerate() {
        let (ox, oy) = ((k % cols) * w, (k / cols) * h);
        for y in 0..h {
            let dst = (oy + y) * out.width + ox;
            out.rgb[dst..dst + w].copy_from_slice(&p.rgb[y * w..(y + 1) * w]);
        }
    }
    out
}

/// Frames of a clip side by side, every `step` frames, each framed on the body.
pub fn film_strip(
    body: &Body,
    clip: &crate::motion::clip::Clip,
    frames: &[usize],
    yaw: f32,
    size: (usize, usize),
) -> Image {
    let panels: Vec<Image> = frames
        .iter()
        .map(|&f| {
            let pose = clip.frame(f);
            let pelvis = forward(&body.rest, &pose).positions[0];
            let cam = OrbitCamera {
                yaw,
                pitch: 0.25,
                distance: 3.4,
                target: Vec3::new(pelvis.x, 0.7, pelvis.z),
                follow: false,
            };
            render(body, &pose, &cam, size.0, size.1)
        })
        .collect();
    sheet(&panels, panels.len())
}

/// Writes an image as an 8-bit RGB PNG, making the folder if needed.
pub fn write_png(img: &Image, path: &Path) -> Result<(), crate::error::IoError> {
    let written = (|| -> std::io::Result<()> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)?;
        }
        let file = std::io::BufWriter::new(std::fs::File::create(path)?);
        let mut enc = png::Encoder::new(file, img.width as u32, img.height as u32);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut w = enc.write_header().map_err(std::io::Error::other)?;
        w.write_image_data(img.rgb.as_flattened()).map_err(std::io::Error::other)?;
        Ok(())
    })();
    written.map_err(|e| crate::error::IoError::new(path, e))
}

/// `count` frame indices spread evenly over `start..start + len`, first and last included.
pub fn spread(start: usize, len: usize, count: usize) -> Vec<usize> {
    (0..count).map(|i| start + i * len.saturating_sub(1) / count.saturating_sub(1).max(1)).collect()
}

/// A film strip of `count` frames spread over one phase of a clip (the whole clip if it has no
/// such phase), as the contact sheets show it.
pub fn phase_strip(body: &Body, clip: &crate::motion::clip::Clip, phase: &str, count: usize) -> Image {
    let (start, end) =
        clip.phases.iter().find(|s| s.phase == phase).map_or((0, clip.frame_count()), |s| (s.start, s.end));
    film_strip(body, clip, &spread(start, end - start, count), 1.1, (110, 150))
}

/// Both bodies at rest and in a strong pose, from the front and the side (docs/bodies.png).
pub fn bodies_figure(bodies: &[Body]) -> Image {
    let mut panels = Vec::new();
    for body in bodies {
        for mut pose in [Pose::rest(), crate::motion::demo::strong_pose()] {
            crate::motion::demo::rest_on_floor(&body.rest, &mut pose);
            for yaw in [0.0f32, 1.2] {
                let cam = OrbitCamera {
                    yaw,
                    pitch: 0.12,
                    distance: 3.6,
                    target: Vec3::new(0.0, 0.85, 0.0),
                    follow: false,
                };
                panels.push(render(body, &pose, &cam, 360, 480));
            }
        }
    }
    sheet(&panels, 4)
}
