//! Outlined ellipses (the GMM's components) drawn as one quad each in the
//! canvas's own pass, their fragments computing the ellipse: egui draws an
//! outlined ellipse as a polygon fan with a feathered rim and a feathered
//! stroke, 150–350 triangles at 32–48 sides, and a software GPU
//! (`SwiftShader`: WebGL without a GPU, headless Chromium) pays about a
//! microsecond per triangle; the sample's GMM view drew 2,200 of them a
//! frame. Here each is two.
//!
//! A fragment at `uv` (the ellipse's coordinates: the rim is `|uv| = 1`) is
//! `dist = (|uv| − 1) / |∇|uv||` pixels from the rim, to first order (exact
//! for a circle). The fill covers `clamp(½ − dist)` of it and the outline,
//! `w` pixels wide, `clamp(w/2 + ½ − |dist|)` (at most `w`): a pixel-wide box
//! filter, as egui's feathering approximates. The outline is drawn over the
//! fill, both premultiplied, as egui paints a filled and stroked polygon.

use std::sync::atomic::{AtomicUsize, Ordering};

use eframe::egui_wgpu::{self, wgpu};
use egui::{Color32, Pos2, Rect, Vec2};

/// An ellipse on the screen: its centre and two conjugate semi-axes as
/// vectors (points): `center + cos φ axes[0] + sin φ axes[1]` is its rim.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ellipse {
    pub center: Pos2,
    pub axes: [Vec2; 2],
}

impl Ellipse {
    /// `center + uv[0] axes[0] + uv[1] axes[1]`.
    pub fn at(&self, uv: [f32; 2]) -> Pos2 {
        self.center + uv[0] * self.axes[0] + uv[1] * self.axes[1]
    }

    /// The parallelogram `center ± axes[0] ± axes[1]`'s box: the ellipse's
    /// box.
    pub fn bounds(&self) -> Rect {
        let [a, b] = self.axes;
        let reach = egui::vec2(a.x.abs() + b.x.abs(), a.y.abs() + b.y.abs());
        Rect::from_center_size(self.center, 2.0 * reach)
    }

    /// The longer semi-axis vector's length.
    pub fn major(&self) -> f32 {
        self.axes[0].length().max(self.axes[1].length())
    }

    /// `sides` points on the rim, from φ = 0.
    pub fn polygon(&self, sides: usize) -> impl Iterator<Item = Pos2> + '_ {
        (0..sides).map(move |i| {
            let phi = std::f32::consts::TAU * i as f32 / sides as f32;
            self.at([phi.cos(), phi.sin()])
        })
    }
}

/// An ellipse with orthogonal semi-axes, filled and outlined (either may
/// be transparent or zero-width).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OutlinedEllipse {
    pub ellipse: Ellipse,
    pub fill: Color32,
    pub outline: egui::Stroke,
}

const SHADER: &str = r"
struct Screen {
    // The screen's size in points, and pixels per point.
    size: vec2<f32>,
    pixels_per_point: f32,
    unused: f32,
};
@group(0) @binding(0) var<uniform> screen: Screen;

struct Splat {
    @builtin(position) position: vec4<f32>,
    // Where the fragment is in the ellipse's coordinates (rim: |uv| = 1).
    @location(0) uv: vec2<f32>,
    // egui's premultiplied gamma-space colours.
    @location(1) @interpolate(flat) fill: vec4<f32>,
    @location(2) @interpolate(flat) outline: vec4<f32>,
    // The outline's width in pixels.
    @location(3) @interpolate(flat) width: f32,
};

@vertex
fn vs_main(
    @location(0) pos: vec2<f32>,
    @location(1) uv: vec2<f32>,
    @location(2) fill: vec4<f32>,
    @location(3) outline: vec4<f32>,
    @location(4) width: f32,
) -> Splat {
    let p = pos / screen.size;
    var out: Splat;
    out.position = vec4<f32>(p.x * 2.0 - 1.0, 1.0 - p.y * 2.0, 0.0, 1.0);
    out.uv = uv;
    out.fill = fill;
    out.outline = outline;
    out.width = width;
    return out;
}

