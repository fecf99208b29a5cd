//! The renderers on wgpu: one pass per method and layout.

mod adapter;
mod cell_outlines;
mod context;
mod conventional;
mod exact_count;
mod host_draw;
mod pipeline;
mod proposed_compact;
mod proposed_paper;
mod shaders;
mod targets;
mod timing;
mod traversal;
mod traversal_resolve;
mod traversal_store;
#[cfg(test)]
mod twins;
mod uniforms;

use std::time::Instant;

use cellmarch_field::{ActiveCells, Grid, Spline};
use wgpu::util::DeviceExt;

pub use adapter::{AdapterChoice, adapter_label, choose_display_adapter, is_software, missing_capabilities};
use cell_outlines::CellOutlines;
pub use context::GpuContext;
use conventional::Conventional;
pub use exact_count::FragmentCount;
pub use host_draw::{HostDrawing, HostTarget};
pub use proposed_compact::CellGeometry;
use proposed_compact::{CellShader, ProposedCompact};
use proposed_paper::ProposedPaper;
use targets::Targets;
use timing::Timestamps;
pub use traversal::StoreReport;
use traversal::{Traversal, TraversalAsks};
pub use traversal_store::StoreLayout;
use uniforms::{FrameUniforms, PassParameters};

use crate::{Camera, DrawOrder, Layout, Method, RenderError, RenderOutput, RenderSettings};

/// The unit cube's 36 corner indices: 12 triangles, counter-clockwise seen
/// from outside, faces in order -x, +x, -y, +y, -z, +z (corner bits x = 1,
/// y = 2, z = 4). The shaders' `CUBE` is generated from it.
pub const CUBE: [u32; 36] = [
    0, 6, 2, 0, 4, 6, 1, 3, 7, 1, 7, 5, 0, 5, 4, 0, 1, 5, 2, 6, 7, 2, 7, 3, 0, 3, 1, 0, 2, 3, 4, 5, 7, 4, 7, 6,
];

/// One buffer on the device and its size.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct BufferBytes {
    /// What it holds.
    pub name: &'static str,
    /// Its size in bytes.
    pub bytes: u64,
}

/// Where a frame time comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum TimingSource {
    /// GPU timestamp queries around the render pass.
    GpuTimestamps,
    /// Wall clock around submission and completion.
    WallClock,
}

/// Frame times over several frames.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct FrameTiming {
    /// Every frame's time, milliseconds.
    pub frames_ms: Vec<f64>,
    /// The median.
    pub median_ms: f64,
    /// Where the times come from.
    pub source: TimingSource,
}

impl FrameTiming {
    /// The statistics of `frames_ms`.
    pub fn of(frames_ms: Vec<f64>, source: TimingSource) -> Self {
        let mut sorted = frames_ms.clone();
        sorted.sort_by(f64::total_cmp);
        let median_ms = match sorted.len() {
            0 => f64::NAN,
            n if n % 2 == 1 => sorted[n / 2],
            n => 0.5 * (sorted[n / 2 - 1] + sorted[n / 2]),
        };
        Self {
            frames_ms,
            median_ms,
            source,
        }
    }
}

enum Pass {
    Traversal(Box<Traversal>),
    Compact(ProposedCompact),
    Paper(ProposedPaper),
    Conventional(Conventional),
}

/// A field uploaded once for one method, ready to render frames.
pub struct GpuRenderer {
    ctx: GpuContext,
    grid: Grid,
    settings: RenderSettings,
    uniforms: wgpu::Buffer,
    pass: Pass,
    targets: Option<Targets>,
    timestamps: Option<Timestamps>,
    outlines: Option<CellOutlines>,
}

/// Fails when `bytes` exceed one storage binding of the device.
pub(crate) fn check_binding(ctx: &GpuContext, what: &str, bytes: u64) -> Result<(), RenderError> {
    let available = ctx.max_binding().min(ctx.max_buffer());
    if bytes > available {
        return Err(RenderError::TooLarge {
            what: what.to_string(),
            needed: bytes,
            available,
        });
    }
    Ok(())
}

