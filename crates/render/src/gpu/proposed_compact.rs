//! `proposed`, compact layout: per active cell 27 Bernstein values (108 bytes)
//! and its cell index in 24 bits (32 bits on grids of more than 2^24 cells),
//! so at most 111 bytes per cell (112 on the largest grids); the vertex shader
//! makes each cube from the vertex and instance index (an indexed draw of 36
//! indices, so that 8 vertices are shaded per cube). The `exact` method is this
//! pass with `shaders/exact.wgsl`: it draws each cell's surface box (where its
//! polynomial can vanish, 8 bytes more per cell) instead of the cube, and drops
//! the cells that clipping shows to hold no zero.

use wgpu::util::DeviceExt;

use super::pipeline::{Attachments, Raster, bind_group, bind_group_layout, render_pipeline, render_pipeline_into};
use super::{BufferBytes, CUBE, check_binding, shaders};
use crate::dense::linear_index;
use crate::{DepthMode, GpuContext, RenderError};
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

/// Which fragment shader draws the cells.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CellShader {
    /// `shaders/proposed_compact.wgsl`: the march, on the cells' cubes.
    Proposed,
    /// `shaders/exact.wgsl`: root isolation, on the cells' surface boxes.
    Exact,
}

/// How the cells are drawn: the vertex shader and whether it is indexed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum CellGeometry {
    /// Each cell's cube as 36 vertices, no index buffer (12 triangles, 36 vertices shaded).
    Cube36,
    /// Each cell's cube, indexed (12 triangles, 8 vertices shaded).
    Cube,
    /// Each cell's surface box, indexed (`exact` only).
    SurfaceBox,
}

impl CellGeometry {
    fn vertex_entry(self) -> &'static str {
        match self {
            Self::Cube36 => "vs_cube36",
            Self::Cube => "vs_main",
            Self::SurfaceBox => "vs_box",
        }
    }
}

/// The pass.
pub struct ProposedCompact {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    bind_group: wgpu::BindGroup,
    shader: CellShader,
    cells: CellBuffers,
    cube: wgpu::Buffer,
}

