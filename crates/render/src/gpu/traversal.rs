//! `proposed` and `exact` on the GPU by traversal ([`crate::GpuPath::Traversal`]):
//! a compute pass (`shaders/traversal.wgsl`) walks each pixel's ray through the
//! sparse store of [`TraversalStore`] to its first hit, so that a frame costs
//! what its pixels cost and not what its active cells cost; the resolve pass
//! ([`TraversalResolve`]) then fills the frame's targets. The store is one
//! array of words split over as many storage bindings as the device's binding
//! size needs, each a power of two of words (the shader's `store_word`).

use wgpu::util::DeviceExt;

use super::BufferBytes;
use super::proposed_compact::{CellShader, nonempty};
use super::shaders;
use super::traversal_resolve::TraversalResolve;
use super::traversal_store::{StoreLayout, TraversalStore};
use crate::camera::PixelRect;
use crate::output::{CapState, HitQuantities};
use crate::settings::{ColorBy, Curvature};
use crate::{Camera, GpuContext, Precision, RenderError, RenderOutput, RenderSettings};
use cellmarch_field::{ActiveCells, Grid, Spline};

/// Pixels per side of the compute pass's tiles (`@workgroup_size` of `cs_main`).
pub const TILE_PIXELS: u32 = 8;

/// The binding of the store's first chunk; before it the frame uniforms, the
/// walk uniforms and the two hit textures.
const FIRST_CHUNK_BINDING: u32 = 4;

/// The hit textures: distance with what the walk settled there
/// ([`TraversalAsks`]), and gradient with work.
const HIT_FORMATS: [wgpu::TextureFormat; 2] = [wgpu::TextureFormat::Rg32Float, wgpu::TextureFormat::Rgba32Float];

/// The traversal's own uniforms. Must be kept in sync with `Walk` in
/// `shaders/traversal.wgsl` (`tests::walk_uniforms_match_the_wgsl_struct`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct WalkUniforms {
    /// Bricks per axis.
    pub brick_dims: [u32; 3],
    /// Words per chunk are 2^chunk_shift.
    pub chunk_shift: u32,
    /// The box of the active cells, cells from the grid's min corner.
    pub bounds_lo: [i32; 3],
    /// Word address of the records.
    pub records_base: u32,
    /// See `bounds_lo`.
    pub bounds_hi: [i32; 3],
    /// Word address of the coefficients.
    pub coef_base: u32,
    /// The first pixel traced.
    pub rect_min: [u32; 2],
    /// Pixels traced per axis.
    pub rect_size: [u32; 2],
    /// Words per sub-brick.
    pub sub_words: u32,
    /// 1 for f16 coefficients.
    pub half_floats: u32,
    /// Most bricks one ray visits.
    pub brick_budget: u32,
    /// Active cells.
    pub active_cells: u32,
    /// 1: settle each ray's cap ([`TraversalAsks::caps`]).
    pub settle_caps: u32,
    /// The curvature to find at the hits: 0 none, else [`curvature_code`].
    pub curvature: u32,
    /// Word address of the second field's coefficients ([`StoreLayout::values_base`]).
    pub values_base: u32,
    /// 1: find the second field's value at the hits ([`TraversalAsks::field`]).
    pub field: u32,
}

/// What the walk settles besides its hits, written beside each hit's
/// distance (`hit_distance`'s second channel) and read back in the frame's
/// normals' fourth ([`TraversalAsks::finish`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct TraversalAsks {
    /// Settle the cap of each ray that enters the kept region through a clip
    /// face inside the domain, from the side of f where it first meets an
    /// active cell (as the CPU's sparse traversal does).
    pub caps: bool,
    /// The curvature to find at each hit, from the hit cell's polynomial.
    pub curvature: Option<Curvature>,
    /// Find the second field's value at each hit, from the hit cell's
    /// coefficients of it (where the store holds them).
    pub field: bool,
}

/// The code of a curvature in [`WalkUniforms::curvature`] and the shader.
pub fn curvature_code(kind: Curvature) -> u32 {
    match kind {
        Curvature::Mean => 1,
        Curvature::Gaussian => 2,
        Curvature::Max => 3,
    }
}

/// The second channel of a traced pixel where the pixel shows a cap (as the
/// shader marks it; beyond any curvature).
pub const CAP_MARK: f32 = -3.0e38;

