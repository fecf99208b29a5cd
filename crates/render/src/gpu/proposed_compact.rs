//! `proposed`, compact layout: per active cell 27 Bernstein values (108 bytes)
//! and its cell index in 24 bits (32 bits on grids of more than 2^24 cells),
//! so at most 111 bytes per cell (112 on the largest grids); the vertex shader
//! makes each cube from the vertex and instance index. The `exact` method is
//! this pass with `shaders/exact.wgsl` as its fragment shader.

use wgpu::util::DeviceExt;

use super::pipeline::{Raster, bind_group, bind_group_layout, render_pipeline};
use super::{BufferBytes, check_binding};
use crate::dense::linear_index;
use crate::{GpuContext, RenderError};
use cellmarch_field::ActiveCells;

/// Grids of at most this many cells store each cell index in 24 bits.
pub const PACKED_INDEX_CELLS: u64 = 1 << 24;

/// Cell indices packed as `cell_id` in `shaders/proposed_compact.wgsl` reads
/// them: 24 bits each, little-endian bit order, 4 indices per 3 words.
pub fn pack_24(ids: &[u32]) -> Vec<u32> {
    let mut words = vec![0u32; (ids.len() * 3).div_ceil(4)];
    for (n, &id) in ids.iter().enumerate() {
        let bit = n * 24;
        let (word, shift) = (bit / 32, bit % 32);
        words[word] |= id << shift;
        if shift > 8 {
            words[word + 1] |= id >> (32 - shift);
        }
    }
    words
}

/// The pass.
pub struct ProposedCompact {
    pipeline: wgpu::RenderPipeline,
    bind_group: wgpu::BindGroup,
    count: u32,
    index_bits: u32,
    bytes: Vec<BufferBytes>,
    coefficients: wgpu::Buffer,
    indices: wgpu::Buffer,
}

impl ProposedCompact {
    /// Uploads the active cells in draw order `order` (indices into `active`), to
    /// be drawn with `shader` (`shaders::PROPOSED_COMPACT` or `shaders::EXACT`).
    pub fn new(
        ctx: &GpuContext,
        uniforms: &wgpu::Buffer,
        active: &ActiveCells,
        order: &[u32],
        shader: &str,
    ) -> Result<Self, RenderError> {
        let dims = active.grid().dims;
        if active.grid().cell_count() > u64::from(u32::MAX) {
            return Err(RenderError::BadSetting {
                what: "--layout compact",
                message: format!("grid {dims:?} has more than 2^32 cells; the compact layout indexes cells in 32 bits"),
            });
        }
        let bernstein: Vec<f32> = order.iter().flat_map(|&n| active.cells()[n as usize].0).collect();
        let ids: Vec<u32> = order
            .iter()
            .map(|&n| linear_index(dims, active.cell_index(n as usize)) as u32)
            .collect();
        let index_bits = if active.grid().cell_count() <= PACKED_INDEX_CELLS {
            24
        } else {
            32
        };
        let ids = if index_bits == 24 { pack_24(&ids) } else { ids };
        let coefficient_bytes = bernstein.len() as u64 * 4;
        let index_bytes = ids.len() as u64 * 4;
        check_binding(ctx, "the compact layout's coefficients", coefficient_bytes)?;
        let storage = |label: &str, data: &[u8]| {
            ctx.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: nonempty(data),
                usage: wgpu::BufferUsages::STORAGE,
            })
        };
        let coefficients = storage("compact coefficients", bytemuck::cast_slice(&bernstein));
        let indices = storage("compact cell indices", bytemuck::cast_slice(&ids));
        let layout = bind_group_layout(&ctx.device, "proposed compact", 2);
        let raster = Raster {
            cull: wgpu::Face::Back,
            depth_compare: wgpu::CompareFunction::Less,
            depth_write: true,
            vertex_buffers: &[],
            fragment_entry: "fs_main",
        };
        let pipeline = render_pipeline(&ctx.device, "proposed compact", shader, &layout, raster);
        Ok(Self {
            bind_group: bind_group(&ctx.device, &layout, uniforms, &[&coefficients, &indices]),
            pipeline,
            coefficients,
            indices,
            count: order.len() as u32,
            index_bits,
            bytes: vec![
                BufferBytes {
                    name: "coefficients (27 f32 Bernstein per cell)",
                    bytes: coefficient_bytes,
                },
                BufferBytes {
                    name: "cell indices (24 or 32 bits per cell)",
                    bytes: index_bytes,
                },
            ],
        })
    }

    /// Bits per stored cell index, for the uniforms.
    pub fn index_bits(&self) -> u32 {
        self.index_bits
    }

    /// The coefficient and cell-index buffers (bindings 1 and 2).
    pub fn buffers(&self) -> [&wgpu::Buffer; 2] {
        [&self.coefficients, &self.indices]
    }

    /// Records the draw.
    pub fn draw(&self, pass: &mut wgpu::RenderPass<'_>) {
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &self.bind_group, &[]);
        self.draw_with(pass);
    }

    /// Records the draw of the cubes with the pipeline and bind group already set.
    pub fn draw_with(&self, pass: &mut wgpu::RenderPass<'_>) {
        if self.count > 0 {
            pass.draw(0..36, 0..self.count);
        }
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The shader's `cell_id`, in Rust.
    fn unpack(words: &[u32], n: usize) -> u32 {
        let bit = n * 24;
        let (word, shift) = (bit / 32, bit % 32);
        let mut v = words[word] >> shift;
        if shift > 8 {
            v |= words[word + 1] << (32 - shift);
        }
        v & 0xff_ffff
    }

    #[test]
    fn packed_indices_read_back() {
        let ids: Vec<u32> = (0..103u32).map(|n| n.wrapping_mul(2_654_435_761) & 0xff_ffff).collect();
        let words = pack_24(&ids);
        assert_eq!(words.len(), (103 * 3usize).div_ceil(4));
        for (n, &id) in ids.iter().enumerate() {
            assert_eq!(unpack(&words, n), id, "index {n}");
        }
    }
}
