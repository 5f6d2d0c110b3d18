//! The 3D viewport: GPU resources (pipelines, body meshes, the per-frame uniforms) owned by an
//! egui_wgpu paint callback, as in egui's custom3d_wgpu demo.

use std::collections::HashMap;

use bytemuck::{Pod, Zeroable};
use eframe::egui_wgpu::{self, CallbackTrait, wgpu};
use glam::{Mat4, Vec3};
use wgpu::util::DeviceExt;

use crate::motion::body::{Body, BodyKind};
use crate::motion::skeleton::JOINT_COUNT;

/// The depth buffer eframe is asked for (bits); the pipelines must match it.
pub const DEPTH_BITS: u8 = 24;

/// Most bodies drawn at once: the fall and its variations side by side.
pub const MAX_FIGURES: usize = 4;

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
pub struct FrameUniforms {
    pub view_proj: [[f32; 4]; 4],
    pub eye: [f32; 4],
    pub body_color: [f32; 4],
    pub background: [f32; 4],
    pub skin: [[[f32; 4]; 4]; JOINT_COUNT],
    pub joints: [[f32; 4]; JOINT_COUNT],
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct BodyVertex {
    position: [f32; 3],
    normal: [f32; 3],
    joints: [f32; 4],
    weights: [f32; 4],
}

struct GpuMesh {
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    index_count: u32,
}

/// Everything the viewport keeps on the GPU; lives in egui_wgpu's callback resources.
pub struct SceneResources {
    body_pipeline: wgpu::RenderPipeline,
    ground_pipeline: wgpu::RenderPipeline,
    /// One uniform buffer and bind group per figure (the first also draws the floor).
    figures: Vec<(wgpu::Buffer, wgpu::BindGroup)>,
    ground: wgpu::Buffer,
    meshes: HashMap<BodyKind, GpuMesh>,
}

pub fn install(render_state: &egui_wgpu::RenderState) {
    let device = &render_state.device;
    let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("fallgen scene"),
        source: wgpu::ShaderSource::Wgsl(include_str!("scene.wgsl").into()),
    });
    let bind_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("fallgen frame"),
        entries: &[wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility: wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: false,
                min_binding_size: wgpu::BufferSize::new(size_of::<FrameUniforms>() as u64),
            },
            count: None,
        }],
    });
    let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("fallgen scene"),
        bind_group_layouts: &[Some(&bind_layout)],
        immediate_size: 0,
    });
    let depth = egui_wgpu::depth_format_from_bits(DEPTH_BITS, 0);
    let depth_state = |write: bool| {
        depth.map(|format| wgpu::DepthStencilState {
            format,
            depth_write_enabled: Some(write),
            depth_compare: Some(wgpu::CompareFunction::Less),
            stencil: wgpu::StencilState::default(),
            bias: wgpu::DepthBiasState::default(),
        })
    };
    let target = [Some(wgpu::ColorTargetState {
        format: render_state.target_format,
        blend: None,
        write_mask: wgpu::ColorWrites::ALL,
    })];
    let pipeline = |label: &str, vs: &str, fs: &str, buffers: &[Option<wgpu::VertexBufferLayout>]| {
        device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some(label),
            layout: Some(&layout),
            vertex: wgpu::VertexState {
                module: &shader,
                entry_point: Some(vs),
                buffers,
                compilation_options: Default::default(),
            },
            fragment: Some(wgpu::FragmentState {
                module: &shader,
                entry_point: Some(fs),
                targets: &target,
                compilation_options: Default::default(),
            }),
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: depth_state(true),
            multisample: wgpu::MultisampleState::default(),
            multiview_mask: None,
            cache: None,
        })
    };
    let body_attrs = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x4, 3 => Float32x4];
    let body_pipeline = pipeline(
        "fallgen body",
        "vs_body",
        "fs_body",
        &[Some(wgpu::VertexBufferLayout {
            array_stride: size_of::<BodyVertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &body_attrs,
        })],
    );
    let ground_attrs = wgpu::vertex_attr_array![0 => Float32x3];
    let ground_pipeline = pipeline(
        "fallgen ground",
        "vs_ground",
        "fs_ground",
        &[Some(wgpu::VertexBufferLayout {
            array_stride: 12,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &ground_attrs,
        })],
    );
    let figures = (0..MAX_FIGURES)
        .map(|_| {
            let uniforms = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("fallgen frame"),
                size: size_of::<FrameUniforms>() as u64,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("fallgen frame"),
                layout: &bind_layout,
                entries: &[wgpu::BindGroupEntry { binding: 0, resource: uniforms.as_entire_binding() }],
            });
            (uniforms, bind_group)
        })
        .collect();
    let s = 30.0f32;
    let quad: [[f32; 3]; 6] =
        [[-s, 0.0, -s], [-s, 0.0, s], [s, 0.0, s], [-s, 0.0, -s], [s, 0.0, s], [s, 0.0, -s]];
    let ground = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("fallgen ground"),
        contents: bytemuck::cast_slice(&quad),
        usage: wgpu::BufferUsages::VERTEX,
    });
    render_state.renderer.write().callback_resources.insert(SceneResources {
        body_pipeline,
        ground_pipeline,
        figures,
        ground,
        meshes: HashMap::new(),
    });
}

