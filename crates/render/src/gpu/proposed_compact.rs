//! `proposed`, compact layout: per active cell 27 Bernstein values (108 bytes)
//! and its cell index in 24 bits (32 bits on grids of more than 2^24 cells, 64
//! past 2^32), so at most 111 bytes per cell (112, 116), split over as
//! many storage bindings as the device's binding size needs; the vertex shader
//! makes each cube from the vertex and instance index (an indexed draw of 36
//! indices, so that 8 vertices are shaded per cube). The `exact` method is this
//! pass with `shaders/exact.wgsl`: it draws each cell's surface box (where its
//! polynomial can vanish, 8 bytes more per cell) instead of the cube, and drops
//! the cells that clipping shows to hold no zero.

use wgpu::util::DeviceExt;

use super::pipeline::{Attachments, Raster, bind_group, bind_group_layout, render_pipeline, render_pipeline_into};
use super::{BufferBytes, CUBE, shaders};
use crate::dense::linear_index;
use crate::{DepthMode, GpuContext, RenderError};
use cellmarch_field::ActiveCells;

/// Grids of at most this many cells store each cell index in 24 bits.
pub const PACKED_INDEX_CELLS: u64 = 1 << 24;

/// Words of one cell's coefficients in a chunk: its 27 Bernstein values, as f32 bits.
pub const CELL_WORDS: u32 = 27;

/// Words of one cell's surface box in a chunk (`SurfaceBox::pack`), after the indices.
pub const BOX_WORDS: u32 = 2;

/// [`ChunkPlan::index_bits`] of linear cell indices packed 4 per 3 words.
pub const INDEX_BITS_PACKED: u32 = 24;
/// [`ChunkPlan::index_bits`] of linear cell indices one word each.
pub const INDEX_BITS_WORD: u32 = 32;
/// [`ChunkPlan::index_bits`] of (i, j, k) in two words: `i | j << 16`, then `k`.
pub const INDEX_BITS_IJK: u32 = 64;

/// Cell indices packed as `cell_of_slot` in `shaders/compact_cells.wgsl` reads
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
        let cells = CellBuffers::new(ctx, active, order, shader, 1)?;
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
        let pipeline = render_pipeline(
            &ctx.device,
            "proposed compact",
            &shader.source(cells.plan.chunks),
            &[&layout],
            raster,
        );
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
    /// isovalue, a new draw order), keeping the pipeline where they fit in the
    /// same storage bindings (only the cells' buffers are made and uploaded
    /// again); where they need more, the pass is made anew with `depth`.
    pub fn replace_cells(
        &mut self,
        ctx: &GpuContext,
        uniforms: &wgpu::Buffer,
        (active, order): (&ActiveCells, &[u32]),
        depth: DepthMode,
    ) -> Result<(), RenderError> {
        let cells = CellBuffers::new(ctx, active, order, self.shader, self.cells.plan.chunks)?;
        if (cells.plan.index_bits, cells.plan.chunks) != (self.cells.plan.index_bits, self.cells.plan.chunks) {
            drop(cells);
            *self = Self::new(ctx, uniforms, active, order, self.shader, depth)?;
            return Ok(());
        }
        self.bind_group = cells.bind_group(&ctx.device, &self.layout, uniforms);
        self.cells = cells;
        Ok(())
    }

    /// How the cells lie in their chunks, for the uniforms.
    pub fn plan(&self) -> ChunkPlan {
        self.cells.plan
    }

    /// The cells' storage buffers (chunks), in binding order from binding 1.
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
            &self.shader.source(self.cells.plan.chunks),
            &[&self.layout],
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
            &self.shader.source(self.cells.plan.chunks),
            &[&self.layout],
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

/// How the compact layout splits its cells over storage buffers ("chunks",
/// one binding each; see `shaders/compact_cells.wgsl`): every chunk is laid out
/// for `per_chunk` cells, the last one holding what is left.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ChunkPlan {
    /// Storage buffers (bindings 1 ..= chunks).
    pub chunks: u32,
    /// Cells per chunk.
    pub per_chunk: u32,
    /// Bits per stored cell index: 24; 32 on grids of more than 2^24 cells; 64,
    /// (i, j, k) in two words, on grids of more than 2^32 cells.
    pub index_bits: u32,
    /// Whether each cell stores its surface box (`exact`).
    pub boxes: bool,
}

