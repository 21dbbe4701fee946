//! The covariance tube drawn at half resolution: its faint ellipses stack
//! 8–20 deep, and on a software GPU (`SwiftShader`: WebGL without a GPU,
//! headless Chromium) each blended pixel costs the same, so at full
//! resolution the tube was half of a drawing frame (`web/frame-cost.mjs`:
//! ~16 of ~30 ms of the rasteriser's CPU at 720 × 480). Drawn into an
//! offscreen texture with a texel per 2 × 2 pixels during `prepare` and put
//! on the canvas as one bilinear-filtered quad in `paint`, it costs a
//! quarter of the fill. The fills are faint and soft, so this shows only as
//! their edges softened by about a pixel.
//!
//! A tube's fills share one colour `C` (only their opacities differ), so
//! drawn over a background `B` one after another, egui-style, they make
//! `C (1 − T) + B T` with `T = Π (1 − aᵢ)` the light they let through. The
//! texture holds `T` (one channel, each fill multiplying it by `1 − aᵢ`),
//! and the quad puts `C` over the canvas with opacity `1 − T`: the same
//! composition, with one byte per texel.
//!
//! Each fill is one quad, the ellipse's bounding parallelogram,
//! whose fragments test `|uv| ≤ 1` in the ellipse's own coordinates: two
//! triangles where a polygon fan within a quarter pixel of the rim took
//! 6–30, and `SwiftShader` pays about a microsecond per triangle.

use std::sync::atomic::{AtomicUsize, Ordering};

use eframe::egui_wgpu::{self, wgpu};

use crate::ellipse_layer::Ellipse;

/// Pixels per texel along each axis (tests also draw at 1).
const DOWNSAMPLE: f32 = 2.0;
/// Texture sizes grow in steps of this many texels (the tube's box changes
/// every frame while the pen moves; reallocating each frame would churn).
const TEXTURE_STEP: u32 = 128;
/// The transmittance `T` in 8 bits: near 1 a fill's rounding is below a
/// fifth of a percent of it. (Premultiplied colours accumulated over
/// transparency in 8 bits lost up to a tenth of each faint fill, the same
/// way every time, and moved the tube's ink by 0.4 px.)
const FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R8Unorm;

const SHADER: &str = r"
struct Layer {
    // The texels' area on screen (points) and the screen's size (points).
    area_min: vec2<f32>,
    area_extent: vec2<f32>,
    screen_size: vec2<f32>,
    // The part of the texture the area uses (0–1).
    texture_fraction: vec2<f32>,
    // The fills' colour (egui's gamma space, opaque).
    color: vec4<f32>,
};
@group(0) @binding(0) var<uniform> layer: Layer;

struct Splat {
    @builtin(position) position: vec4<f32>,
    // Where the fragment is in the ellipse's coordinates (inside: |uv| ≤ 1).
    @location(0) uv: vec2<f32>,
    @location(1) @interpolate(flat) alpha: f32,
};

// A corner of a fill's quad: where it is (points), where that is in the
// ellipse's coordinates, the fill's opacity.
@vertex
fn vs_fill(
    @location(0) pos: vec2<f32>,
    @location(1) uv: vec2<f32>,
    @location(2) alpha: f32,
) -> Splat {
    let unit = (pos - layer.area_min) / layer.area_extent;
    var out: Splat;
    out.position = vec4<f32>(unit.x * 2.0 - 1.0, 1.0 - unit.y * 2.0, 0.0, 1.0);
    out.uv = uv;
    out.alpha = alpha;
    return out;
}

// Each fill multiplies the transmittance by 1 − its opacity where it
// covers the texel's centre (the blend state: zero × source + (1 − source
// alpha) × destination; outside, alpha 0 leaves it).
@fragment
fn fs_fill(in: Splat) -> @location(0) vec4<f32> {
    let inside = dot(in.uv, in.uv) <= 1.0;
    return vec4<f32>(0.0, 0.0, 0.0, select(0.0, in.alpha, inside));
}

@group(1) @binding(0) var layer_texture: texture_2d<f32>;
@group(1) @binding(1) var layer_sampler: sampler;

struct Quad {
    @builtin(position) position: vec4<f32>,
    @location(0) uv: vec2<f32>,
};