impl ProposedCompact {
    /// Uploads the active cells in draw order `order` (indices into `active`), to
    /// be drawn with `shader`, writing the depth of `depth`.
    pub fn new(
        ctx: &GpuContext,
        uniforms: &wgpu::Buffer,
        active: &ActiveCells,
        order: &[u32],
        shader: CellShader,
        depth: DepthMode,
    ) -> Result<Self, RenderError> {
        let cells = CellBuffers::new(ctx, active, order, shader)?;
        let cube = ctx.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("cube indices"),
            contents: bytemuck::cast_slice(&CUBE),
            usage: wgpu::BufferUsages::INDEX,
        });
        let layout = bind_group_layout(&ctx.device, "proposed compact", cells.storage.len() as u32);
        let bind_group = cells.bind_group(&ctx.device, &layout, uniforms);
        let geometry = shader.geometry();
        let raster = Raster {
            cull: wgpu::Face::Back,
            depth_compare: wgpu::CompareFunction::Less,
            depth_write: true,
            vertex_buffers: &[],
            vertex_entry: geometry.vertex_entry(),
            fragment_entry: match depth {
                DepthMode::Face => "fs_main",
                DepthMode::Hit => "fs_hit_depth",
            },
        };
        let pipeline = render_pipeline(&ctx.device, "proposed compact", shader.source(), &layout, raster);
        Ok(Self {
            pipeline,
            layout,
            bind_group,
            shader,
            cells,
            cube,
        })
    }

    /// Replaces the cells by those of `active` in draw order `order` (a new
    /// isovalue, a new draw order), keeping the pipeline: only the cells'
    /// buffers are made and uploaded again.
    pub fn replace_cells(
        &mut self,
        ctx: &GpuContext,
        uniforms: &wgpu::Buffer,
        active: &ActiveCells,
        order: &[u32],
    ) -> Result<(), RenderError> {
        let cells = CellBuffers::new(ctx, active, order, self.shader)?;
        if cells.index_bits != self.cells.index_bits {
            return Err(RenderError::BadSetting {
                what: "cells",
                message: "the new cells' grid needs another index width: make a new renderer".into(),
            });
        }
        self.bind_group = cells.bind_group(&ctx.device, &self.layout, uniforms);
        self.cells = cells;
        Ok(())
    }

    /// Bits per stored cell index, for the uniforms.
    pub fn index_bits(&self) -> u32 {
        self.cells.index_bits
    }

    /// The storage buffers, in binding order from binding 1.
    pub fn buffers(&self) -> &[wgpu::Buffer] {
        &self.cells.storage
    }

    /// The fragment shader.
    pub fn shader(&self) -> CellShader {
        self.shader
    }

    /// The geometry of the real draw.
    pub fn geometry(&self) -> CellGeometry {
        self.shader.geometry()
    }

    /// A pipeline over the same cells with the bind group layout of [`Self::bind_group`]:
    /// `geometry`'s vertex shader, the fragment shader `fragment_entry`, no depth
    /// writes (a discard-only raster floor, or the real shader without them).
    pub fn pipeline_with(
        &self,
        device: &wgpu::Device,
        geometry: CellGeometry,
        fragment_entry: &str,
    ) -> wgpu::RenderPipeline {
        let raster = Raster {
            cull: wgpu::Face::Back,
            depth_compare: wgpu::CompareFunction::Less,
            depth_write: false,
            vertex_buffers: &[],
            vertex_entry: geometry.vertex_entry(),
            fragment_entry,
        };
        render_pipeline(
            device,
            "compact cells, variant",
            self.shader.source(),
            &self.layout,
            raster,
        )
    }

    /// A pipeline of the same cells into a host's render pass: one colour
    /// target of `color_format`, the host's depth buffer of `depth_format`
    /// compared with `depth_compare`, and the depth of `depth`.
    pub fn host_pipeline(
        &self,
        device: &wgpu::Device,
        color_format: wgpu::TextureFormat,
        depth_format: wgpu::TextureFormat,
        depth_compare: wgpu::CompareFunction,
        depth: DepthMode,
    ) -> wgpu::RenderPipeline {
        let raster = Raster {
            cull: wgpu::Face::Back,
            depth_compare,
            depth_write: true,
            vertex_buffers: &[],
            vertex_entry: self.geometry().vertex_entry(),
            fragment_entry: match depth {
                DepthMode::Face => "fs_host",
                DepthMode::Hit => "fs_host_hit_depth",
            },
        };
        let attachments = Attachments {
            colors: &[Some(color_format.into())],
            depth_format,
        };
        render_pipeline_into(
            device,
            "compact cells, into a host's pass",
            self.shader.source(),
            &self.layout,
            raster,
            &attachments,
        )
    }

    /// The bind group of the uniforms and [`Self::buffers`].
    pub fn bind_group(&self) -> &wgpu::BindGroup {
        &self.bind_group
    }

    /// Records the draw.
    pub fn draw(&self, pass: &mut wgpu::RenderPass<'_>) {
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &self.bind_group, &[]);
        self.draw_with(pass, self.geometry());
    }

    /// Records the draw of the cells as `geometry` with the pipeline and bind group already set.
    pub fn draw_with(&self, pass: &mut wgpu::RenderPass<'_>, geometry: CellGeometry) {
        let count = self.cells.count;
        if count == 0 {
            return;
        }
        match geometry {
            CellGeometry::Cube36 => pass.draw(0..36, 0..count),
            CellGeometry::Cube | CellGeometry::SurfaceBox => {
                pass.set_index_buffer(self.cube.slice(..), wgpu::IndexFormat::Uint32);
                pass.draw_indexed(0..36, 0, 0..count);
            }
        }
    }

    /// Bytes on the device, per buffer.
    pub fn bytes(&self) -> Vec<BufferBytes> {
        let mut bytes = self.cells.bytes.clone();
        bytes.push(BufferBytes {
            name: "cube indices (36 u32)",
            bytes: size_of_val(&CUBE) as u64,
        });
        bytes
    }
}

