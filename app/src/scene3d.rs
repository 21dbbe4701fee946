//! A small 3D renderer for the arm view, drawn with wgpu inside egui through
//! a paint callback, so it runs wherever egui's wgpu renderer does (WebGPU,
//! WebGL2, native, the headless lavapipe renderer).
//!
//! egui's render pass has no depth buffer, so the scene is drawn first into
//! an offscreen target of its own (multisampled colour + depth) during
//! `prepare`, then copied into egui's pass over the widget's rectangle in
//! `paint`. The mesh is built on the CPU every frame (a few thousand
//! triangles: links, joints, page, ink).

use eframe::egui_wgpu::{self, wgpu};
use nalgebra::{Matrix4, Point3, Vector3};
use serde::{Deserialize, Serialize};

/// One vertex: world position, normal, linear RGBA colour.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Vertex {
    pub position: [f32; 3],
    pub normal: [f32; 3],
    pub color: [f32; 4],
}

/// An sRGB colour (0–255) as the linear colour the shader lights.
pub fn linear_color(r: u8, g: u8, b: u8) -> [f32; 4] {
    let f = |c: u8| (f32::from(c) / 255.0).powf(2.2);
    [f(r), f(g), f(b), 1.0]
}

type V3 = Vector3<f32>;

fn v3(p: &Vector3<f64>) -> V3 {
    p.cast::<f32>()
}

/// A triangle list.
#[derive(Clone, Debug, Default)]
pub struct Mesh {
    pub vertices: Vec<Vertex>,
}

/// Two unit vectors perpendicular to `axis` (and to each other).
fn perpendiculars(axis: &V3) -> (V3, V3) {
    let helper = if axis.x.abs() < 0.9 { V3::x() } else { V3::y() };
    let u = axis.cross(&helper).normalize();
    (u, axis.cross(&u))
}

impl Mesh {
    fn push(&mut self, p: V3, n: V3, color: [f32; 4]) {
        self.vertices.push(Vertex {
            position: p.into(),
            normal: n.into(),
            color,
        });
    }

    /// A flat quad a-b-c-d (counter-clockwise seen from its normal's side).
    pub fn quad(&mut self, corners: [V3; 4], color: [f32; 4]) {
        let [a, b, c, d] = corners;
        let n = (b - a).cross(&(d - a)).normalize();
        for p in [a, b, c, a, c, d] {
            self.push(p, n, color);
        }
    }

    /// A closed cylinder from `a` to `b`.
    pub fn cylinder(&mut self, a: &Vector3<f64>, b: &Vector3<f64>, radius: f64, color: [f32; 4]) {
        const SEGMENTS: usize = 20;
        let (a, b) = (v3(a), v3(b));
        let length = (b - a).norm();
        if length < 1e-6 {
            return;
        }
        let axis = (b - a) / length;
        let (u, w) = perpendiculars(&axis);
        let r = radius as f32;
        let ring = |k: usize| {
            let angle = std::f32::consts::TAU * k as f32 / SEGMENTS as f32;
            u * angle.cos() + w * angle.sin()
        };
        for k in 0..SEGMENTS {
            let (n0, n1) = (ring(k), ring(k + 1));
            let (p0, p1) = (a + n0 * r, a + n1 * r);
            let (q0, q1) = (b + n0 * r, b + n1 * r);
            for (p, n) in [(p0, n0), (p1, n1), (q1, n1), (p0, n0), (q1, n1), (q0, n0)] {
                self.push(p, n, color);
            }
            for p in [a, p1, p0] {
                self.push(p, -axis, color);
            }
            for p in [b, q0, q1] {
                self.push(p, axis, color);
            }
        }
    }