@vertex
fn vs_quad(@builtin(vertex_index) index: u32) -> Quad {
    let corner = vec2<f32>(f32(index & 1u), f32(index >> 1u));
    let p = (layer.area_min + corner * layer.area_extent) / layer.screen_size;
    var out: Quad;
    out.position = vec4<f32>(p.x * 2.0 - 1.0, 1.0 - p.y * 2.0, 0.0, 1.0);
    out.uv = corner * layer.texture_fraction;
    return out;
}

@fragment
fn fs_quad(in: Quad) -> @location(0) vec4<f32> {
    let coverage = 1.0 - textureSample(layer_texture, layer_sampler, in.uv).r;
    return vec4<f32>(layer.color.rgb * coverage, coverage);
}

// For an sRGB target, as egui's own shader does there: the gamma colour
// converted (`gpu::LINEAR_FROM_GAMMA`), blended in linear space by the
// hardware.
@fragment
fn fs_quad_linear(in: Quad) -> @location(0) vec4<f32> {
    let coverage = 1.0 - textureSample(layer_texture, layer_sampler, in.uv).r;
    return vec4<f32>(linear_from_gamma(layer.color.rgb) * coverage, coverage);
}
";

/// A faint filled ellipse of a tube, at opacity `alpha`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EllipseFill {
    pub ellipse: Ellipse,
    pub alpha: u8,
}

/// A corner of a fill's quad for the fill pipeline: the quad is
/// `center ± axes[0] ± axes[1]`, `uv` the corner's signs.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct FillVertex {
    pos: [f32; 2],
    uv: [f32; 2],
    alpha: f32,
}