/// The second channel of a hit where it has no quantity.
pub const NO_QUANTITY: f32 = 3.0e38;

impl TraversalAsks {
    /// What a frame drawn with `settings` asks. No curvature from f16
    /// coefficients, whose second differences are too coarse: the host's
    /// pass finds it from the field.
    pub fn of(settings: &RenderSettings) -> Self {
        Self {
            caps: settings.clip.is_active(),
            curvature: match settings.shading.color_by {
                ColorBy::Curvature(kind) if settings.precision != Precision::F16 => Some(kind),
                _ => None,
            },
            field: settings.shading.color_by == ColorBy::Field,
        }
    }

    /// The colouring quantity the walk finds at its hits, if any.
    fn quantity(self) -> Option<ColorBy> {
        self.curvature
            .map(ColorBy::Curvature)
            .or(self.field.then_some(ColorBy::Field))
    }

    /// Records in `frame` what the walk settled, from each pixel's fourth
    /// normal channel `extra` as the resolve wrote it.
    pub fn finish(self, frame: &mut RenderOutput, extra: &[f32]) {
        if self.caps {
            frame.caps = (0..extra.len())
                .map(|n| match (frame.is_hit(n), extra[n] == CAP_MARK) {
                    (false, _) => CapState::Open,
                    (true, true) => CapState::Cap,
                    (true, false) => CapState::NoCap,
                })
                .collect();
        }
        if let Some(of) = self.quantity() {
            let values = (0..extra.len())
                .map(
                    |n| match frame.is_hit(n) && extra[n] != CAP_MARK && extra[n] != NO_QUANTITY {
                        true => extra[n],
                        false => f32::NAN,
                    },
                )
                .collect();
            frame.quantities = Some(HitQuantities::new(of, values, None));
        }
    }
}

/// What the traversal holds on the device, part by part and binding by binding.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct StoreReport {
    /// The store's layout.
    pub layout: StoreLayout,
    /// Bytes of the brick table, the brick records and the coefficients.
    pub table_bytes: u64,
    /// See `table_bytes`.
    pub record_bytes: u64,
    /// See `table_bytes`.
    pub coefficient_bytes: u64,
    /// Bytes of each storage binding of the store, in binding order.
    pub binding_bytes: Vec<u64>,
}

impl StoreReport {
    /// The store's bytes per active cell, every table included.
    pub fn bytes_per_active_cell(&self) -> f64 {
        let total = self.table_bytes + self.record_bytes + self.coefficient_bytes;
        total as f64 / self.layout.active_cells.max(1) as f64
    }
}

/// How the store's words split over bindings.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct ChunkPlan {
    shift: u32,
    chunks: u32,
    /// The brick table and the records lie in the first chunk.
    head_in_first_chunk: bool,
}

impl ChunkPlan {
    /// Chunks of the largest power of two of words within one binding of
    /// `max_bytes`, for `words` words; refused past `max_chunks` bindings.
    fn new(words: u64, head_words: u64, max_bytes: u64, max_chunks: u32) -> Result<Self, RenderError> {
        let max_words = (max_bytes / 4).clamp(1, 1 << 30);
        let shift = 63 - max_words.leading_zeros();
        let chunks = words.div_ceil(1 << shift).max(1);
        if chunks > u64::from(max_chunks) {
            return Err(RenderError::TooLarge {
                what: format!(
                    "the traversal's store ({chunks} storage bindings of {} bytes; the device binds {max_chunks})",
                    4u64 << shift
                ),
                needed: words * 4,
                available: u64::from(max_chunks) * (4u64 << shift),
            });
        }
        Ok(Self {
            shift,
            chunks: chunks as u32,
            head_in_first_chunk: head_words <= 1 << shift,
        })
    }
}

/// The pass.
pub struct Traversal {
    pipeline: wgpu::ComputePipeline,
    layout: wgpu::BindGroupLayout,
    resolve: TraversalResolve,
    walk: wgpu::Buffer,
    store: Vec<wgpu::Buffer>,
    store_layout: StoreLayout,
    plan: ChunkPlan,
    solver: CellShader,
    grid: Grid,
    /// The hits buffer and the image size it is for, with the bind groups over it.
    frame: Option<FrameBuffers>,
    rect: PixelRect,
    /// The cells are every cell the surface may cross
    /// ([`ActiveCells::is_complete`]): the walk may settle caps.
    complete: bool,
    /// What the prepared frame asks, for its read-back ([`Traversal::asks`]).
    asks: TraversalAsks,
}