    /// A sphere (latitude–longitude tessellation).
    pub fn sphere(&mut self, centre: &Vector3<f64>, radius: f64, color: [f32; 4]) {
        const RINGS: usize = 10;
        const SEGMENTS: usize = 16;
        let c = v3(centre);
        let r = radius as f32;
        let normal = |i: usize, k: usize| {
            let theta = std::f32::consts::PI * i as f32 / RINGS as f32;
            let phi = std::f32::consts::TAU * k as f32 / SEGMENTS as f32;
            V3::new(
                theta.sin() * phi.cos(),
                theta.sin() * phi.sin(),
                theta.cos(),
            )
        };
        for i in 0..RINGS {
            for k in 0..SEGMENTS {
                let quad = [
                    normal(i, k),
                    normal(i + 1, k),
                    normal(i + 1, k + 1),
                    normal(i, k + 1),
                ];
                for j in [0, 1, 2, 0, 2, 3] {
                    self.push(c + quad[j] * r, quad[j], color);
                }
            }
        }
    }

    /// A box with centre `c` and half-axes `x`, `y`, `z` (orthogonal).
    pub fn cuboid(
        &mut self,
        c: &Vector3<f64>,
        x: &Vector3<f64>,
        y: &Vector3<f64>,
        z: &Vector3<f64>,
        color: [f32; 4],
    ) {
        let (c, x, y, z) = (v3(c), v3(x), v3(y), v3(z));
        for (n, a, b) in [
            (x, y, z),
            (-x, z, y),
            (y, z, x),
            (-y, x, z),
            (z, x, y),
            (-z, y, x),
        ] {
            let f = c + n;
            self.quad([f - a - b, f + a - b, f + a + b, f - a + b], color);
        }
    }

    /// A flat band of `width` through `points`, lying in the plane with
    /// `normal` (ink on the page).
    pub fn ribbon(
        &mut self,
        points: &[Vector3<f64>],
        normal: &Vector3<f64>,
        width: f64,
        color: [f32; 4],
    ) {
        let n = v3(normal).normalize();
        let half = width as f32 / 2.0;
        for pair in points.windows(2) {
            let (a, b) = (v3(&pair[0]), v3(&pair[1]));
            let along = b - a;
            if along.norm() < 1e-7 {
                continue;
            }
            let side = n.cross(&along).normalize() * half;
            // Extended by half a width so consecutive segments overlap at turns.
            let ext = along.normalize() * half;
            let (a, b) = (a - ext, b + ext);
            self.quad([a - side, b - side, b + side, a + side], color);
        }
    }
}

/// An orbit camera around `target`: `yaw` about the vertical, `pitch` above
/// the horizon, `distance` away (metres, radians).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct OrbitCamera {
    pub target: [f32; 3],
    pub yaw: f32,
    pub pitch: f32,
    pub distance: f32,
}

impl Default for OrbitCamera {
    /// From the robot's left, above: the arm, the page and the ink in view.
    fn default() -> Self {
        Self {
            target: [0.42, 0.05, -0.08],
            yaw: 1.95,
            pitch: 0.8,
            distance: 1.65,
        }
    }
}

impl OrbitCamera {
    pub fn eye(&self) -> V3 {
        let (sy, cy) = self.yaw.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        V3::from(self.target) + V3::new(cp * cy, cp * sy, sp) * self.distance
    }

    /// The view-projection matrix for wgpu's clip space (depth 0…1).
    pub fn view_projection(&self, aspect: f32) -> Matrix4<f32> {
        let eye = self.eye();
        let view = Matrix4::look_at_rh(
            &Point3::from(eye),
            &Point3::from(V3::from(self.target)),
            &V3::z(),
        );
        let projection = nalgebra::Perspective3::new(aspect.max(1e-3), 0.7, 0.05, 20.0);
        // nalgebra projects depth to −1…1 (OpenGL); wgpu wants 0…1.
        #[rustfmt::skip]
        let depth_fix = Matrix4::new(
            1.0, 0.0, 0.0, 0.0,
            0.0, 1.0, 0.0, 0.0,
            0.0, 0.0, 0.5, 0.5,
            0.0, 0.0, 0.0, 1.0,
        );
        depth_fix * projection.to_homogeneous() * view
    }