fn composed(in: Splat) -> vec4<f32> {
    let r = length(in.uv);
    let per_pixel = length(vec2<f32>(dpdx(r), dpdy(r)));
    let dist = (r - 1.0) / max(per_pixel, 1e-6);
    let fill = clamp(0.5 - dist, 0.0, 1.0);
    let line = clamp(min(0.5 * in.width + 0.5 - abs(dist), in.width), 0.0, 1.0);
    let outline = in.outline * line;
    return outline + in.fill * fill * (1.0 - outline.a);
}

@fragment
fn fs_main(in: Splat) -> @location(0) vec4<f32> {
    return composed(in);
}

// For an sRGB target, as egui's own shader does there: the gamma colour
// converted (`gpu::LINEAR_FROM_GAMMA`), blended in linear space by the
// hardware.
@fragment
fn fs_main_linear(in: Splat) -> @location(0) vec4<f32> {
    let gamma = composed(in);
    return vec4<f32>(linear_from_gamma(gamma.rgb), gamma.a);
}
";

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct ScreenUniforms {
    size: [f32; 2],
    pixels_per_point: f32,
    unused: f32,
}

/// A corner of an ellipse's quad.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct SplatVertex {
    pos: [f32; 2],
    uv: [f32; 2],
    fill: [u8; 4],
    outline: [u8; 4],
    width: f32,
}

/// The ellipses' quads, each reaching past the rim by the outline's half
/// width and a pixel (the filter's reach), and their triangles' indices.
fn quads(ellipses: &[OutlinedEllipse], pixels_per_point: f32) -> (Vec<SplatVertex>, Vec<u32>) {
    let mut vertices = Vec::with_capacity(4 * ellipses.len());
    let mut indices = Vec::with_capacity(6 * ellipses.len());
    for e in ellipses {
        let width = e.outline.width * pixels_per_point;
        let margin = (0.5 * width + 1.0) / pixels_per_point;
        let reach = |axis: Vec2| 1.0 + margin / axis.length().max(1e-3);
        let extent = [reach(e.ellipse.axes[0]), reach(e.ellipse.axes[1])];
        let first = vertices.len() as u32;
        for corner in [[-1.0, -1.0], [1.0, -1.0], [-1.0, 1.0], [1.0, 1.0]] {
            let uv = [corner[0] * extent[0], corner[1] * extent[1]];
            vertices.push(SplatVertex {
                pos: e.ellipse.at(uv).into(),
                uv,
                fill: e.fill.to_array(),
                outline: e.outline.color.to_array(),
                width,
            });
        }
        indices.extend([0, 1, 2, 2, 1, 3].map(|k| first + k));
    }
    (vertices, indices)
}

struct Resources {
    pipeline: wgpu::RenderPipeline,
    uniforms: wgpu::Buffer,
    uniform_bind_group: wgpu::BindGroup,
    /// One per callback of a frame.
    slots: Vec<crate::gpu::MeshBuffers>,
    /// The slots this frame's `prepare`s took.
    slots_taken: crate::gpu::SlotCounter,
}

