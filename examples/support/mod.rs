//! What a host application has of its own, for the examples and
//! `tests/compositing.rs`: a mesh (a box) drawn by its own pipeline, and an
//! offscreen colour and depth target it can read back. Nothing here is
//! cellmarch's API.

#![allow(dead_code, reason = "each example uses a different part")]

use glam::{Mat4, Vec3};
use wgpu::util::DeviceExt;

/// The uniforms of `mesh_box.wgsl`.
#[repr(C)]
#[derive(Debug, Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct MeshUniforms {
    view_proj: [[f32; 4]; 4],
    model: [[f32; 4]; 4],
    lo: [f32; 4],
    hi: [f32; 4],
    color: [f32; 4],
    shade: [f32; 4],
}

/// A box lo..hi under a model matrix, in one colour (faces shaded or not).
pub struct MeshBox {
    pipeline: wgpu::RenderPipeline,
    uniforms: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
}

/// Where the box is and how it looks.
#[derive(Debug, Clone, Copy)]
pub struct BoxPlacement {
    /// Its corners before `model`.
    pub lo: Vec3,
    /// See `lo`.
    pub hi: Vec3,
    /// Model to world.
    pub model: Mat4,
    /// Linear RGB.
    pub color: [f32; 3],
    /// Shade the faces apart (else every pixel is `color` exactly).
    pub shade: bool,
}

impl MeshBox {
    /// The pipeline, for a pass of these attachments (depth test `Less`).
    pub fn new(device: &wgpu::Device, color_format: wgpu::TextureFormat, depth_format: wgpu::TextureFormat) -> Self {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("mesh box"),
            source: wgpu::ShaderSource::Wgsl(include_str!("mesh_box.wgsl").into()),
        });
        let uniforms = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("mesh box uniforms"),
            contents: bytemuck::bytes_of(&MeshUniforms::zeroed()),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        });
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("mesh box"),
            layout: None,
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: Some(wgpu::DepthStencilState {
                format: depth_format,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Less),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets: &[Some(color_format.into())],
            }),
            multiview_mask: None,
            cache: None,
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("mesh box"),
            layout: &pipeline.get_bind_group_layout(0),
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: uniforms.as_entire_binding(),
            }],
        });
        Self {
            pipeline,
            uniforms,
            bind_group,
        }
    }

    /// Writes the box's uniforms for the host's `view_proj`.
    pub fn update(&self, queue: &wgpu::Queue, view_proj: Mat4, placement: &BoxPlacement) {
        let v4 = |v: Vec3| [v.x, v.y, v.z, 1.0];
        let c = placement.color;
        let u = MeshUniforms {
            view_proj: view_proj.to_cols_array_2d(),
            model: placement.model.to_cols_array_2d(),
            lo: v4(placement.lo),
            hi: v4(placement.hi),
            color: [c[0], c[1], c[2], 1.0],
            shade: [if placement.shade { 1.0 } else { 0.0 }; 4],
        };
        queue.write_buffer(&self.uniforms, 0, bytemuck::bytes_of(&u));
    }

    /// Records the box.
    pub fn draw(&self, pass: &mut wgpu::RenderPass<'_>) {
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &self.bind_group, &[]);
        pass.draw(0..36, 0..1);
    }
}

use bytemuck::Zeroable;

/// An offscreen colour target (RGBA8, sRGB) and depth buffer (Depth32Float).
pub struct Offscreen {
    /// The colour.
    pub color: wgpu::Texture,
    /// The depth buffer.
    pub depth: wgpu::Texture,
    width: u32,
    height: u32,
}

/// The colour format of [`Offscreen`].
pub const OFFSCREEN_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
/// The depth format of [`Offscreen`] and the examples' windows.
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

impl Offscreen {
    /// Targets of `width` x `height`.
    pub fn new(device: &wgpu::Device, width: u32, height: u32) -> Self {
        let texture = |format, usage, label| attachment_texture(device, width, height, format, usage, label);
        let attachment = wgpu::TextureUsages::RENDER_ATTACHMENT;
        Self {
            color: texture(
                OFFSCREEN_FORMAT,
                attachment | wgpu::TextureUsages::COPY_SRC,
                "host colour",
            ),
            depth: texture(DEPTH_FORMAT, attachment, "host depth"),
            width,
            height,
        }
    }

    /// Begins a pass over both, cleared to `background` (linear RGB) and depth 1.
    pub fn begin<'e>(&self, encoder: &'e mut wgpu::CommandEncoder, background: [f64; 3]) -> wgpu::RenderPass<'e> {
        begin_pass(
            encoder,
            &self.color.create_view(&Default::default()),
            &self.depth.create_view(&Default::default()),
            background,
        )
    }

    /// The colour, row by row from the top, sRGB bytes.
    pub fn read(&self, device: &wgpu::Device, queue: &wgpu::Queue) -> Vec<[u8; 4]> {
        let row = (self.width * 4).div_ceil(256) * 256;
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("host readback"),
            size: u64::from(row * self.height),
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let mut encoder = device.create_command_encoder(&Default::default());
        encoder.copy_texture_to_buffer(
            self.color.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(row),
                    rows_per_image: None,
                },
            },
            self.color.size(),
        );
        queue.submit([encoder.finish()]);
        buffer.slice(..).map_async(wgpu::MapMode::Read, |r| r.expect("mapped"));
        device
            .poll(wgpu::PollType::wait_indefinitely())
            .expect("the device works");
        let bytes = buffer.slice(..).get_mapped_range().expect("mapped").to_vec();
        (0..self.height as usize)
            .flat_map(|y| {
                let start = y * row as usize;
                bytes[start..start + self.width as usize * 4]
                    .chunks_exact(4)
                    .map(|p| [p[0], p[1], p[2], p[3]])
                    .collect::<Vec<_>>()
            })
            .collect()
    }
}

/// A 2D texture of `width` x `height` to render into.
pub fn attachment_texture(
    device: &wgpu::Device,
    width: u32,
    height: u32,
    format: wgpu::TextureFormat,
    usage: wgpu::TextureUsages,
    label: &str,
) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage,
        view_formats: &[],
    })
}

/// A render pass over `color` and `depth`, cleared to `background` and depth 1.
pub fn begin_pass<'e>(
    encoder: &'e mut wgpu::CommandEncoder,
    color: &wgpu::TextureView,
    depth: &wgpu::TextureView,
    background: [f64; 3],
) -> wgpu::RenderPass<'e> {
    encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some("host pass"),
        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
            view: color,
            depth_slice: None,
            resolve_target: None,
            ops: wgpu::Operations {
                load: wgpu::LoadOp::Clear(wgpu::Color {
                    r: background[0],
                    g: background[1],
                    b: background[2],
                    a: 1.0,
                }),
                store: wgpu::StoreOp::Store,
            },
        })],
        depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
            view: depth,
            depth_ops: Some(wgpu::Operations {
                load: wgpu::LoadOp::Clear(1.0),
                store: wgpu::StoreOp::Store,
            }),
            stencil_ops: None,
        }),
        timestamp_writes: None,
        occlusion_query_set: None,
        multiview_mask: None,
    })
}