    /// Turns the camera by a pointer drag of `delta` points.
    pub fn orbit(&mut self, delta: egui::Vec2) {
        // Wrapped: orbiting for a lecture never grows the angle unboundedly.
        self.yaw = (self.yaw - delta.x * 0.01).rem_euclid(std::f32::consts::TAU);
        self.pitch = (self.pitch + delta.y * 0.01).clamp(-1.4, 1.5);
    }

    /// Moves closer (`factor` < 1) or further away.
    pub fn zoom(&mut self, factor: f32) {
        self.distance = (self.distance * factor).clamp(0.3, 8.0);
    }
}

/// Everything one frame of the 3D view needs.
pub struct Scene {
    pub mesh: Mesh,
    pub camera: OrbitCamera,
    /// Clear colour of the view (gamma-space RGBA 0–1).
    pub background: [f64; 4],
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Uniforms {
    view_projection: [[f32; 4]; 4],
    eye: [f32; 4],
    light: [f32; 4],
}

const SHADER: &str = r"
struct Uniforms { view_projection: mat4x4<f32>, eye: vec4<f32>, light: vec4<f32> };
@group(0) @binding(0) var<uniform> u: Uniforms;

struct SceneOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) color: vec4<f32>,
};

@vertex
fn vs_scene(@location(0) position: vec3<f32>, @location(1) normal: vec3<f32>,
            @location(2) color: vec4<f32>) -> SceneOut {
    var out: SceneOut;
    out.clip = u.view_projection * vec4<f32>(position, 1.0);
    out.world = position;
    out.normal = normal;
    out.color = color;
    return out;
}

@fragment
fn fs_scene(in: SceneOut) -> @location(0) vec4<f32> {
    let v = normalize(u.eye.xyz - in.world);
    var n = normalize(in.normal);
    if (dot(n, v) < 0.0) { n = -n; }
    let l = normalize(u.light.xyz);
    let diffuse = max(dot(n, l), 0.0);
    let h = normalize(l + v);
    let specular = pow(max(dot(n, h), 0.0), 40.0) * 0.3;
    let fill = max(dot(n, v), 0.0) * 0.3;
    let linear = in.color.rgb * (0.22 + 0.65 * diffuse + fill) + vec3<f32>(specular);
    // The offscreen target is gamma space, like egui's.
    return vec4<f32>(pow(clamp(linear, vec3<f32>(0.0), vec3<f32>(1.0)), vec3<f32>(1.0 / 2.2)), 1.0);
}

@group(0) @binding(0) var blit_texture: texture_2d<f32>;
@group(0) @binding(1) var blit_sampler: sampler;

struct BlitOut { @builtin(position) clip: vec4<f32>, @location(0) uv: vec2<f32> };

@vertex
fn vs_blit(@builtin(vertex_index) index: u32) -> BlitOut {
    // One triangle covering the viewport.
    let x = f32(i32(index & 1u) * 4 - 1);
    let y = f32(i32(index >> 1u) * 4 - 1);
    var out: BlitOut;
    out.clip = vec4<f32>(x, y, 0.0, 1.0);
    out.uv = vec2<f32>(0.5 * x + 0.5, 0.5 - 0.5 * y);
    return out;
}

@fragment
fn fs_blit(in: BlitOut) -> @location(0) vec4<f32> {
    return textureSample(blit_texture, blit_sampler, in.uv);
}
";

const SCENE_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// The offscreen textures for one viewport size.
struct Targets {
    size: [u32; 2],
    /// Multisampled colour (absent without MSAA), the resolved colour, depth.
    msaa: Option<wgpu::TextureView>,
    resolved: wgpu::TextureView,
    depth: wgpu::TextureView,
    blit_bind_group: wgpu::BindGroup,
}

/// The GPU objects of the 3D view, kept in egui's callback resources.
struct SceneResources {
    scene_pipeline: wgpu::RenderPipeline,
    blit_pipeline: wgpu::RenderPipeline,
    uniform_buffer: wgpu::Buffer,
    uniform_bind_group: wgpu::BindGroup,
    blit_layout: wgpu::BindGroupLayout,
    sampler: wgpu::Sampler,
    vertex_buffer: wgpu::Buffer,
    vertex_capacity: u64,
    samples: u32,
    targets: Option<Targets>,
}

