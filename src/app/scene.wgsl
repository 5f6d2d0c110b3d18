// The viewport's scene: a body skinned on the GPU (linear blend skinning) and a floor with a
// grid and a soft contact shadow under the joints.

struct Frame {
    view_proj: mat4x4<f32>,
    // xyz: camera position; w: exponent that encodes the output (1/2.2 for a non-sRGB target).
    eye: vec4<f32>,
    body_color: vec4<f32>,
    background: vec4<f32>,
    skin: array<mat4x4<f32>, 24>,
    // xyz: joint world position.
    joints: array<vec4<f32>, 24>,
};

@group(0) @binding(0) var<uniform> frame: Frame;

fn encode(c: vec3<f32>) -> vec3<f32> {
    return pow(max(c, vec3<f32>(0.0)), vec3<f32>(frame.eye.w));
}

struct BodyIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) joints: vec4<f32>,
    @location(3) weights: vec4<f32>,
};

struct BodyOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
};

@vertex
fn vs_body(v: BodyIn) -> BodyOut {
    let j = vec4<u32>(v.joints + vec4<f32>(0.5));
    let m = frame.skin[j.x] * v.weights.x + frame.skin[j.y] * v.weights.y
          + frame.skin[j.z] * v.weights.z + frame.skin[j.w] * v.weights.w;
    let world = m * vec4<f32>(v.position, 1.0);
    var out: BodyOut;
    out.clip = frame.view_proj * world;
    out.world = world.xyz;
    out.normal = (m * vec4<f32>(v.normal, 0.0)).xyz;
    return out;
}

@fragment
fn fs_body(i: BodyOut) -> @location(0) vec4<f32> {
    let view = normalize(frame.eye.xyz - i.world);
    var n = normalize(i.normal);
    if (dot(n, view) < 0.0) {
        n = -n;
    }
    let key = normalize(vec3<f32>(0.35, 0.85, 0.45));
    let fill = normalize(vec3<f32>(-0.6, 0.3, -0.5));
    let diffuse = max(dot(n, key), 0.0) * 0.7 + max(dot(n, fill), 0.0) * 0.15;
    let sky = 0.5 + 0.5 * n.y;
    let rim = pow(1.0 - max(dot(n, view), 0.0), 3.0) * 0.25;
    let c = frame.body_color.rgb * (0.2 + 0.18 * sky + diffuse) + vec3<f32>(rim);
    return vec4<f32>(encode(c), 1.0);
}

struct GroundOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
};

@vertex
fn vs_ground(@location(0) position: vec3<f32>) -> GroundOut {
    var out: GroundOut;
    out.clip = frame.view_proj * vec4<f32>(position, 1.0);
    out.world = position;
    return out;
}

fn grid_line(p: vec2<f32>, spacing: f32) -> f32 {
    let q = p / spacing;
    let w = fwidth(q);
    let g = abs(fract(q - 0.5) - 0.5) / max(w, vec2<f32>(1e-4));
    return 1.0 - min(min(g.x, g.y), 1.0);
}

@fragment
fn fs_ground(i: GroundOut) -> @location(0) vec4<f32> {
    let p = i.world.xz;
    var shadow = 0.0;
    for (var k = 0u; k < 24u; k = k + 1u) {
        let jp = frame.joints[k].xyz;
        let h = max(jp.y, 0.0);
        let r = 0.12 + 0.35 * h;
        let d = p - jp.xz;
        shadow = shadow + exp(-dot(d, d) / (r * r)) * clamp(1.0 - h / 1.2, 0.0, 1.0) * 0.22;
    }
    shadow = min(shadow, 1.0);
    let grid = max(grid_line(p, 1.0), grid_line(p, 0.25) * 0.35);
    var c = mix(vec3<f32>(0.30), vec3<f32>(0.46), grid);
    c = c * (1.0 - 0.55 * shadow);
    // The floor fades into the background with distance.
    let fade = exp(-dot(p, p) / 60.0);
    let out = mix(frame.background.rgb, c, fade);
    return vec4<f32>(encode(out), 1.0);
}