struct FrameBuffers {
    size: (u32, u32),
    /// The hit textures, which the bind groups' views read and write.
    _hits: [wgpu::Texture; 2],
    compute: wgpu::BindGroup,
}

/// A hit texture of `size` in `format`, written by the traversal, read by the resolve.
fn hit_texture(device: &wgpu::Device, (width, height): (u32, u32), format: wgpu::TextureFormat) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some("traversal hits"),
        size: wgpu::Extent3d {
            width: width.max(1),
            height: height.max(1),
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage: wgpu::TextureUsages::STORAGE_BINDING | wgpu::TextureUsages::TEXTURE_BINDING,
        view_formats: &[],
    })
}

impl Traversal {
    /// Uploads the store of `active` in `precision` (with the second field
    /// `values` where given), to be solved per cell by `solver`.
    pub fn new(
        ctx: &GpuContext,
        active: &ActiveCells,
        solver: CellShader,
        precision: Precision,
        values: Option<&Spline>,
    ) -> Result<Self, RenderError> {
        let store = TraversalStore::new(active, precision, values)?;
        let plan = Self::plan(ctx, &store.layout)?;
        let buffers = upload(ctx, &store, plan);
        let layout = compute_layout(&ctx.device, plan.chunks);
        let source = shaders::traversal(
            plan.chunks,
            FIRST_CHUNK_BINDING,
            solver_source(solver),
            plan.head_in_first_chunk,
        );
        let pipeline = compute_pipeline(&ctx.device, &layout, &source);
        let walk = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("walk uniforms"),
            size: size_of::<WalkUniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Ok(Self {
            pipeline,
            layout,
            resolve: TraversalResolve::new(&ctx.device),
            walk,
            store: buffers,
            store_layout: store.layout,
            plan,
            solver,
            grid: *active.grid(),
            frame: None,
            rect: PixelRect { x: 0..0, y: 0..0 },
            complete: active.is_complete(),
            asks: TraversalAsks::default(),
        })
    }

    fn plan(ctx: &GpuContext, layout: &StoreLayout) -> Result<ChunkPlan, RenderError> {
        let max_bytes = ctx.max_binding().min(ctx.max_buffer());
        // The two uniform buffers count against the stage's buffers too.
        let buffers = ctx
            .device
            .limits()
            .max_buffers_and_acceleration_structures_per_shader_stage;
        let max_chunks = ctx.max_storage_buffers().min(buffers.saturating_sub(2));
        ChunkPlan::new(layout.words(), layout.coef_base, max_bytes, max_chunks)
    }

    /// Replaces the cells by those of `active` (a new isovalue), with the
    /// second field `values` to find at the hits where given (else none),
    /// keeping the pipeline where the store needs as many bindings.
    pub fn replace_cells(
        &mut self,
        ctx: &GpuContext,
        active: &ActiveCells,
        values: Option<&Spline>,
    ) -> Result<(), RenderError> {
        let precision = self.store_layout.precision;
        let store = TraversalStore::new(active, precision, values)?;
        let plan = Self::plan(ctx, &store.layout)?;
        if plan != self.plan {
            drop(store);
            *self = Self::new(ctx, active, self.solver, precision, values)?;
            return Ok(());
        }
        self.store = upload(ctx, &store, plan);
        self.store_layout = store.layout;
        self.frame = None;
        self.complete = active.is_complete();
        Ok(())
    }