/// The arm scene's samples per pixel: 4 (MSAA) where the adapter has them,
/// except in the page on a software rasteriser (`SwiftShader` behind WebGL,
/// where Chromium has no GPU): there 4 samples cost ~11 ms of the GPU
/// process per arm frame (traced: `ReadPixels` 25 → 14 ms), more than the
/// rest of the frame, and the frame budget is the page's. The headless
/// renderer (lavapipe) keeps 4, so the snapshots show the antialiased arm.
fn scene_samples(adapter: &wgpu::Adapter, software: bool) -> u32 {
    let software_in_page = cfg!(target_arch = "wasm32") && software;
    let has_4 = adapter
        .get_texture_format_features(SCENE_FORMAT)
        .flags
        .sample_count_supported(4);
    if has_4 && !software_in_page {
        4
    } else {
        1
    }
}

/// What [`install`] set up: the scene's samples per pixel, and whether the
/// adapter is a software rasteriser (reported in the page's status).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Installed {
    pub samples: u32,
    pub software: bool,
}

/// Sets up the 3D view's pipelines for `render_state` (call once, where the
/// platform creates its renderer). Without it the arm view says so instead
/// of drawing.
pub fn install(render_state: &egui_wgpu::RenderState) -> Installed {
    let device = &render_state.device;
    let software = render_state.adapter.get_info().device_type == wgpu::DeviceType::Cpu;
    let samples = scene_samples(&render_state.adapter, software);
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("arm scene"),
        source: wgpu::ShaderSource::Wgsl(SHADER.into()),
    });
    let uniform_layout = crate::gpu::uniform_layout(
        device,
        "arm scene uniforms",
        wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT,
    );
    let uniform_buffer = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("arm scene uniforms"),
        size: std::mem::size_of::<Uniforms>() as u64,
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let uniform_bind_group = crate::gpu::uniform_bind_group(
        device,
        "arm scene uniforms",
        &uniform_layout,
        &uniform_buffer,
    );
    let scene_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("arm scene"),
        bind_group_layouts: &[Some(&uniform_layout)],
        immediate_size: 0,
    });
    let scene_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("arm scene"),
        layout: Some(&scene_layout),
        vertex: wgpu::VertexState {
            module: &module,
            entry_point: Some("vs_scene"),
            compilation_options: wgpu::PipelineCompilationOptions::default(),
            buffers: &[Some(wgpu::VertexBufferLayout {
                array_stride: std::mem::size_of::<Vertex>() as u64,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x4],
            })],
        },
        primitive: wgpu::PrimitiveState::default(),
        depth_stencil: Some(wgpu::DepthStencilState {
            format: DEPTH_FORMAT,
            depth_write_enabled: Some(true),
            depth_compare: Some(wgpu::CompareFunction::LessEqual),
            stencil: wgpu::StencilState::default(),
            bias: wgpu::DepthBiasState::default(),
        }),
        multisample: wgpu::MultisampleState {
            count: samples,
            mask: !0,
            alpha_to_coverage_enabled: false,
        },
        fragment: Some(wgpu::FragmentState {
            module: &module,
            entry_point: Some("fs_scene"),
            compilation_options: wgpu::PipelineCompilationOptions::default(),
            targets: &[Some(wgpu::ColorTargetState {
                format: SCENE_FORMAT,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        multiview_mask: None,
        cache: None,
    });
    let blit_layout = crate::gpu::texture_layout(device, "arm scene blit");
    let blit_pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("arm scene blit"),
        bind_group_layouts: &[Some(&blit_layout)],
        immediate_size: 0,
    });
    let blit_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("arm scene blit"),
        layout: Some(&blit_pipeline_layout),
        vertex: wgpu::VertexState {
            module: &module,
            entry_point: Some("vs_blit"),
            compilation_options: wgpu::PipelineCompilationOptions::default(),
            buffers: &[],
        },
        primitive: wgpu::PrimitiveState::default(),
        depth_stencil: None,
        multisample: wgpu::MultisampleState::default(),
        fragment: Some(wgpu::FragmentState {
            module: &module,
            entry_point: Some("fs_blit"),
            compilation_options: wgpu::PipelineCompilationOptions::default(),
            targets: &[Some(wgpu::ColorTargetState {
                format: render_state.target_format,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        multiview_mask: None,
        cache: None,
    });
    let sampler = crate::gpu::linear_sampler(device, "arm scene blit");
    let vertex_capacity = 1 << 16;
    let vertex_buffer = vertex_buffer(device, vertex_capacity);
    render_state
        .renderer
        .write()
        .callback_resources
        .insert(SceneResources {
            scene_pipeline,
            blit_pipeline,
            uniform_buffer,
            uniform_bind_group,
            blit_layout,
            sampler,
            vertex_buffer,
            vertex_capacity,
            samples,
            targets: None,
        });
    warm_up(render_state);
    Installed { samples, software }
}

/// Draws one tiny frame through both pipelines: a software GPU (`SwiftShader`,
/// WebGL without a GPU) compiles a pipeline's code at its first draw, ~60 ms
/// that would otherwise stall the arm view's first frame; here it overlaps
/// the start-up.
fn warm_up(render_state: &egui_wgpu::RenderState) {
    const SIZE: u32 = 4;
    let (device, queue) = (&render_state.device, &render_state.queue);
    let corner = |x: f32, y: f32| Vertex {
        position: [x, y, 0.5],
        normal: [0.0, 0.0, 1.0],
        color: [1.0; 4],
    };
    let callback = SceneCallback {
        vertices: vec![corner(-1.0, -1.0), corner(3.0, -1.0), corner(-1.0, 3.0)],
        uniforms: bytemuck::Zeroable::zeroed(),
        background: wgpu::Color::BLACK,
        size_px: [SIZE; 2],
    };
    let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
        label: Some("arm scene warm-up"),
    });
    let screen = egui_wgpu::ScreenDescriptor {
        size_in_pixels: [SIZE; 2],
        pixels_per_point: 1.0,
    };
    let mut renderer = render_state.renderer.write();
    let resources = &mut renderer.callback_resources;
    egui_wgpu::CallbackTrait::prepare(&callback, device, queue, &screen, &mut encoder, resources);
    let target = crate::gpu::texture_view(
        device,
        "arm scene warm-up",
        [SIZE; 2],
        render_state.target_format,
        1,
        wgpu::TextureUsages::RENDER_ATTACHMENT,
    );
    {
        let pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("arm scene warm-up"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &target,
                resolve_target: None,
                ops: wgpu::Operations::default(),
                depth_slice: None,
            })],
            ..Default::default()
        });
        let rect = egui::Rect::from_min_size(egui::Pos2::ZERO, egui::Vec2::splat(SIZE as f32));
        let info = egui::PaintCallbackInfo {
            viewport: rect,
            clip_rect: rect,
            pixels_per_point: 1.0,
            screen_size_px: [SIZE; 2],
        };
        egui_wgpu::CallbackTrait::paint(&callback, info, &mut pass.forget_lifetime(), resources);
    }
    queue.submit([encoder.finish()]);
}