/// Uploads a body's mesh; the viewport draws it once its kind is asked for.
pub fn upload_body(render_state: &egui_wgpu::RenderState, kind: BodyKind, body: &Body) {
    let vertices: Vec<BodyVertex> = (0..body.positions.len())
        .map(|v| BodyVertex {
            position: body.positions[v].to_array(),
            normal: body.normals[v].to_array(),
            joints: body.joints[v].map(|j| j as f32),
            weights: body.weights[v],
        })
        .collect();
    let device = &render_state.device;
    let mesh = GpuMesh {
        vertices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("fallgen body vertices"),
            contents: bytemuck::cast_slice(&vertices),
            usage: wgpu::BufferUsages::VERTEX,
        }),
        indices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("fallgen body indices"),
            contents: bytemuck::cast_slice(&body.indices),
            usage: wgpu::BufferUsages::INDEX,
        }),
        index_count: body.indices.len() as u32,
    };
    let mut renderer = render_state.renderer.write();
    if let Some(res) = renderer.callback_resources.get_mut::<SceneResources>() {
        res.meshes.insert(kind, mesh);
    }
}

/// Exponent that turns linear colour into what the target stores (fixed for a surface).
pub fn output_exponent(render_state: &egui_wgpu::RenderState) -> f32 {
    if render_state.target_format.is_srgb() { 1.0 } else { 1.0 / 2.2 }
}

/// One frame of the viewport: what to draw, already computed on the CPU.
pub struct SceneCallback {
    /// One per figure (at most `MAX_FIGURES`); the first's also lights the floor.
    pub figures: Vec<FrameUniforms>,
    /// None draws the floor alone (no body loaded yet, or it failed to load).
    pub body: Option<BodyKind>,
}

impl SceneCallback {
    pub fn new(
        view_proj: Mat4,
        eye: Vec3,
        skin: &[Mat4; JOINT_COUNT],
        joints: &[Vec3; JOINT_COUNT],
        exponent: f32,
        background: [f32; 3],
        body: Option<BodyKind>,
    ) -> Self {
        SceneCallback {
            figures: vec![FrameUniforms {
                view_proj: view_proj.to_cols_array_2d(),
                eye: [eye.x, eye.y, eye.z, exponent],
                body_color: [0.80, 0.62, 0.52, 1.0],
                // The shader works in linear light; the UI gives sRGB.
                background: [background[0].powf(2.2), background[1].powf(2.2), background[2].powf(2.2), 1.0],
                skin: std::array::from_fn(|j| skin[j].to_cols_array_2d()),
                joints: std::array::from_fn(|j| joints[j].extend(1.0).to_array()),
            }],
            body,
        }
    }

    /// Another figure beside the first, in the same view (a variation).
    pub fn add_figure(&mut self, skin: &[Mat4; JOINT_COUNT], joints: &[Vec3; JOINT_COUNT], color: [f32; 4]) {
        if self.figures.len() >= MAX_FIGURES {
            return;
        }
        let mut u = self.figures[0];
        u.body_color = color;
        u.skin = std::array::from_fn(|j| skin[j].to_cols_array_2d());
        u.joints = std::array::from_fn(|j| joints[j].extend(1.0).to_array());
        self.figures.push(u);
    }
}

impl CallbackTrait for SceneCallback {
    fn prepare(
        &self,
        _device: &wgpu::Device,
        queue: &wgpu::Queue,
        _screen: &egui_wgpu::ScreenDescriptor,
        _encoder: &mut wgpu::CommandEncoder,
        resources: &mut egui_wgpu::CallbackResources,
    ) -> Vec<wgpu::CommandBuffer> {
        if let Some(res) = resources.get::<SceneResources>() {
            for (u, (buffer, _)) in self.figures.iter().zip(&res.figures) {
                queue.write_buffer(buffer, 0, bytemuck::bytes_of(u));
            }
        }
        Vec::new()
    }

    fn paint(
        &self,
        _info: egui::PaintCallbackInfo,
        pass: &mut wgpu::RenderPass<'static>,
        resources: &egui_wgpu::CallbackResources,
    ) {
        let Some(res) = resources.get::<SceneResources>() else { return };
        pass.set_bind_group(0, &res.figures[0].1, &[]);
        pass.set_pipeline(&res.ground_pipeline);
        pass.set_vertex_buffer(0, res.ground.slice(..));
        pass.draw(0..6, 0..1);
        if let Some(mesh) = self.body.and_then(|k| res.meshes.get(&k)) {
            pass.set_pipeline(&res.body_pipeline);
            pass.set_vertex_buffer(0, mesh.vertices.slice(..));
            pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
            for (_, group) in res.figures.iter().take(self.figures.len()) {
                pass.set_bind_group(0, group, &[]);
                pass.draw_indexed(0..mesh.index_count, 0, 0..1);
            }
        }
    }
}