    /// Writes the walk's uniforms for `camera` and what it `asks`, and sizes
    /// the hit textures to its image (whose size the frame's targets check first).
    pub fn prepare(
        &mut self,
        ctx: &GpuContext,
        uniforms: &wgpu::Buffer,
        camera: &Camera,
        asks: TraversalAsks,
    ) -> Result<(), RenderError> {
        let size = (camera.width, camera.height);
        if self.frame.as_ref().map(|f| f.size) != Some(size) {
            super::targets::check_image_size(&ctx.device, size.0, size.1)?;
            let hits = HIT_FORMATS.map(|format| hit_texture(&ctx.device, size, format));
            let views = hits.each_ref().map(|t| t.create_view(&Default::default()));
            let compute = self.bind_group(ctx, uniforms, &views);
            self.resolve.bind(&ctx.device, uniforms, &views);
            self.frame = Some(FrameBuffers {
                size,
                _hits: hits,
                compute,
            });
        }
        let l = &self.store_layout;
        let g = &self.grid;
        self.rect = match l.active_cells {
            0 => PixelRect { x: 0..0, y: 0..0 },
            _ => {
                let corner = |c: [u32; 3]| g.min + glam::UVec3::from_array(c).as_dvec3() * g.h;
                camera.box_pixels(corner(l.bounds.0), corner(l.bounds.1))
            }
        };
        let signed = |c: [u32; 3]| c.map(|v| v as i32);
        // Caps rest on every crossing being among the cells.
        self.asks = TraversalAsks {
            caps: asks.caps && self.complete,
            field: asks.field && l.values_base.is_some(),
            ..asks
        };
        let asks = self.asks;
        let walk = WalkUniforms {
            brick_dims: l.brick_dims,
            chunk_shift: self.plan.shift,
            bounds_lo: signed(l.bounds.0),
            records_base: l.records_base as u32,
            bounds_hi: signed(l.bounds.1),
            coef_base: l.coef_base as u32,
            rect_min: [self.rect.x.start, self.rect.y.start],
            rect_size: [self.rect.x.len() as u32, self.rect.y.len() as u32],
            sub_words: l.sub_words,
            half_floats: u32::from(l.precision == Precision::F16),
            brick_budget: 2 * l.brick_dims.iter().sum::<u32>() + 2,
            active_cells: l.active_cells.min(u64::from(u32::MAX)) as u32,
            settle_caps: u32::from(asks.caps),
            curvature: asks.curvature.map_or(0, curvature_code),
            values_base: l.values_base.unwrap_or(0) as u32,
            field: u32::from(asks.field),
        };
        ctx.queue.write_buffer(&self.walk, 0, bytemuck::bytes_of(&walk));
        Ok(())
    }

    fn bind_group(&self, ctx: &GpuContext, uniforms: &wgpu::Buffer, hits: &[wgpu::TextureView; 2]) -> wgpu::BindGroup {
        let textures = hits.iter().map(wgpu::BindingResource::TextureView);
        let resources = [uniforms.as_entire_binding(), self.walk.as_entire_binding()]
            .into_iter()
            .chain(textures)
            .chain(self.store.iter().map(wgpu::Buffer::as_entire_binding));
        let entries: Vec<wgpu::BindGroupEntry> = resources
            .enumerate()
            .map(|(n, resource)| wgpu::BindGroupEntry {
                binding: n as u32,
                resource,
            })
            .collect();
        ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("traversal"),
            layout: &self.layout,
            entries: &entries,
        })
    }

    /// What the prepared frame asks of the walk: what its read-back finds.
    pub fn asks(&self) -> TraversalAsks {
        self.asks
    }

    /// Records the walk of the prepared frame's pixels.
    pub fn trace(&self, pass: &mut wgpu::ComputePass<'_>) {
        let Some(frame) = &self.frame else { return };
        let (w, h) = (self.rect.x.len() as u32, self.rect.y.len() as u32);
        if w == 0 || h == 0 {
            return;
        }
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &frame.compute, &[]);
        pass.dispatch_workgroups(w.div_ceil(TILE_PIXELS), h.div_ceil(TILE_PIXELS), 1);
    }

    /// Records the resolve of the traced pixels into the frame's targets.
    pub fn resolve(&self, pass: &mut wgpu::RenderPass<'_>) {
        self.resolve.draw(pass, &self.rect);
    }

    /// What the store holds, part by part and binding by binding.
    pub fn report(&self) -> StoreReport {
        let [table_bytes, record_bytes, coefficient_bytes] = self.store_layout.part_bytes();
        StoreReport {
            layout: self.store_layout,
            table_bytes,
            record_bytes,
            coefficient_bytes,
            binding_bytes: self.store.iter().map(wgpu::Buffer::size).collect(),
        }
    }

    /// Bytes on the device, per buffer (the hit textures, 24 bytes per pixel,
    /// are the frame's, as its targets are, and not counted).
    pub fn bytes(&self) -> Vec<BufferBytes> {
        let [table, records, coefficients] = self.store_layout.part_bytes();
        vec![
            BufferBytes {
                name: "brick table (u32 per brick)",
                bytes: table,
            },
            BufferBytes {
                name: "brick records (80 bytes per occupied brick)",
                bytes: records,
            },
            BufferBytes {
                name: match self.store_layout.precision {
                    Precision::F32 => "sub-brick coefficients (6^3 f32)",
                    Precision::F16 => "sub-brick coefficients (6^3 f16)",
                },
                bytes: coefficients,
            },
            BufferBytes {
                name: "walk uniforms",
                bytes: size_of::<WalkUniforms>() as u64,
            },
        ]
    }
}