impl ChunkPlan {
    /// The fewest chunks, at least `min_chunks`, whose bytes each stay within
    /// `max_bytes` for `cells` cells of a grid of `grid_cells` cells; refused as
    /// too large past `max_chunks`.
    pub fn new(
        cells: u64,
        grid_cells: u64,
        boxes: bool,
        (max_bytes, max_chunks): (u64, u32),
        min_chunks: u32,
    ) -> Result<Self, RenderError> {
        let index_bits = match grid_cells {
            n if n <= PACKED_INDEX_CELLS => INDEX_BITS_PACKED,
            n if n <= u64::from(u32::MAX) => INDEX_BITS_WORD,
            _ => INDEX_BITS_IJK,
        };
        let words = |per: u64| Self::words_for(per, index_bits, boxes);
        // Words stay 32-bit indices (a binding of at most 4 GiB).
        let max_words = (max_bytes.min(u64::from(u32::MAX)) / 4).max(1);
        let mut per_max = max_words / words(1).max(1);
        while per_max > 1 && words(per_max) > max_words {
            per_max -= 1;
        }
        let needed = cells.div_ceil(per_max.max(1)).max(u64::from(min_chunks)).max(1);
        let per = cells.div_ceil(needed).max(1);
        if needed > u64::from(max_chunks) || per_max == 0 {
            return Err(RenderError::TooLarge {
                what: format!(
                    "the compact layout's {cells} cells ({needed} storage bindings of at most {max_bytes} bytes; \
                     the device binds {max_chunks} in one shader stage)"
                ),
                needed: words(per) * 4 * needed,
                available: max_words * 4 * u64::from(max_chunks),
            });
        }
        Ok(Self {
            chunks: needed as u32,
            per_chunk: per as u32,
            index_bits,
            boxes,
        })
    }

    /// Words of one chunk of `per` cells: coefficients, packed indices, boxes.
    fn words_for(per: u64, index_bits: u32, boxes: bool) -> u64 {
        u64::from(CELL_WORDS) * per
            + Self::id_words_for(per, index_bits)
            + if boxes { u64::from(BOX_WORDS) * per } else { 0 }
    }

    fn id_words_for(per: u64, index_bits: u32) -> u64 {
        match index_bits {
            INDEX_BITS_PACKED => (per * 3).div_ceil(4),
            INDEX_BITS_WORD => per,
            _ => 2 * per,
        }
    }

    /// Words of every chunk.
    pub fn chunk_words(&self) -> u64 {
        Self::words_for(u64::from(self.per_chunk), self.index_bits, self.boxes)
    }

    /// Chunk `k`'s words for the cells `slots` (indices into `active`) and
    /// their packed surface boxes `boxes` (two words each, `exact`).
    fn chunk(&self, active: &ActiveCells, slots: &[u32], boxes: &[u32]) -> Vec<u32> {
        let per = self.per_chunk as usize;
        let mut words = vec![0u32; self.chunk_words() as usize];
        let dims = active.grid().dims;
        for (m, &n) in slots.iter().enumerate() {
            let values = &active.cells()[n as usize].0;
            for (j, v) in values.iter().enumerate() {
                words[CELL_WORDS as usize * m + j] = v.to_bits();
            }
        }
        let ids: Vec<u32> = match self.index_bits {
            INDEX_BITS_IJK => slots
                .iter()
                .flat_map(|&n| {
                    let [i, j, k] = active.cell_index(n as usize);
                    [i | (j << 16), k]
                })
                .collect(),
            bits => {
                let linear = slots
                    .iter()
                    .map(|&n| linear_index(dims, active.cell_index(n as usize)) as u32);
                if bits == INDEX_BITS_PACKED {
                    pack_24(&linear.collect::<Vec<_>>())
                } else {
                    linear.collect()
                }
            }
        };
        let id_start = CELL_WORDS as usize * per;
        words[id_start..id_start + ids.len()].copy_from_slice(&ids);
        let box_start = id_start + Self::id_words_for(per as u64, self.index_bits) as usize;
        words[box_start..box_start + boxes.len()].copy_from_slice(boxes);
        words
    }
}

/// The cells' storage buffers, one chunk each (see [`ChunkPlan`]).
struct CellBuffers {
    storage: Vec<wgpu::Buffer>,
    bytes: Vec<BufferBytes>,
    count: u32,
    plan: ChunkPlan,
}

