//! The wgpu pieces the studio's own render passes share (the arm view's
//! scene, the tube and ellipse layers): bind group layouts and groups of one
//! uniform buffer or one sampled texture, a bilinear sampler, 2D texture
//! views, vertex and index buffers that grow.

use eframe::egui_wgpu::wgpu;

/// A layout of one uniform buffer at binding 0.
pub fn uniform_layout(
    device: &wgpu::Device,
    label: &str,
    visibility: wgpu::ShaderStages,
) -> wgpu::BindGroupLayout {
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some(label),
        entries: &[wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        }],
    })
}

/// `buffer` bound as the uniform of a [`uniform_layout`].
pub fn uniform_bind_group(
    device: &wgpu::Device,
    label: &str,
    layout: &wgpu::BindGroupLayout,
    buffer: &wgpu::Buffer,
) -> wgpu::BindGroup {
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(label),
        layout,
        entries: &[wgpu::BindGroupEntry {
            binding: 0,
            resource: buffer.as_entire_binding(),
        }],
    })
}

/// A layout of a filterable 2D texture (binding 0) and its sampler
/// (binding 1) for a fragment shader.
pub fn texture_layout(device: &wgpu::Device, label: &str) -> wgpu::BindGroupLayout {
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some(label),
        entries: &[
            wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Texture {
                    multisampled: false,
                    sample_type: wgpu::TextureSampleType::Float { filterable: true },
                    view_dimension: wgpu::TextureViewDimension::D2,
                },
                count: None,
            },
            wgpu::BindGroupLayoutEntry {
                binding: 1,
                visibility: wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                count: None,
            },
        ],
    })
}

/// `view` and `sampler` bound as a [`texture_layout`].
pub fn texture_bind_group(
    device: &wgpu::Device,
    label: &str,
    layout: &wgpu::BindGroupLayout,
    view: &wgpu::TextureView,
    sampler: &wgpu::Sampler,
) -> wgpu::BindGroup {
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some(label),
        layout,
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::TextureView(view),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: wgpu::BindingResource::Sampler(sampler),
            },
        ],
    })
}

/// Bilinear filtering, clamped to the edge.
pub fn linear_sampler(device: &wgpu::Device, label: &str) -> wgpu::Sampler {
    device.create_sampler(&wgpu::SamplerDescriptor {
        label: Some(label),
        mag_filter: wgpu::FilterMode::Linear,
        min_filter: wgpu::FilterMode::Linear,
        ..Default::default()
    })
}

/// A view of a new 2D texture of one mip level.
pub fn texture_view(
    device: &wgpu::Device,
    label: &str,
    size: [u32; 2],
    format: wgpu::TextureFormat,
    sample_count: u32,
    usage: wgpu::TextureUsages,
) -> wgpu::TextureView {
    device
        .create_texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size: wgpu::Extent3d {
                width: size[0],
                height: size[1],
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage,
            view_formats: &[],
        })
        .create_view(&wgpu::TextureViewDescriptor::default())
}

/// A vertex and an index buffer that grow (to powers of two) as a mesh
/// needs, rewritten each frame: what a paint callback draws from.
pub struct MeshBuffers {
    pub vertices: wgpu::Buffer,
    pub indices: wgpu::Buffer,
}

impl MeshBuffers {
    pub fn new(device: &wgpu::Device, label: &str) -> Self {
        Self {
            vertices: growable_buffer(device, label, 0, wgpu::BufferUsages::VERTEX),
            indices: growable_buffer(device, label, 0, wgpu::BufferUsages::INDEX),
        }
    }

    /// Writes `vertices` and `indices` (u32), growing the buffers first
    /// where they are too small.
    pub fn write(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        label: &str,
        vertices: &[u8],
        indices: &[u32],
    ) {
        let index_bytes: &[u8] = bytemuck::cast_slice(indices);
        for (buffer, bytes, usage) in [
            (&mut self.vertices, vertices, wgpu::BufferUsages::VERTEX),
            (&mut self.indices, index_bytes, wgpu::BufferUsages::INDEX),
        ] {
            if buffer.size() < bytes.len() as u64 {
                *buffer = growable_buffer(device, label, bytes.len() as u64, usage);
            }
            queue.write_buffer(buffer, 0, bytes);
        }
    }

    /// Draws the first `index_count` indices of what was written.
    pub fn draw(&self, pass: &mut wgpu::RenderPass<'_>, vertex_bytes: u64, index_count: u32) {
        pass.set_vertex_buffer(0, self.vertices.slice(..vertex_bytes));
        pass.set_index_buffer(
            self.indices.slice(..u64::from(index_count) * 4),
            wgpu::IndexFormat::Uint32,
        );
        pass.draw_indexed(0..index_count, 0, 0..1);
    }
}

/// A buffer of at least `bytes` (a power of two, at least 256) that can be
/// written to.
pub fn growable_buffer(
    device: &wgpu::Device,
    label: &str,
    bytes: u64,
    usage: wgpu::BufferUsages,
) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: bytes.next_power_of_two().max(256),
        usage: usage | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

/// Which of a layer's per-callback slots the next `prepare` of this frame
/// takes (a frame may paint a layer several times); `start_frame` in the
/// callbacks' `finish_prepare`.
#[derive(Default)]
pub struct SlotCounter {
    next: usize,
}

impl SlotCounter {
    pub fn take(&mut self) -> usize {
        self.next += 1;
        self.next - 1
    }

    pub fn start_frame(&mut self) {
        self.next = 0;
    }
}

/// egui's sRGB decoding (`linear_from_gamma`) for shaders that draw into
/// an sRGB target, as egui's own shader does there.
pub const LINEAR_FROM_GAMMA: &str = r"
fn linear_from_gamma(gamma: vec3<f32>) -> vec3<f32> {
    let cutoff = gamma < vec3<f32>(0.04045);
    let lower = gamma / vec3<f32>(12.92);
    let higher = pow((gamma + vec3<f32>(0.055)) / vec3<f32>(1.055), vec3<f32>(2.4));
    return select(higher, lower, cutoff);
}
";

/// `shader` with [`LINEAR_FROM_GAMMA`] after it.
pub fn with_linear_from_gamma(shader: &str) -> String {
    format!("{shader}{LINEAR_FROM_GAMMA}")
}

/// The screen's size in points (what the layers place their quads in).
pub fn screen_size_in_points(screen: &eframe::egui_wgpu::ScreenDescriptor) -> [f32; 2] {
    let ppp = screen.pixels_per_point;
    [
        screen.size_in_pixels[0] as f32 / ppp,
        screen.size_in_pixels[1] as f32 / ppp,
    ]
}

/// A paint callback's viewport over the whole screen instead of its rect:
/// the layers place their quads in screen coordinates (the clip still
/// holds).
pub fn whole_screen_viewport(
    render_pass: &mut wgpu::RenderPass<'_>,
    info: &egui::PaintCallbackInfo,
) {
    let [width, height] = info.screen_size_px;
    render_pass.set_viewport(0.0, 0.0, width as f32, height as f32, 0.0, 1.0);
}
