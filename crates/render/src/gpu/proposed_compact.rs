//! `proposed`, compact layout: one storage buffer of [`CompactCell`]s; the
//! vertex shader makes each cube from the vertex and instance index.

use wgpu::util::DeviceExt;

use super::pipeline::{Raster, bind_group, bind_group_layout, render_pipeline};
use super::{BufferBytes, check_binding, shaders};
use crate::dense::linear_index;
use crate::{GpuContext, RenderError};
use cellmarch_field::{ActiveCells, BernsteinCell};

/// One active cell on the device. Must be kept in sync with `CompactCell` in
/// `shaders/proposed_compact.wgsl`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct CompactCell {
    /// The 27 Bernstein control values.
    pub bernstein: [f32; 27],
    /// The cell's linear index (k * ny + j) * nx + i.
    pub index: u32,
}

/// The pass.
pub struct ProposedCompact {
    pipeline: wgpu::RenderPipeline,
    bind_group: wgpu::BindGroup,
    count: u32,
    bytes: Vec<BufferBytes>,
}

impl ProposedCompact {
    /// Uploads the active cells in draw order `order` (indices into `active`).
    pub fn new(
        ctx: &GpuContext,
        uniforms: &wgpu::Buffer,
        active: &ActiveCells,
        order: &[u32],
    ) -> Result<Self, RenderError> {
        let dims = active.grid().dims;
        if active.grid().cell_count() > u64::from(u32::MAX) {
            return Err(RenderError::BadSetting {
                what: "--layout compact",
                message: format!("grid {dims:?} has more than 2^32 cells; the compact layout indexes cells in 32 bits"),
            });
        }
        let bytes = order.len() as u64 * size_of::<CompactCell>() as u64;
        check_binding(ctx, "the compact layout's cells", bytes)?;
        let cells: Vec<CompactCell> = order
            .iter()
            .map(|&n| {
                let BernsteinCell(b) = active.cells()[n as usize];
                CompactCell {
                    bernstein: b,
                    index: linear_index(dims, active.cell_index(n as usize)) as u32,
                }
            })
            .collect();
        let buffer = ctx.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("compact cells"),
            contents: nonempty(bytemuck::cast_slice(&cells)),
            usage: wgpu::BufferUsages::STORAGE,
        });
        let layout = bind_group_layout(&ctx.device, "proposed compact", 1);
        let raster = Raster {
            cull: wgpu::Face::Back,
            depth_compare: wgpu::CompareFunction::Less,
            depth_write: true,
            vertex_buffers: &[],
        };
        let pipeline = render_pipeline(
            &ctx.device,
            "proposed compact",
            shaders::PROPOSED_COMPACT,
            &layout,
            raster,
        );
        Ok(Self {
            bind_group: bind_group(&ctx.device, &layout, uniforms, &[&buffer]),
            pipeline,
            count: order.len() as u32,
            bytes: vec![BufferBytes {
                name: "cells (27 f32 + u32 index)",
                bytes,
            }],
        })
    }

    /// Records the draw.
    pub fn draw(&self, pass: &mut wgpu::RenderPass<'_>) {
        if self.count == 0 {
            return;
        }
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &self.bind_group, &[]);
        pass.draw(0..36, 0..self.count);
    }

    /// Bytes on the device, per buffer.
    pub fn bytes(&self) -> &[BufferBytes] {
        &self.bytes
    }
}

/// wgpu refuses empty buffers: an empty upload becomes one zeroed word.
pub fn nonempty(bytes: &[u8]) -> &[u8] {
    if bytes.is_empty() { &[0; 4] } else { bytes }
}