fn vertex_buffer(device: &wgpu::Device, bytes: u64) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("arm scene vertices"),
        size: bytes,
        usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

impl SceneResources {
    fn targets(&mut self, device: &wgpu::Device, size: [u32; 2]) -> &Targets {
        if self.targets.as_ref().is_none_or(|t| t.size != size) {
            let texture = |label, format, sample_count, usage| {
                crate::gpu::texture_view(device, label, size, format, sample_count, usage)
            };
            let resolved = texture(
                "arm scene colour",
                SCENE_FORMAT,
                1,
                wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
            );
            let msaa = (self.samples > 1).then(|| {
                texture(
                    "arm scene msaa",
                    SCENE_FORMAT,
                    self.samples,
                    wgpu::TextureUsages::RENDER_ATTACHMENT,
                )
            });
            let depth = texture(
                "arm scene depth",
                DEPTH_FORMAT,
                self.samples,
                wgpu::TextureUsages::RENDER_ATTACHMENT,
            );
            let blit_bind_group = crate::gpu::texture_bind_group(
                device,
                "arm scene blit",
                &self.blit_layout,
                &resolved,
                &self.sampler,
            );
            self.targets = Some(Targets {
                size,
                msaa,
                resolved,
                depth,
                blit_bind_group,
            });
        }
        // Just set above when missing.
        self.targets.as_ref().expect("targets exist")
    }
}

