//! `conventional`: every cell's 27 Bernstein values densely in up to four
//! storage buffers; the domain's box is drawn and every ray marched through it.

use wgpu::util::DeviceExt;

use super::pipeline::{Raster, bind_group, bind_group_layout, render_pipeline};
use super::{BufferBytes, shaders};
use crate::{GpuContext, RenderError, dense_cells};
use cellmarch_field::Spline;

/// Storage buffers the shader reads the cells from.
pub const CHUNKS: u32 = 4;
const CELL_BYTES: u64 = super::proposed_compact::CELL_WORDS as u64 * 4;

/// The pass.
pub struct Conventional {
    pipeline: wgpu::RenderPipeline,
    bind_group: wgpu::BindGroup,
    cells_per_chunk: u32,
    bytes: Vec<BufferBytes>,
}

impl Conventional {
    /// The cells one chunk holds on this device.
    pub fn cells_per_chunk(ctx: &GpuContext) -> u64 {
        (ctx.max_binding().min(ctx.max_buffer()) / CELL_BYTES).min(u64::from(u32::MAX))
    }

    /// Checks that every cell fits the device, before anything is allocated.
    pub fn check_fits(ctx: &GpuContext, spline: &Spline) -> Result<(), RenderError> {
        let cells = spline.grid().cell_count();
        let per = Self::cells_per_chunk(ctx);
        if cells > per * u64::from(CHUNKS) {
            return Err(RenderError::TooLarge {
                what: format!("conventional's dense coefficients of {cells} cells (27 f32 each)"),
                needed: cells * CELL_BYTES,
                available: per * u64::from(CHUNKS) * CELL_BYTES,
            });
        }
        Ok(())
    }

    /// Uploads every cell of `spline`.
    pub fn new(ctx: &GpuContext, uniforms: &wgpu::Buffer, spline: &Spline) -> Result<Self, RenderError> {
        Self::check_fits(ctx, spline)?;
        let per = Self::cells_per_chunk(ctx) as usize;
        let cells = dense_cells(spline);
        let mut buffers = Vec::new();
        let mut bytes = Vec::new();
        for (n, chunk) in cells.chunks(per).enumerate() {
            let data: &[u8] = bytemuck::cast_slice(chunk);
            bytes.push(BufferBytes {
                name: ["chunk 0", "chunk 1", "chunk 2", "chunk 3"][n],
                bytes: data.len() as u64,
            });
            buffers.push(ctx.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("conventional chunk"),
                contents: data,
                usage: wgpu::BufferUsages::STORAGE,
            }));
        }
        while buffers.len() < CHUNKS as usize {
            buffers.push(ctx.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("unused chunk"),
                size: CELL_BYTES,
                usage: wgpu::BufferUsages::STORAGE,
                mapped_at_creation: false,
            }));
        }
        let layout = bind_group_layout(&ctx.device, "conventional", CHUNKS);
        let raster = Raster {
            cull: wgpu::Face::Front,
            depth_compare: wgpu::CompareFunction::Always,
            depth_write: false,
            vertex_buffers: &[],
            vertex_entry: "vs_main",
            fragment_entry: "fs_main",
        };
        let pipeline = render_pipeline(
            &ctx.device,
            "conventional",
            &shaders::conventional(),
            &[&layout],
            raster,
        );
        let refs: Vec<&wgpu::Buffer> = buffers.iter().collect();
        Ok(Self {
            bind_group: bind_group(&ctx.device, &layout, uniforms, &refs),
            pipeline,
            cells_per_chunk: per as u32,
            bytes,
        })
    }

    /// Cells per storage chunk, for the uniforms.
    pub fn chunk_cells(&self) -> u32 {
        self.cells_per_chunk
    }

    /// Records the draw.
    pub fn draw(&self, pass: &mut wgpu::RenderPass<'_>) {
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &self.bind_group, &[]);
        pass.draw(0..36, 0..1);
    }

    /// Bytes on the device, per buffer.
    pub fn bytes(&self) -> &[BufferBytes] {
        &self.bytes
    }
}