impl CellBuffers {
    /// The chunks of `order`'s cells, at least `min_chunks` of them; checks
    /// that they fit the device before any chunk is made on the host.
    fn new(
        ctx: &GpuContext,
        active: &ActiveCells,
        order: &[u32],
        shader: CellShader,
        min_chunks: u32,
    ) -> Result<Self, RenderError> {
        let dims = active.grid().dims;
        if active.grid().cell_count() > u64::from(u32::MAX) && dims.iter().any(|&d| d > u32::from(u16::MAX)) {
            return Err(RenderError::BadSetting {
                what: "--layout compact",
                message: format!(
                    "grid {dims:?}: past 2^32 cells the compact layout stores each cell's (i, j, k) in 16 bits \
                     each, so at most 65535 cells per axis"
                ),
            });
        }
        let boxes = shader == CellShader::Exact;
        let limits = (
            ctx.max_binding().min(ctx.max_buffer()),
            max_chunks(ctx.max_storage_buffers()),
        );
        let (order, box_words) = match shader {
            CellShader::Proposed => (order.to_vec(), Vec::new()),
            CellShader::Exact => surface_boxes(active, order),
        };
        let plan = ChunkPlan::new(
            order.len() as u64,
            active.grid().cell_count(),
            boxes,
            limits,
            min_chunks,
        )?;
        let per = plan.per_chunk as usize;
        let mut storage = Vec::new();
        let mut bytes = Vec::new();
        for k in 0..plan.chunks as usize {
            let slots = order.get(k * per..((k + 1) * per).min(order.len())).unwrap_or(&[]);
            let box_range = 2 * k * per..2 * (k * per + slots.len());
            let words = if slots.is_empty() {
                vec![0u32]
            } else {
                plan.chunk(active, slots, box_words.get(box_range).unwrap_or(&[]))
            };
            storage.push(ctx.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("compact cells"),
                contents: bytemuck::cast_slice(&words),
                usage: wgpu::BufferUsages::STORAGE,
            }));
            bytes.push(BufferBytes {
                name: if boxes {
                    "cells, one binding (27 f32 Bernstein, 24-, 32- or 64-bit index, surface box each)"
                } else {
                    "cells, one binding (27 f32 Bernstein, 24-, 32- or 64-bit index each)"
                },
                bytes: words.len() as u64 * 4,
            });
        }
        Ok(Self {
            storage,
            bytes,
            count: order.len() as u32,
            plan,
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

/// Chunks a device of `storage_buffers` storage buffers per stage can bind:
/// all but the counting pass's two writable ones.
pub fn max_chunks(storage_buffers: u32) -> u32 {
    storage_buffers.saturating_sub(2).max(1)
}

impl CellShader {
    /// The geometry this shader's real draw uses.
    pub fn geometry(self) -> CellGeometry {
        match self {
            Self::Proposed => CellGeometry::Cube,
            Self::Exact => CellGeometry::SurfaceBox,
        }
    }

    /// The WGSL, for cells in `chunks` storage buffers.
    pub fn source(self, chunks: u32) -> String {
        match self {
            Self::Proposed => shaders::compact(chunks, &[shaders::PROPOSED_COMPACT_PASS]),
            Self::Exact => shaders::compact(chunks, &[shaders::EXACT_PASS]),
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
    fn chunk_plans_hold_every_cell_within_the_binding_and_refuse_past_the_bindings() {
        for (cells, grid_cells, boxes, max_bytes) in [
            (0u64, 1u64, false, 128u64 << 20),
            (1, 1, true, 128 << 20),
            (4268, 32 * 32 * 32, false, 64 << 10),
            (4_616_968, 1 << 30, false, 128 << 20),
            (4_616_968, 1 << 30, true, 128 << 20),
            (18_467_000, 1 << 33, true, 128 << 20),
            (1000, 1 << 25, false, 4000),
        ] {
            let plan = ChunkPlan::new(cells, grid_cells, boxes, (max_bytes, 30), 1).unwrap();
            let per = u64::from(plan.per_chunk);
            assert!(per * u64::from(plan.chunks) >= cells, "{plan:?}");
            assert!(plan.chunk_words() * 4 <= max_bytes, "{plan:?}");
            // The fewest chunks: one fewer cannot hold the cells.
            if plan.chunks > 1 {
                let fewer = cells.div_ceil(u64::from(plan.chunks - 1));
                assert!(
                    ChunkPlan::words_for(fewer, plan.index_bits, boxes) * 4 > max_bytes,
                    "{plan:?}"
                );
            }
            // Balanced: the last chunk is not nearly empty.
            assert!(per * u64::from(plan.chunks - 1) < cells.max(1), "{plan:?}");
            let bits = match grid_cells {
                n if n <= 1 << 24 => 24,
                n if n <= u64::from(u32::MAX) => 32,
                _ => 64,
            };
            assert_eq!(plan.index_bits, bits);
        }
        // The 1024^3 holey sphere on lavapipe: four bindings of at most 128 MiB.
        let plan = ChunkPlan::new(4_616_968, 1 << 30, false, (128 << 20, 30), 1).unwrap();
        assert_eq!(plan.chunks, 4);
        // A fixed number of chunks (new cells into the same bindings).
        let plan = ChunkPlan::new(10, 1000, false, (128 << 20, 30), 3).unwrap();
        assert_eq!((plan.chunks, plan.per_chunk), (3, 4));
        match ChunkPlan::new(4_616_968, 1 << 30, true, (128 << 20, 4), 1) {
            Err(RenderError::TooLarge {
                what,
                needed,
                available,
            }) => {
                assert!(
                    what.contains("5 storage bindings") && what.contains("binds 4"),
                    "{what}"
                );
                assert!(needed > available);
            }
            other => panic!("{other:?}"),
        }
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