/// The active cells' indices in draw order: nearest cell centre first, or index order.
pub fn draw_order(active: &ActiveCells, camera: &Camera, order: DrawOrder) -> Vec<u32> {
    let mut indices: Vec<u32> = (0..active.len() as u32).collect();
    if order == DrawOrder::FrontToBack {
        let g = active.grid();
        let distance = |n: &u32| {
            let c = glam::UVec3::from_array(active.cell_index(*n as usize)).as_dvec3() + 0.5;
            (g.min + c * g.h - camera.eye).length_squared()
        };
        let keys: Vec<f64> = indices.iter().map(distance).collect();
        indices.sort_by(|a, b| keys[*a as usize].total_cmp(&keys[*b as usize]));
    }
    indices
}

impl GpuRenderer {
    /// Uploads what `settings.method` needs: the active cells for `proposed`
    /// (drawn in the order `settings.order` gives for `camera`), every cell of
    /// `spline` for `conventional`.
    pub fn new(
        ctx: &GpuContext,
        spline: &Spline,
        active: &ActiveCells,
        settings: RenderSettings,
        camera: &Camera,
    ) -> Result<Self, RenderError> {
        Self::holding(ctx, spline, active, None, settings, camera)
    }

    /// [`GpuRenderer::new`], the traversal's store holding the second field
    /// `values` where given, built once ([`GpuRenderer::keep_values`]).
    pub fn holding(
        ctx: &GpuContext,
        spline: &Spline,
        active: &ActiveCells,
        values: Option<&Spline>,
        settings: RenderSettings,
        camera: &Camera,
    ) -> Result<Self, RenderError> {
        settings.validate()?;
        ctx.check_alive()?;
        let scope = ErrorScope::push(&ctx.device);
        let uniforms = ctx.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("frame uniforms"),
            contents: bytemuck::bytes_of(&FrameUniforms::new(
                spline.grid(),
                camera,
                &settings,
                PassParameters::default(),
            )),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        });
        let traversal = |shader| -> Result<Pass, RenderError> {
            let pass = Traversal::new(ctx, active, shader, settings.precision, values)?;
            Ok(Pass::Traversal(Box::new(pass)))
        };
        let pass = match settings.method {
            Method::Exact if settings.traverses() => traversal(CellShader::Exact)?,
            Method::Proposed if settings.traverses() => traversal(CellShader::Proposed)?,
            Method::Conventional => Pass::Conventional(Conventional::new(ctx, &uniforms, spline)?),
            Method::Exact => {
                let order = draw_order(active, camera, settings.order);
                Pass::Compact(ProposedCompact::new(
                    ctx,
                    &uniforms,
                    active,
                    &order,
                    CellShader::Exact,
                    settings.depth,
                )?)
            }
            Method::Proposed => {
                let order = draw_order(active, camera, settings.order);
                match settings.layout {
                    Layout::Compact => Pass::Compact(ProposedCompact::new(
                        ctx,
                        &uniforms,
                        active,
                        &order,
                        CellShader::Proposed,
                        settings.depth,
                    )?),
                    Layout::Paper => Pass::Paper(ProposedPaper::new(ctx, &uniforms, active, &order)?),
                }
            }
        };
        ctx.blame_loss(scope.pop())?;
        Ok(Self {
            ctx: ctx.clone(),
            grid: *spline.grid(),
            settings,
            uniforms,
            pass,
            targets: None,
            timestamps: Timestamps::new(&ctx.device, &ctx.queue, ctx.timestamps),
            outlines: None,
        })
    }

    /// Bytes on the device, per buffer (frame targets not counted).
    pub fn buffer_bytes(&self) -> Vec<BufferBytes> {
        let mut out = vec![BufferBytes {
            name: "uniforms",
            bytes: size_of::<FrameUniforms>() as u64,
        }];
        match &self.pass {
            Pass::Traversal(p) => out.extend(p.bytes()),
            Pass::Compact(p) => out.extend(p.bytes()),
            Pass::Paper(p) => out.extend_from_slice(p.bytes()),
            Pass::Conventional(p) => out.extend_from_slice(p.bytes()),
        }
        out.extend(self.outlines.as_ref().map(CellOutlines::bytes));
        out
    }

    /// The traversal's store, part by part and binding by binding; `None` for
    /// the raster paths.
    pub fn store_report(&self) -> Option<StoreReport> {
        match &self.pass {
            Pass::Traversal(p) => Some(p.report()),
            _ => None,
        }
    }

    /// Draws the outlines of `active`'s cells over every later frame (a debug
    /// overlay, not timed); `None` removes them. Any method can show them.
    pub fn set_outlines(&mut self, active: Option<&ActiveCells>) -> Result<(), RenderError> {
        self.outlines = match active {
            Some(cells) => {
                let scope = ErrorScope::push(&self.ctx.device);
                let outlines = CellOutlines::new(&self.ctx, cells)?;
                scope.pop()?;
                Some(outlines)
            }
            None => None,
        };
        Ok(())
    }

    /// Replaces the active cells (those of a new isovalue, or the same cells
    /// sorted for a new `camera`) without making the pipeline again where they
    /// fit in the same storage bindings: only the cells' buffers are uploaded
    /// (where they need more bindings the pass is made anew, and a host's
    /// [`HostDrawing`] must be made again). Writes the uniforms for `camera`.
    /// `conventional` draws every cell of its spline, not the active ones, and
    /// needs a new renderer for a new field. The traversal lets go of any
    /// second field ([`GpuRenderer::keep_values`]).
    pub fn set_active_cells(&mut self, active: &ActiveCells, camera: &Camera) -> Result<(), RenderError> {
        self.check_grid(active)?;
        self.ctx.check_alive()?;
        let order = draw_order(active, camera, self.settings.order);
        let scope = ErrorScope::push(&self.ctx.device);
        match &mut self.pass {
            Pass::Traversal(p) => p.replace_cells(&self.ctx, active, None)?,
            Pass::Compact(p) => p.replace_cells(&self.ctx, &self.uniforms, (active, &order), self.settings.depth)?,
            Pass::Paper(p) => *p = ProposedPaper::new(&self.ctx, &self.uniforms, active, &order)?,
            Pass::Conventional(_) => {
                return Err(RenderError::BadSetting {
                    what: "active cells",
                    message: "conventional draws every cell of its spline: make a new renderer for a new field".into(),
                });
            }
        }
        scope.pop()?;
        self.prepare(camera)
    }

    /// Refuses cells of another grid than the renderer's.
    fn check_grid(&self, active: &ActiveCells) -> Result<(), RenderError> {
        if *active.grid() != self.grid {
            return Err(RenderError::BadSetting {
                what: "active cells",
                message: format!(
                    "grid {:?} is not the renderer's {:?}: make a new renderer",
                    active.grid().dims,
                    self.grid.dims
                ),
            });
        }
        Ok(())
    }

    /// Uploads the second field `values` (on the renderer's grid) beside the
    /// traversal's cells `active` (those it draws), so that the walk finds
    /// its value at each hit ([`crate::ColorBy::Field`], in
    /// [`RenderOutput::quantities`]) with no host pass: its coefficients over
    /// the store's sub-bricks, f32, [`StoreReport`]'s coefficients part.
    /// The raster paths leave the values to the host's pass
    /// ([`crate::color_hits`]), so for them this does nothing.
    pub fn keep_values(&mut self, active: &ActiveCells, values: &Spline) -> Result<(), RenderError> {
        self.check_grid(active)?;
        let Pass::Traversal(p) = &mut self.pass else {
            return Ok(());
        };
        self.ctx.check_alive()?;
        let scope = ErrorScope::push(&self.ctx.device);
        p.replace_cells(&self.ctx, active, Some(values))?;
        scope.pop()?;
        Ok(())
    }

    /// The settings.
    pub fn settings(&self) -> &RenderSettings {
        &self.settings
    }

    /// Changes the settings that take effect per frame (M, bisection,
    /// tolerance, shading) without uploading the field again. The method, the
    /// layout, the draw order and the depth mode decide what is on the device: changing them
    /// needs a new renderer, and is refused here.
    pub fn set_settings(&mut self, settings: RenderSettings) -> Result<(), RenderError> {
        settings.validate()?;
        let current = &self.settings;
        let fixed = |s: &RenderSettings| (s.method, s.layout, s.order, s.depth, s.gpu_path, s.precision);
        if fixed(&settings) != fixed(current) {
            return Err(RenderError::BadSetting {
                what: "settings",
                message: format!(
                    "{:?} needs a new renderer (this one holds {:?}; method, layout, order, depth, GPU path, precision)",
                    fixed(&settings),
                    fixed(current)
                ),
            });
        }
        self.settings = settings;
        Ok(())
    }

    /// The adapter.
    pub fn adapter(&self) -> &wgpu::AdapterInfo {
        &self.ctx.adapter
    }

    /// Counts the fragments that run the shader for one frame of `camera`, with
    /// the pixels hit: `exact` only (`None` for the other methods). Overwrites the
    /// frame targets, so read a frame with [`Self::render`] first.
    pub fn count_fragments(&mut self, camera: &Camera) -> Result<Option<FragmentCount>, RenderError> {
        if self.settings.method != Method::Exact {
            return Ok(None);
        }
        self.prepare_frame(camera)?;
        let Pass::Compact(cells) = &self.pass else {
            return Ok(None);
        };
        let targets = self.targets.as_ref().expect("made above");
        exact_count::count_fragments(&self.ctx, &self.uniforms, cells, targets).map(Some)
    }

    /// Renders `frames` frames (at least one) of `camera` and reads the last back.
    pub fn render(&mut self, camera: &Camera, frames: u32) -> Result<(RenderOutput, FrameTiming), RenderError> {
        let mut times = Vec::new();
        for _ in 0..frames.max(1) {
            times.push(self.draw(camera)?);
        }
        Ok((self.read_frame()?, FrameTiming::of(times, self.timing_source())))
    }

    /// Renders one frame of `camera` into the renderer's own targets, without
    /// reading it back; its time in milliseconds (from [`Self::timing_source`]).
    /// The colour is then [`Self::color_texture`], for a host to show.
    pub fn draw(&mut self, camera: &Camera) -> Result<f64, RenderError> {
        self.prepare_frame(camera)?;
        let trace = |pass: &mut wgpu::ComputePass<'_>| {
            if let Pass::Traversal(p) = &self.pass {
                p.trace(pass);
            }
        };
        let compute: Option<&dyn Fn(&mut wgpu::ComputePass<'_>)> = match &self.pass {
            Pass::Traversal(_) => Some(&trace),
            _ => None,
        };
        let ms = self.ctx.blame_loss(self.timed_frame(compute, |pass| match &self.pass {
            Pass::Traversal(p) => p.resolve(pass),
            Pass::Compact(p) => p.draw(pass),
            Pass::Paper(p) => p.draw(pass),
            Pass::Conventional(p) => p.draw(pass),
        }))?;
        if let (Some(outlines), Some(targets)) = (&self.outlines, &self.targets) {
            let mut encoder = self.ctx.device.create_command_encoder(&Default::default());
            outlines.draw(
                &self.ctx.device,
                &mut encoder,
                &self.uniforms,
                targets.color(),
                targets.z(),
            );
            self.ctx.queue.submit([encoder.finish()]);
        }
        Ok(ms)
    }

    /// Reads the last frame back (colour, depth, normals), with what the
    /// traversal settled itself: the caps and the curvature at the hits
    /// ([`RenderOutput::caps`], [`RenderOutput::quantities`]).
    pub fn read_frame(&self) -> Result<RenderOutput, RenderError> {
        let targets = self.targets.as_ref().ok_or_else(|| RenderError::BadSetting {
            what: "frame",
            message: "no frame drawn yet".into(),
        })?;
        self.ctx.check_alive()?;
        let (mut frame, extra) = self.ctx.blame_loss(targets.read(&self.ctx.device, &self.ctx.queue))?;
        if let Pass::Traversal(p) = &self.pass {
            p.asks().finish(&mut frame, &extra);
        }
        Ok(frame)
    }

    /// The colour of the last frame (`Rgba8UnormSrgb`, sampleable), `None`
    /// before the first. Its size follows the camera's image size.
    pub fn color_texture(&self) -> Option<&wgpu::Texture> {
        self.targets.as_ref().map(Targets::color)
    }

    /// A view of the last frame's colour as `Rgba8Unorm`: its sRGB-encoded
    /// bytes undecoded, as egui (`register_native_texture`) samples an image.
    pub fn display_view(&self) -> Option<wgpu::TextureView> {
        self.targets.as_ref().map(Targets::display_view)
    }

    /// The raster floor of the active-cell methods: `frames` frames (at least one)
    /// of the same draw of the same cells as `geometry`, with a fragment shader that
    /// only discards (so no depth is written and every rasterized fragment runs).
    /// `None` for `conventional` and the paper's layout, and for
    /// [`CellGeometry::SurfaceBox`] but with `exact`. Overwrites the frame targets.
    pub fn raster_floor(
        &mut self,
        camera: &Camera,
        frames: u32,
        geometry: CellGeometry,
    ) -> Result<Option<FrameTiming>, RenderError> {
        self.prepare_frame(camera)?;
        let Pass::Compact(cells) = &self.pass else {
            return Ok(None);
        };
        if geometry == CellGeometry::SurfaceBox && cells.shader() != CellShader::Exact {
            return Ok(None);
        }
        let pipeline = cells.pipeline_with(&self.ctx.device, geometry, "fs_discard");
        let mut times = Vec::new();
        for _ in 0..frames.max(1) {
            times.push(self.timed_pass(|pass| {
                pass.set_pipeline(&pipeline);
                pass.set_bind_group(0, cells.bind_group(), &[]);
                cells.draw_with(pass, geometry);
            })?);
        }
        Ok(Some(FrameTiming::of(times, self.timing_source())))
    }

    /// Where [`Self::draw`]'s times come from.
    pub fn timing_source(&self) -> TimingSource {
        if self.timed_by_timestamps() {
            TimingSource::GpuTimestamps
        } else {
            TimingSource::WallClock
        }
    }

    /// Whether frames are timed by GPU timestamps: where the device has them,
    /// but not for the traversal on a software adapter, whose timestamps do
    /// not wait for the compute pass (lavapipe: 8 ms stamped for a frame that
    /// took 290 ms of wall clock, 41 frames of the 512^3 holey sphere).
    fn timed_by_timestamps(&self) -> bool {
        let software_compute = matches!(self.pass, Pass::Traversal(_)) && is_software(&self.ctx.adapter);
        self.timestamps.is_some() && !software_compute
    }

    /// Checks `camera`, writes its uniforms and sizes the targets to its image.
    fn prepare_frame(&mut self, camera: &Camera) -> Result<(), RenderError> {
        self.prepare(camera)?;
        if self.targets.as_ref().map(Targets::size) != Some((camera.width, camera.height)) {
            self.targets = Some(Targets::new(&self.ctx.device, camera.width, camera.height)?);
        }
        Ok(())
    }

    /// Checks `camera` and writes its uniforms (the queue's next submission
    /// sees them): call it before the host's pass that [`Self::draw_into`]
    /// records into, with the host's camera ([`Camera::from_matrices`]) at the
    /// size of that pass's attachments.
    pub fn prepare(&mut self, camera: &Camera) -> Result<(), RenderError> {
        self.ctx.check_alive()?;
        camera.validate()?;
        if !matches!(self.pass, Pass::Conventional(_)) {
            camera.validate_for_cells()?;
        }
        let pass = match &self.pass {
            Pass::Traversal(_) => PassParameters::default(),
            Pass::Conventional(p) => PassParameters {
                cells_per_chunk: p.chunk_cells(),
                index_bits: 0,
            },
            Pass::Compact(p) => PassParameters {
                cells_per_chunk: p.plan().per_chunk,
                index_bits: p.plan().index_bits,
            },
            Pass::Paper(_) => PassParameters {
                cells_per_chunk: 1,
                index_bits: 0,
            },
        };
        let u = FrameUniforms::new(&self.grid, camera, &self.settings, pass);
        self.ctx.queue.write_buffer(&self.uniforms, 0, bytemuck::bytes_of(&u));
        if let Pass::Traversal(p) = &mut self.pass {
            p.prepare(&self.ctx, &self.uniforms, camera, TraversalAsks::of(&self.settings))?;
        }
        Ok(())
    }

    /// A pipeline that draws this renderer's cells into a host's render pass
    /// with the attachments of `target`, writing the depth of the settings'
    /// [`crate::DepthMode`]. `proposed` with the compact layout and `exact` only.
    pub fn host_drawing(&self, target: HostTarget) -> Result<HostDrawing, RenderError> {
        let Pass::Compact(cells) = &self.pass else {
            return Err(RenderError::BadSetting {
                what: "host drawing",
                message: format!(
                    "{:?} with the {:?} layout and the {:?} GPU path draws into its own targets only; a host's pass takes proposed (compact layout) or exact on the raster path",
                    self.settings.method, self.settings.layout, self.settings.gpu_path
                ),
            });
        };
        self.ctx.check_alive()?;
        let scope = ErrorScope::push(&self.ctx.device);
        let pipeline = cells.host_pipeline(
            &self.ctx.device,
            target.color_format,
            target.depth_format,
            target.depth_compare,
            self.settings.depth,
        );
        scope.pop()?;
        Ok(HostDrawing { pipeline, target })
    }

    /// Records the cells into the host's `pass` (whose attachments are those
    /// of `drawing`'s target, of the size of the camera last given to
    /// [`Self::prepare`]). Sets its own pipeline and bind group 0.
    pub fn draw_into(&self, drawing: &HostDrawing, pass: &mut wgpu::RenderPass<'_>) {
        if let Pass::Compact(cells) = &self.pass {
            pass.set_pipeline(&drawing.pipeline);
            pass.set_bind_group(0, cells.bind_group(), &[]);
            cells.draw_with(pass, cells.geometry());
        }
    }

    /// One render pass over the frame targets, recorded by `draw`, waited for;
    /// its time in milliseconds.
    fn timed_pass(&self, draw: impl FnOnce(&mut wgpu::RenderPass<'_>)) -> Result<f64, RenderError> {
        self.timed_frame(None, draw)
    }

    /// [`Self::timed_pass`] after a compute pass recorded by `compute`, if
    /// any; the time then spans both.
    fn timed_frame(
        &self,
        compute: Option<&dyn Fn(&mut wgpu::ComputePass<'_>)>,
        draw: impl FnOnce(&mut wgpu::RenderPass<'_>),
    ) -> Result<f64, RenderError> {
        let device = &self.ctx.device;
        let scope = ErrorScope::push(device);
        let started = Instant::now();
        let mut encoder = device.create_command_encoder(&Default::default());
        if let Some(compute) = compute {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("cellmarch traversal"),
                timestamp_writes: self.timestamps.as_ref().map(Timestamps::compute_start),
            });
            compute(&mut pass);
        }
        {
            let targets = self.targets.as_ref().expect("made before a frame");
            let writes = self.timestamps.as_ref().map(|t| match compute {
                Some(_) => t.render_end(),
                None => t.writes(),
            });
            let mut pass = targets.begin(&mut encoder, self.settings.shading.background, writes);
            draw(&mut pass);
        }
        if let Some(t) = &self.timestamps {
            t.resolve(&mut encoder);
        }
        self.ctx.queue.submit([encoder.finish()]);
        device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| RenderError::Gpu(e.to_string()))?;
        let wall = started.elapsed().as_secs_f64() * 1e3;
        scope.pop()?;
        match &self.timestamps {
            Some(t) if self.timed_by_timestamps() => t.read_ms(device, &self.ctx.queue),
            _ => Ok(wall),
        }
    }
}

