//! The debug overlay of the active cells' outlines: each cell's 12 edges, drawn
//! as lines over a frame's colour (4 bytes per cell: its linear index).

use wgpu::util::DeviceExt;

use super::pipeline::bind_group_layout_entries;
use super::targets::COLOR_FORMAT;
use super::{BufferBytes, check_binding, shaders};
use crate::dense::linear_index;
use crate::{GpuContext, RenderError};
use cellmarch_field::ActiveCells;

/// The pass.
pub struct CellOutlines {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    cells: wgpu::Buffer,
    count: u32,
    bytes: BufferBytes,
}

impl CellOutlines {
    /// Uploads the indices of `active`'s cells.
    pub fn new(ctx: &GpuContext, active: &ActiveCells) -> Result<Self, RenderError> {
        let dims = active.grid().dims;
        let ids: Vec<u32> = (0..active.len())
            .map(|n| linear_index(dims, active.cell_index(n)) as u32)
            .collect();
        let bytes = ids.len() as u64 * 4;
        check_binding(ctx, "the outlines' cell indices", bytes)?;
        let contents: &[u8] = if ids.is_empty() {
            &[0; 4]
        } else {
            bytemuck::cast_slice(&ids)
        };
        let cells = ctx.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("outline cells"),
            contents,
            usage: wgpu::BufferUsages::STORAGE,
        });
        let layout = layout(&ctx.device);
        Ok(Self {
            pipeline: pipeline(&ctx.device, &layout),
            layout,
            cells,
            count: ids.len() as u32,
            bytes: BufferBytes {
                name: "outline cells",
                bytes,
            },
        })
    }

    /// The buffer's size.
    pub fn bytes(&self) -> BufferBytes {
        self.bytes
    }

    /// Draws the outlines over `color` (which keeps what it holds) where they
    /// are not hidden behind the surface of `z` by more than a cell.
    pub fn draw(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        uniforms: &wgpu::Buffer,
        color: &wgpu::Texture,
        z: &wgpu::Texture,
    ) {
        let z_view = z.create_view(&Default::default());
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("cell outlines"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: uniforms.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: self.cells.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::TextureView(&z_view),
                },
            ],
        });
        let view = color.create_view(&Default::default());
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("cell outlines"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Load,
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &bind_group, &[]);
        pass.draw(0..24, 0..self.count);
    }
}

/// The uniforms, the cells, and Z as an unfilterable texture.
fn layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    let mut entries = bind_group_layout_entries(1);
    entries.push(super::pipeline::fragment_texture_entry(2));
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("cell outlines"),
        entries: &entries,
    })
}

fn pipeline(device: &wgpu::Device, layout: &wgpu::BindGroupLayout) -> wgpu::RenderPipeline {
    let module = shaders::module(device, "cell outlines", &shaders::cell_outlines());
    let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("cell outlines"),
        bind_group_layouts: &[Some(layout)],
        immediate_size: 0,
    });
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("cell outlines"),
        layout: Some(&pipeline_layout),
        vertex: wgpu::VertexState {
            module: &module,
            entry_point: Some("vs_main"),
            compilation_options: Default::default(),
            buffers: &[],
        },
        primitive: wgpu::PrimitiveState {
            topology: wgpu::PrimitiveTopology::LineList,
            ..Default::default()
        },
        depth_stencil: None,
        multisample: Default::default(),
        fragment: Some(wgpu::FragmentState {
            module: &module,
            entry_point: Some("fs_main"),
            compilation_options: Default::default(),
            targets: &[Some(wgpu::ColorTargetState {
                format: COLOR_FORMAT,
                blend: Some(wgpu::BlendState::ALPHA_BLENDING),
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        multiview_mask: None,
        cache: None,
    })
}