fn solver_source(solver: CellShader) -> &'static str {
    match solver {
        CellShader::Proposed => shaders::PROPOSED_SOLVER,
        CellShader::Exact => shaders::EXACT_SOLVER,
    }
}

/// The store's chunks as storage buffers.
fn upload(ctx: &GpuContext, store: &TraversalStore, plan: ChunkPlan) -> Vec<wgpu::Buffer> {
    let per = 1usize << plan.shift;
    (0..plan.chunks as usize)
        .map(|k| {
            let words = &store.words[(k * per).min(store.words.len())..((k + 1) * per).min(store.words.len())];
            ctx.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("traversal store"),
                contents: nonempty(bytemuck::cast_slice(words)),
                usage: wgpu::BufferUsages::STORAGE,
            })
        })
        .collect()
}

/// Uniforms at 0 and 1, the hits at 2, the store's `chunks` from 3.
fn compute_layout(device: &wgpu::Device, chunks: u32) -> wgpu::BindGroupLayout {
    let entry = |binding, ty| super::pipeline::buffer_entry(binding, wgpu::ShaderStages::COMPUTE, ty);
    let mut entries = vec![
        entry(0, wgpu::BufferBindingType::Uniform),
        entry(1, wgpu::BufferBindingType::Uniform),
    ];
    entries.extend(
        HIT_FORMATS
            .iter()
            .enumerate()
            .map(|(n, &format)| wgpu::BindGroupLayoutEntry {
                binding: 2 + n as u32,
                visibility: wgpu::ShaderStages::COMPUTE,
                ty: wgpu::BindingType::StorageTexture {
                    access: wgpu::StorageTextureAccess::WriteOnly,
                    format,
                    view_dimension: wgpu::TextureViewDimension::D2,
                },
                count: None,
            }),
    );
    entries.extend((0..chunks).map(|k| {
        entry(
            FIRST_CHUNK_BINDING + k,
            wgpu::BufferBindingType::Storage { read_only: true },
        )
    }));
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("traversal"),
        entries: &entries,
    })
}

fn compute_pipeline(device: &wgpu::Device, layout: &wgpu::BindGroupLayout, source: &str) -> wgpu::ComputePipeline {
    let module = shaders::module(device, "traversal", source);
    let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("traversal"),
        bind_group_layouts: &[Some(layout)],
        immediate_size: 0,
    });
    device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some("traversal"),
        layout: Some(&pipeline_layout),
        module: &module,
        entry_point: Some("cs_main"),
        compilation_options: Default::default(),
        cache: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chunk_plans_are_powers_of_two_within_the_binding_and_refuse_past_the_bindings() {
        // lavapipe: 128 MiB bindings, so 2^25 words each.
        let plan = ChunkPlan::new(100, 50, 128 << 20, 31).unwrap();
        assert_eq!((plan.shift, plan.chunks, plan.head_in_first_chunk), (25, 1, true));
        let plan = ChunkPlan::new((1 << 25) + 1, 1 << 20, 128 << 20, 31).unwrap();
        assert_eq!((plan.chunks, plan.head_in_first_chunk), (2, true));
        // A binding size that is not a power of two: the power of two below it.
        let plan = ChunkPlan::new(1000, 600, 4000, 31).unwrap();
        assert_eq!((plan.shift, plan.chunks, plan.head_in_first_chunk), (9, 2, false));
        assert!(4u64 << plan.shift <= 4000);
        match ChunkPlan::new(10 << 25, 1 << 20, 128 << 20, 9) {
            Err(RenderError::TooLarge {
                what,
                needed,
                available,
            }) => {
                assert!(what.contains("10 storage bindings"), "{what}");
                assert!(needed > available);
            }
            other => panic!("{other:?}"),
        }
    }
}