/// Validation and out-of-memory errors of a stretch of work, as a typed error
/// instead of wgpu's default panic.
///
/// wgpu pops scopes in reverse order of their pushes, also when a guard is
/// dropped on an early return: the fields are declared in that order (a struct
/// drops its fields first to last).
pub(crate) struct ErrorScope {
    validation: wgpu::ErrorScopeGuard,
    memory: wgpu::ErrorScopeGuard,
}

impl ErrorScope {
    pub(crate) fn push(device: &wgpu::Device) -> Self {
        let memory = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
        let validation = device.push_error_scope(wgpu::ErrorFilter::Validation);
        Self { memory, validation }
    }

    pub(crate) fn pop(self) -> Result<(), RenderError> {
        let validation = pollster::block_on(self.validation.pop());
        let memory = pollster::block_on(self.memory.pop());
        match validation.or(memory) {
            Some(e) => Err(RenderError::Gpu(e.to_string())),
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::proposed_paper::{PAPER_VERTEX_ATTRIBUTES, PaperVertex};
    use super::*;

    /// A struct's size and its members' names and byte offsets, in order.
    #[derive(Debug, PartialEq)]
    struct StructLayout {
        size: usize,
        members: Vec<(String, usize)>,
    }

    /// The [`StructLayout`] of the Rust struct `$ty`, whose every field must be
    /// listed, in declaration order (a missing field fails to compile).
    macro_rules! rust_layout {
        ($ty:ident { $($field:ident),* $(,)? }) => {{
            let _every_field = |v: $ty| {
                let $ty { $($field: _),* } = v;
            };
            StructLayout {
                size: size_of::<$ty>(),
                members: vec![$((stringify!($field).to_string(), std::mem::offset_of!($ty, $field))),*],
            }
        }};
    }

    /// The struct `name` of `source` (validated first) and its layout by naga.
    fn wgsl_struct(source: &str, name: &str) -> (naga::Module, naga::proc::Layouter, naga::Handle<naga::Type>) {
        let module = shaders::tests::validated(name, source);
        let mut layouter = naga::proc::Layouter::default();
        layouter.update(module.to_ctx()).unwrap();
        let handle = module
            .types
            .iter()
            .find(|(_, t)| t.name.as_deref() == Some(name))
            .unwrap_or_else(|| panic!("struct {name} exists"))
            .0;
        (module, layouter, handle)
    }

    fn struct_members(module: &naga::Module, handle: naga::Handle<naga::Type>) -> (&[naga::StructMember], u32) {
        match &module.types[handle].inner {
            naga::TypeInner::Struct { members, span } => (members, *span),
            other => panic!("not a struct: {other:?}"),
        }
    }

    /// Fails unless the WGSL struct `name` of `source` has `rust`'s size and
    /// members (names and offsets) as naga lays it out for a buffer.
    fn assert_buffer_layout(source: &str, name: &str, rust: StructLayout) {
        let (module, layouter, handle) = wgsl_struct(source, name);
        let (members, span) = struct_members(&module, handle);
        assert_eq!(span, layouter[handle].size);
        let wgsl = StructLayout {
            size: span as usize,
            members: members
                .iter()
                .map(|m| (m.name.clone().unwrap_or_default(), m.offset as usize))
                .collect(),
        };
        assert_eq!(wgsl, rust, "{name}: WGSL (left) and Rust (right) differ");
    }

    /// Fails unless the vertex input struct `name` of `source` reads `rust`'s
    /// members through `attributes`: each WGSL member at its location finds
    /// the attribute at the offset of the Rust field of its name, of its size.
    fn assert_vertex_layout(source: &str, name: &str, rust: StructLayout, attributes: &[wgpu::VertexAttribute]) {
        let (module, layouter, handle) = wgsl_struct(source, name);
        let (members, _) = struct_members(&module, handle);
        assert_eq!(members.len(), rust.members.len(), "{name}: members");
        assert_eq!(attributes.len(), rust.members.len(), "{name}: attributes");
        for m in members {
            let member = m.name.clone().unwrap_or_default();
            let Some(naga::Binding::Location { location, .. }) = m.binding else {
                panic!("{name}.{member} has no location");
            };
            let attribute = attributes
                .iter()
                .find(|a| a.shader_location == location)
                .unwrap_or_else(|| panic!("{name}.{member}: no attribute at location {location}"));
            let offset = rust.members.iter().find(|(f, _)| *f == member).map(|(_, o)| *o);
            assert_eq!(Some(attribute.offset as usize), offset, "{name}.{member}: offset");
            assert_eq!(
                attribute.format.size(),
                u64::from(layouter[m.ty].size),
                "{name}.{member}: size"
            );
        }
        let end = attributes.iter().map(|a| a.offset + a.format.size()).max();
        assert_eq!(
            end,
            Some(rust.size as u64),
            "{name}: the attributes cover the Rust struct"
        );
    }

    /// [`FrameUniforms`]'s layout.
    fn frame_uniforms() -> StructLayout {
        rust_layout!(FrameUniforms {
            view_proj,
            eye,
            eye_pad,
            forward,
            step,
            light,
            ambient,
            color,
            shade,
            h,
            tolerance,
            dims,
            bisection,
            cells_per_chunk,
            max_steps,
            index_bits,
            image_width,
            ray_base,
            ray_base_pad,
            ray_x,
            ray_x_pad,
            ray_y,
            ray_y_pad,
            eye_cell,
            image_height,
            eye_frac,
            eye_frac_pad,
            clip,
            clip_count,
            cap_r,
            cap_g,
            cap_b,
        })
    }

    #[test]
    fn frame_uniforms_match_the_wgsl_struct() {
        let source = shaders::compact(1, &[shaders::PROPOSED_COMPACT_PASS]);
        assert_buffer_layout(&source, "Frame", frame_uniforms());
    }

    #[test]
    fn walk_uniforms_match_the_wgsl_struct() {
        use traversal::WalkUniforms;
        let source = shaders::traversal(1, 4, shaders::EXACT_SOLVER, true);
        let rust = rust_layout!(WalkUniforms {
            brick_dims,
            chunk_shift,
            bounds_lo,
            records_base,
            bounds_hi,
            coef_base,
            rect_min,
            rect_size,
            sub_words,
            half_floats,
            brick_budget,
            active_cells,
            settle_caps,
            curvature,
            values_base,
            field,
        });
        assert_buffer_layout(&source, "Walk", rust);
    }

    #[test]
    fn paper_vertices_match_the_wgsl_vertex_input() {
        let rust = rust_layout!(PaperVertex {
            position,
            normal,
            index
        });
        assert_vertex_layout(&shaders::proposed_paper(), "VsIn", rust, &PAPER_VERTEX_ATTRIBUTES);
    }

    #[test]
    fn a_layout_check_fails_when_one_side_changes() {
        let source = shaders::proposed_paper();
        let moved = source.replacen("step: f32,", "step_moved: f32,", 1);
        let rust = frame_uniforms;
        assert_buffer_layout(&source, "Frame", rust());
        let renamed = std::panic::catch_unwind(|| assert_buffer_layout(&moved, "Frame", rust()));
        assert!(renamed.is_err(), "a renamed WGSL member must fail the check");
        let grown = source.replacen("ray_y_pad: f32,", "ray_y_pad: f32,\n    extra: u32,", 1);
        let grown = std::panic::catch_unwind(|| assert_buffer_layout(&grown, "Frame", rust()));
        assert!(grown.is_err(), "a WGSL member added alone must fail the check");
    }

    #[test]
    fn the_cube_faces_outwards() {
        // Counter-clockwise seen from outside: each triangle's normal points out of its face.
        for (t, tri) in CUBE.chunks(3).enumerate() {
            let c = |i: u32| glam::Vec3::new((i & 1) as f32, (i >> 1 & 1) as f32, (i >> 2 & 1) as f32);
            let n = (c(tri[1]) - c(tri[0])).cross(c(tri[2]) - c(tri[0]));
            let face = t / 2;
            let mut out = glam::Vec3::ZERO;
            out[face / 2] = if face % 2 == 0 { -1.0 } else { 1.0 };
            assert!(n.dot(out) > 0.0, "triangle {t}");
        }
    }
}