/// The fills' quads: four corners each and their two triangles' indices.
/// (One instance per fill instead cost Chromium's GPU thread 0.6–0.9 ms
/// more per frame on `SwiftShader`, `web/frame-cost.mjs`.)
fn fill_quads(fills: &[EllipseFill]) -> (Vec<FillVertex>, Vec<u32>) {
    let mut vertices = Vec::with_capacity(4 * fills.len());
    let mut indices = Vec::with_capacity(6 * fills.len());
    for fill in fills {
        let first = vertices.len() as u32;
        let alpha = f32::from(fill.alpha) / 255.0;
        for uv in [[-1.0, -1.0], [1.0, -1.0], [-1.0, 1.0], [1.0, 1.0]] {
            let pos = fill.ellipse.at(uv);
            vertices.push(FillVertex {
                pos: pos.into(),
                uv,
                alpha,
            });
        }
        indices.extend([0, 1, 2, 2, 1, 3].map(|k| first + k));
    }
    (vertices, indices)
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct LayerUniforms {
    area_min: [f32; 2],
    area_extent: [f32; 2],
    screen_size: [f32; 2],
    texture_fraction: [f32; 2],
    color: [f32; 4],
}

/// One tube's texture and buffers (a frame may show several tubes: the
/// Compare view).
struct Slot {
    uniforms: wgpu::Buffer,
    uniform_bind_group: wgpu::BindGroup,
    texture_size: [u32; 2],
    view: wgpu::TextureView,
    texture_bind_group: wgpu::BindGroup,
    quads: crate::gpu::MeshBuffers,
}

struct Resources {
    fill_pipeline: wgpu::RenderPipeline,
    quad_pipeline: wgpu::RenderPipeline,
    uniform_layout: wgpu::BindGroupLayout,
    texture_layout: wgpu::BindGroupLayout,
    sampler: wgpu::Sampler,
    slots: Vec<Slot>,
    /// The slots this frame's `prepare`s took.
    slots_taken: crate::gpu::SlotCounter,
}

/// Sets up the tube layer for `render_state` (where the platform creates its
/// renderer, beside `scene3d::install`); false where the adapter cannot
/// render into, blend and filter `R8Unorm` (WebGL2 and WebGPU can).
/// Without it tubes are drawn as egui meshes at full resolution.
pub fn install(render_state: &egui_wgpu::RenderState) -> bool {
    let needed =
        wgpu::TextureFormatFeatureFlags::BLENDABLE | wgpu::TextureFormatFeatureFlags::FILTERABLE;
    let format = render_state.adapter.get_texture_format_features(FORMAT);
    if !format.flags.contains(needed)
        || !format
            .allowed_usages
            .contains(wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING)
    {
        return false;
    }
    let device = &render_state.device;
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("tube layer"),
        source: wgpu::ShaderSource::Wgsl(crate::gpu::with_linear_from_gamma(SHADER).into()),
    });
    let uniform_layout = crate::gpu::uniform_layout(
        device,
        "tube layer uniforms",
        wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT,
    );
    let texture_layout = crate::gpu::texture_layout(device, "tube layer texture");
    // The transmittance times 1 − each fill's opacity.
    let transmit = wgpu::BlendComponent {
        src_factor: wgpu::BlendFactor::Zero,
        dst_factor: wgpu::BlendFactor::OneMinusSrcAlpha,
        operation: wgpu::BlendOperation::Add,
    };
    let through_fills = wgpu::BlendState {
        color: transmit,
        alpha: transmit,
    };
    let fill_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("tube layer fill"),
        bind_group_layouts: &[Some(&uniform_layout)],
        immediate_size: 0,
    });
    let fill_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("tube layer fill"),
        layout: Some(&fill_layout),
        vertex: wgpu::VertexState {
            module: &module,
            entry_point: Some("vs_fill"),
            compilation_options: wgpu::PipelineCompilationOptions::default(),
            buffers: &[Some(wgpu::VertexBufferLayout {
                array_stride: std::mem::size_of::<FillVertex>() as u64,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &wgpu::vertex_attr_array![
                    0 => Float32x2, 1 => Float32x2, 2 => Float32
                ],
            })],
        },
        primitive: wgpu::PrimitiveState::default(),
        depth_stencil: None,
        multisample: wgpu::MultisampleState::default(),
        fragment: Some(wgpu::FragmentState {
            module: &module,
            entry_point: Some("fs_fill"),
            compilation_options: wgpu::PipelineCompilationOptions::default(),
            targets: &[Some(wgpu::ColorTargetState {
                format: FORMAT,
                blend: Some(through_fills),
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        multiview_mask: None,
        cache: None,
    });
    let quad_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("tube layer quad"),
        bind_group_layouts: &[Some(&uniform_layout), Some(&texture_layout)],
        immediate_size: 0,
    });
    let quad_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("tube layer quad"),
        layout: Some(&quad_layout),
        vertex: wgpu::VertexState {
            module: &module,
            entry_point: Some("vs_quad"),
            compilation_options: wgpu::PipelineCompilationOptions::default(),
            buffers: &[],
        },
        primitive: wgpu::PrimitiveState {
            topology: wgpu::PrimitiveTopology::TriangleStrip,
            ..Default::default()
        },
        depth_stencil: None,
        multisample: wgpu::MultisampleState::default(),
        fragment: Some(wgpu::FragmentState {
            module: &module,
            entry_point: Some(if render_state.target_format.is_srgb() {
                "fs_quad_linear"
            } else {
                "fs_quad"
            }),
            compilation_options: wgpu::PipelineCompilationOptions::default(),
            targets: &[Some(wgpu::ColorTargetState {
                format: render_state.target_format,
                // egui's blending: premultiplied colour over what is there.
                blend: Some(wgpu::BlendState::PREMULTIPLIED_ALPHA_BLENDING),
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        multiview_mask: None,
        cache: None,
    });
    let sampler = crate::gpu::linear_sampler(device, "tube layer");
    render_state
        .renderer
        .write()
        .callback_resources
        .insert(Resources {
            fill_pipeline,
            quad_pipeline,
            uniform_layout,
            texture_layout,
            sampler,
            slots: Vec::new(),
            slots_taken: crate::gpu::SlotCounter::default(),
        });
    true
}

/// Whether tubes go through this layer in `ctx` (the studio says so each
/// frame where the platform installed it).
pub fn set_available(ctx: &egui::Context, available: bool) {
    ctx.data_mut(|d| d.insert_temp(availability_id(), available));
}

fn available(ctx: &egui::Context) -> bool {
    ctx.data(|d| d.get_temp::<bool>(availability_id()))
        .unwrap_or(false)
}

/// Pixels per texel in `ctx` from now on (2 unless set; tests compare 1).
pub fn set_downsample(ctx: &egui::Context, pixels_per_texel: f32) {
    ctx.data_mut(|d| d.insert_temp(downsample_id(), pixels_per_texel.max(1.0)));
}

fn downsample(ctx: &egui::Context) -> f32 {
    ctx.data(|d| d.get_temp::<f32>(downsample_id()))
        .unwrap_or(DOWNSAMPLE)
}

fn downsample_id() -> egui::Id {
    egui::Id::unique("lfd-studio tube layer downsample")
}

fn availability_id() -> egui::Id {
    egui::Id::unique("lfd-studio tube layer")
}

/// Adds a tube's fills to `painter` through the half-resolution layer, all
/// of them `color` at their opacities, one over another; false (nothing
/// added) where the layer is not available: the caller draws them itself.
pub fn paint(painter: &egui::Painter, fills: &[EllipseFill], color: egui::Color32) -> bool {
    if !available(painter.ctx()) {
        return false;
    }
    let Some(bounds) = fills
        .iter()
        .map(|fill| fill.ellipse.bounds())
        .reduce(|a, b| a.union(b))
    else {
        return true;
    };
    // The texels cover the fills' box (plus a point, so the bilinear
    // filter's footprint stays inside) within the clip.
    let area = bounds.expand(1.0).intersect(painter.clip_rect());
    if !area.is_positive() {
        return true;
    }
    // From a whole pixel: at one pixel per texel, texel centres are the
    // pixel centres egui samples its own fills at.
    let ppp = painter.ctx().pixels_per_point();
    let area = egui::Rect::from_min_max(
        ((area.min.to_vec2() * ppp).floor() / ppp).to_pos2(),
        area.max,
    );
    let callback = TubeCallback {
        quads: fill_quads(fills),
        color: [
            f32::from(color.r()) / 255.0,
            f32::from(color.g()) / 255.0,
            f32::from(color.b()) / 255.0,
            1.0,
        ],
        pixels_per_texel: downsample(painter.ctx()),
        area,
        slot: AtomicUsize::new(usize::MAX),
    };
    painter.add(egui_wgpu::Callback::new_paint_callback(area, callback));
    true
}

struct TubeCallback {
    /// The fills' quads' corners and triangles.
    quads: (Vec<FillVertex>, Vec<u32>),
    /// The fills' colour, opaque, in egui's gamma space (0–1).
    color: [f32; 4],
    pixels_per_texel: f32,
    area: egui::Rect,
    /// The slot `prepare` drew into, for `paint`.
    slot: AtomicUsize,
}

impl Resources {
    /// Makes slot `index` exist, with a texture of at least `size` texels.
    fn ensure_slot(&mut self, device: &wgpu::Device, index: usize, size: [u32; 2]) {
        let rounded = |n: u32| n.div_ceil(TEXTURE_STEP) * TEXTURE_STEP;
        while self.slots.len() <= index {
            let uniforms = crate::gpu::growable_buffer(
                device,
                "tube layer uniforms",
                std::mem::size_of::<LayerUniforms>() as u64,
                wgpu::BufferUsages::UNIFORM,
            );
            let uniform_bind_group = crate::gpu::uniform_bind_group(
                device,
                "tube layer uniforms",
                &self.uniform_layout,
                &uniforms,
            );
            let (view, texture_bind_group) = self.texture(device, [TEXTURE_STEP; 2]);
            self.slots.push(Slot {
                uniforms,
                uniform_bind_group,
                texture_size: [TEXTURE_STEP; 2],
                view,
                texture_bind_group,
                quads: crate::gpu::MeshBuffers::new(device, "tube layer quads"),
            });
        }
        let needed = [
            self.slots[index].texture_size[0].max(rounded(size[0])),
            self.slots[index].texture_size[1].max(rounded(size[1])),
        ];
        if needed != self.slots[index].texture_size {
            let (view, bind_group) = self.texture(device, needed);
            let slot = &mut self.slots[index];
            slot.texture_size = needed;
            slot.view = view;
            slot.texture_bind_group = bind_group;
        }
    }

    fn texture(
        &self,
        device: &wgpu::Device,
        size: [u32; 2],
    ) -> (wgpu::TextureView, wgpu::BindGroup) {
        let view = crate::gpu::texture_view(
            device,
            "tube layer",
            size,
            FORMAT,
            1,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
        );
        let bind_group = crate::gpu::texture_bind_group(
            device,
            "tube layer texture",
            &self.texture_layout,
            &view,
            &self.sampler,
        );
        (view, bind_group)
    }
}

impl egui_wgpu::CallbackTrait for TubeCallback {
    fn prepare(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        screen: &egui_wgpu::ScreenDescriptor,
        encoder: &mut wgpu::CommandEncoder,
        resources: &mut egui_wgpu::CallbackResources,
    ) -> Vec<wgpu::CommandBuffer> {
        let Some(res) = resources.get_mut::<Resources>() else {
            return Vec::new();
        };
        let ppp = screen.pixels_per_point;
        let texels = [
            ((self.area.width() * ppp / self.pixels_per_texel).ceil() as u32).max(1),
            ((self.area.height() * ppp / self.pixels_per_texel).ceil() as u32).max(1),
        ];
        let (vertices, indices) = &self.quads;
        let vertex_bytes: &[u8] = bytemuck::cast_slice(vertices);
        let index = res.slots_taken.take();
        self.slot.store(index, Ordering::Relaxed);
        res.ensure_slot(device, index, texels);
        res.slots[index]
            .quads
            .write(device, queue, "tube layer quads", vertex_bytes, indices);
        let (fill_pipeline, slot) = (&res.fill_pipeline, &res.slots[index]);
        let uniforms = LayerUniforms {
            area_min: self.area.min.into(),
            // Whole texels: the area grows to their edge.
            area_extent: [
                texels[0] as f32 * self.pixels_per_texel / ppp,
                texels[1] as f32 * self.pixels_per_texel / ppp,
            ],
            screen_size: crate::gpu::screen_size_in_points(screen),
            texture_fraction: [
                texels[0] as f32 / slot.texture_size[0] as f32,
                texels[1] as f32 / slot.texture_size[1] as f32,
            ],
            color: self.color,
        };
        queue.write_buffer(&slot.uniforms, 0, bytemuck::bytes_of(&uniforms));
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("tube layer"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &slot.view,
                resolve_target: None,
                ops: wgpu::Operations {
                    // Nothing drawn lets all light through.
                    load: wgpu::LoadOp::Clear(wgpu::Color::WHITE),
                    store: wgpu::StoreOp::Store,
                },
                depth_slice: None,
            })],
            ..Default::default()
        });
        pass.set_viewport(0.0, 0.0, texels[0] as f32, texels[1] as f32, 0.0, 1.0);
        pass.set_pipeline(fill_pipeline);
        pass.set_bind_group(0, &slot.uniform_bind_group, &[]);
        slot.quads
            .draw(&mut pass, vertex_bytes.len() as u64, indices.len() as u32);
        Vec::new()
    }

    fn finish_prepare(
        &self,
        _device: &wgpu::Device,
        _queue: &wgpu::Queue,
        _encoder: &mut wgpu::CommandEncoder,
        resources: &mut egui_wgpu::CallbackResources,
    ) -> Vec<wgpu::CommandBuffer> {
        // Every `prepare` of the frame has run: the next frame starts over.
        if let Some(res) = resources.get_mut::<Resources>() {
            res.slots_taken.start_frame();
        }
        Vec::new()
    }

    fn paint(
        &self,
        info: egui::PaintCallbackInfo,
        render_pass: &mut wgpu::RenderPass<'static>,
        resources: &egui_wgpu::CallbackResources,
    ) {
        let Some(res) = resources.get::<Resources>() else {
            return;
        };
        let Some(slot) = res.slots.get(self.slot.load(Ordering::Relaxed)) else {
            return;
        };
        // The quad is placed in screen coordinates (the area may reach past
        // the whole pixels egui's viewport rounds to); the clip still holds.
        crate::gpu::whole_screen_viewport(render_pass, &info);
        render_pass.set_pipeline(&res.quad_pipeline);
        render_pass.set_bind_group(0, &slot.uniform_bind_group, &[]);
        render_pass.set_bind_group(1, &slot.texture_bind_group, &[]);
        render_pass.draw(0..4, 0..1);
    }
}