/// Sets up the ellipse layer for `render_state` (where the platform creates
/// its renderer); true: any adapter can draw it. Without it, ellipses are
/// egui shapes.
pub fn install(render_state: &egui_wgpu::RenderState) -> bool {
    let device = &render_state.device;
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("ellipse layer"),
        source: wgpu::ShaderSource::Wgsl(crate::gpu::with_linear_from_gamma(SHADER).into()),
    });
    let uniform_layout =
        crate::gpu::uniform_layout(device, "ellipse layer", wgpu::ShaderStages::VERTEX);
    let uniforms = crate::gpu::growable_buffer(
        device,
        "ellipse layer",
        std::mem::size_of::<ScreenUniforms>() as u64,
        wgpu::BufferUsages::UNIFORM,
    );
    let uniform_bind_group =
        crate::gpu::uniform_bind_group(device, "ellipse layer", &uniform_layout, &uniforms);
    let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("ellipse layer"),
        bind_group_layouts: &[Some(&uniform_layout)],
        immediate_size: 0,
    });
    let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("ellipse layer"),
        layout: Some(&layout),
        vertex: wgpu::VertexState {
            module: &module,
            entry_point: Some("vs_main"),
            compilation_options: wgpu::PipelineCompilationOptions::default(),
            buffers: &[Some(wgpu::VertexBufferLayout {
                array_stride: std::mem::size_of::<SplatVertex>() as u64,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &wgpu::vertex_attr_array![
                    0 => Float32x2, 1 => Float32x2, 2 => Unorm8x4, 3 => Unorm8x4, 4 => Float32
                ],
            })],
        },
        primitive: wgpu::PrimitiveState::default(),
        depth_stencil: None,
        multisample: wgpu::MultisampleState::default(),
        fragment: Some(wgpu::FragmentState {
            module: &module,
            entry_point: Some(if render_state.target_format.is_srgb() {
                "fs_main_linear"
            } else {
                "fs_main"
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
    render_state
        .renderer
        .write()
        .callback_resources
        .insert(Resources {
            pipeline,
            uniforms,
            uniform_bind_group,
            slots: Vec::new(),
            slots_taken: crate::gpu::SlotCounter::default(),
        });
    true
}

/// Whether ellipses go through this layer in `ctx` (the studio says so
/// each frame where the platform installed it).
pub fn set_available(ctx: &egui::Context, available: bool) {
    ctx.data_mut(|d| d.insert_temp(availability_id(), available));
}

fn availability_id() -> egui::Id {
    egui::Id::unique("lfd-studio ellipse layer")
}

/// Adds `ellipses` to `painter` (in order, each outline over its fill)
/// through the layer; false (nothing added) where it is not available:
/// the caller draws them itself.
pub fn paint(painter: &egui::Painter, ellipses: &[OutlinedEllipse]) -> bool {
    let available = painter
        .ctx()
        .data(|d| d.get_temp::<bool>(availability_id()))
        .unwrap_or(false);
    if !available {
        return false;
    }
    let margin = ellipses
        .iter()
        .map(|e| 0.5 * e.outline.width)
        .fold(0.0, f32::max)
        + 1.0;
    let Some(bounds) = ellipses
        .iter()
        .map(|e| e.ellipse.bounds().expand(margin))
        .reduce(Rect::union)
    else {
        return true;
    };
    let area = bounds.intersect(painter.clip_rect());
    if !area.is_positive() {
        return true;
    }
    let callback = EllipseCallback {
        quads: quads(ellipses, painter.ctx().pixels_per_point()),
        slot: AtomicUsize::new(usize::MAX),
    };
    painter.add(egui_wgpu::Callback::new_paint_callback(area, callback));
    true
}

struct EllipseCallback {
    quads: (Vec<SplatVertex>, Vec<u32>),
    /// The slot `prepare` wrote into, for `paint`.
    slot: AtomicUsize,
}

impl egui_wgpu::CallbackTrait for EllipseCallback {
    fn prepare(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        screen: &egui_wgpu::ScreenDescriptor,
        _encoder: &mut wgpu::CommandEncoder,
        resources: &mut egui_wgpu::CallbackResources,
    ) -> Vec<wgpu::CommandBuffer> {
        let Some(res) = resources.get_mut::<Resources>() else {
            return Vec::new();
        };
        let ppp = screen.pixels_per_point;
        let uniforms = ScreenUniforms {
            size: crate::gpu::screen_size_in_points(screen),
            pixels_per_point: ppp,
            unused: 0.0,
        };
        queue.write_buffer(&res.uniforms, 0, bytemuck::bytes_of(&uniforms));
        let index = res.slots_taken.take();
        self.slot.store(index, Ordering::Relaxed);
        while res.slots.len() <= index {
            res.slots
                .push(crate::gpu::MeshBuffers::new(device, "ellipse layer"));
        }
        let (vertices, indices) = &self.quads;
        res.slots[index].write(
            device,
            queue,
            "ellipse layer",
            bytemuck::cast_slice(vertices),
            indices,
        );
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
        let Some(buffers) = res.slots.get(self.slot.load(Ordering::Relaxed)) else {
            return;
        };
        // The quads are placed in screen coordinates; the clip still holds.
        crate::gpu::whole_screen_viewport(render_pass, &info);
        render_pass.set_pipeline(&res.pipeline);
        render_pass.set_bind_group(0, &res.uniform_bind_group, &[]);
        let (vertices, indices) = &self.quads;
        buffers.draw(
            render_pass,
            std::mem::size_of_val(vertices.as_slice()) as u64,
            indices.len() as u32,
        );
    }
}