/// The cells' storage buffers: coefficients, cell indices, and for `exact`
/// the surface boxes.
struct CellBuffers {
    storage: Vec<wgpu::Buffer>,
    bytes: Vec<BufferBytes>,
    count: u32,
    index_bits: u32,
}

impl CellBuffers {
    fn new(ctx: &GpuContext, active: &ActiveCells, order: &[u32], shader: CellShader) -> Result<Self, RenderError> {
        let dims = active.grid().dims;
        if active.grid().cell_count() > u64::from(u32::MAX) {
            return Err(RenderError::BadSetting {
                what: "--layout compact",
                message: format!("grid {dims:?} has more than 2^32 cells; the compact layout indexes cells in 32 bits"),
            });
        }
        let (order, boxes) = match shader {
            CellShader::Proposed => (order.to_vec(), Vec::new()),
            CellShader::Exact => surface_boxes(active, order),
        };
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
        check_binding(ctx, "the compact layout's coefficients", bernstein.len() as u64 * 4)?;
        let buffer = |label: &str, data: &[u8], usage: wgpu::BufferUsages| {
            ctx.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: nonempty(data),
                usage,
            })
        };
        let mut storage = vec![
            buffer(
                "compact coefficients",
                bytemuck::cast_slice(&bernstein),
                wgpu::BufferUsages::STORAGE,
            ),
            buffer(
                "compact cell indices",
                bytemuck::cast_slice(&ids),
                wgpu::BufferUsages::STORAGE,
            ),
        ];
        let mut bytes = vec![
            BufferBytes {
                name: "coefficients (27 f32 Bernstein per cell)",
                bytes: bernstein.len() as u64 * 4,
            },
            BufferBytes {
                name: "cell indices (24 or 32 bits per cell)",
                bytes: ids.len() as u64 * 4,
            },
        ];
        if shader == CellShader::Exact {
            storage.push(buffer(
                "surface boxes",
                bytemuck::cast_slice(&boxes),
                wgpu::BufferUsages::STORAGE,
            ));
            bytes.push(BufferBytes {
                name: "surface boxes (6 bytes in 2 words per cell)",
                bytes: boxes.len() as u64 * 4,
            });
        }
        Ok(Self {
            storage,
            bytes,
            count: order.len() as u32,
            index_bits,
        })
    }

    fn bind_group(
        &self,
        device: &wgpu::Device,
        layout: &wgpu::BindGroupLayout,
        uniforms: &wgpu::Buffer,
    ) -> wgpu::BindGroup {
        bind_group(device, layout, uniforms, &self.storage.iter().collect::<Vec<_>>())
    }
}

impl CellShader {
    /// The geometry this shader's real draw uses.
    pub fn geometry(self) -> CellGeometry {
        match self {
            Self::Proposed => CellGeometry::Cube,
            Self::Exact => CellGeometry::SurfaceBox,
        }
    }

    /// The WGSL.
    pub fn source(self) -> &'static str {
        match self {
            Self::Proposed => shaders::PROPOSED_COMPACT,
            Self::Exact => shaders::EXACT,
        }
    }
}

/// The cells of `order` that may hold a zero after clipping, and their packed surface boxes.
fn surface_boxes(active: &ActiveCells, order: &[u32]) -> (Vec<u32>, Vec<u32>) {
    use rayon::prelude::*;
    let boxes: Vec<Option<[u32; 2]>> = order
        .par_iter()
        .map(|&n| active.cells()[n as usize].surface_box().map(|b| b.pack()))
        .collect();
    order.iter().zip(boxes).filter_map(|(&n, b)| b.map(|b| (n, b))).fold(
        (Vec::new(), Vec::new()),
        |(mut kept, mut words), (n, b)| {
            kept.push(n);
            words.extend(b);
            (kept, words)
        },
    )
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