struct SceneCallback {
    vertices: Vec<Vertex>,
    uniforms: Uniforms,
    background: wgpu::Color,
    size_px: [u32; 2],
}

impl egui_wgpu::CallbackTrait for SceneCallback {
    fn prepare(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        _screen_descriptor: &egui_wgpu::ScreenDescriptor,
        encoder: &mut wgpu::CommandEncoder,
        resources: &mut egui_wgpu::CallbackResources,
    ) -> Vec<wgpu::CommandBuffer> {
        let Some(res) = resources.get_mut::<SceneResources>() else {
            return Vec::new();
        };
        let bytes: &[u8] = bytemuck::cast_slice(&self.vertices);
        if bytes.len() as u64 > res.vertex_capacity {
            res.vertex_capacity = (bytes.len() as u64).next_power_of_two();
            res.vertex_buffer = vertex_buffer(device, res.vertex_capacity);
        }
        queue.write_buffer(&res.vertex_buffer, 0, bytes);
        queue.write_buffer(&res.uniform_buffer, 0, bytemuck::bytes_of(&self.uniforms));
        res.targets(device, self.size_px);
        let Some(targets) = res.targets.as_ref() else {
            return Vec::new();
        };
        let (view, resolve_target) = match &targets.msaa {
            Some(msaa) => (msaa, Some(&targets.resolved)),
            None => (&targets.resolved, None),
        };
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("arm scene"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view,
                resolve_target,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(self.background),
                    store: wgpu::StoreOp::Store,
                },
                depth_slice: None,
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &targets.depth,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            ..Default::default()
        });
        pass.set_pipeline(&res.scene_pipeline);
        pass.set_bind_group(0, &res.uniform_bind_group, &[]);
        pass.set_vertex_buffer(0, res.vertex_buffer.slice(..bytes.len().max(1) as u64));
        pass.draw(0..self.vertices.len() as u32, 0..1);
        Vec::new()
    }

    fn paint(
        &self,
        _info: egui::PaintCallbackInfo,
        render_pass: &mut wgpu::RenderPass<'static>,
        resources: &egui_wgpu::CallbackResources,
    ) {
        let Some(res) = resources.get::<SceneResources>() else {
            return;
        };
        let Some(targets) = res.targets.as_ref() else {
            return;
        };
        render_pass.set_pipeline(&res.blit_pipeline);
        render_pass.set_bind_group(0, &targets.blit_bind_group, &[]);
        render_pass.draw(0..3, 0..1);
    }
}

/// Adds `scene` to `painter` over `rect`.
pub fn paint_scene(painter: &egui::Painter, rect: egui::Rect, scene: Scene) {
    let ppp = painter.ctx().pixels_per_point();
    let size_px = [
        ((rect.width() * ppp).round() as u32).max(1),
        ((rect.height() * ppp).round() as u32).max(1),
    ];
    let view_projection = scene
        .camera
        .view_projection(rect.width() / rect.height().max(1.0));
    let eye = scene.camera.eye();
    // Key light from above, over the camera's shoulder.
    let light = (eye - V3::from(scene.camera.target)).normalize() + V3::new(0.0, 0.0, 1.5);
    let [r, g, b, a] = scene.background;
    let callback = SceneCallback {
        vertices: scene.mesh.vertices,
        uniforms: Uniforms {
            view_projection: view_projection.into(),
            eye: [eye.x, eye.y, eye.z, 1.0],
            light: [light.x, light.y, light.z, 0.0],
        },
        background: wgpu::Color { r, g, b, a },
        size_px,
    };
    painter.add(egui_wgpu::Callback::new_paint_callback(rect, callback));
}
