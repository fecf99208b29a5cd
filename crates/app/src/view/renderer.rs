//! The viewer's renderer: the renderer of `cellmarch render` on eframe's device
//! (or a device of its own after a loss), or the CPU renderer on a worker
//! thread; the frame as an egui texture, and the figures of the last frame.

use cellmarch_field::human_bytes;
use cellmarch_render::{
    BufferBytes, Camera, ColorBy, GpuContext, GpuRenderer, HitFields, Legend, RenderError, RenderOutput,
    RenderSettings, RendererKind, StoreReport, TimingSource, adapter_label, is_software, missing_capabilities,
    render_antialiased,
};
use egui::Ui;

use super::cpu::{CpuFrame, CpuJob, CpuLevel, CpuWorker};
use super::labels::method_label;
use super::loader::Scene;
use crate::cli::{GpuPathArg, LayoutArg, MethodArg, OrderArg, PrecisionArg, RenderArgs};
use crate::render::{camera, gpu_renderer, settings};

/// What the uploaded renderer was made for: a change of any of these uploads again.
#[derive(Debug, Clone, PartialEq)]
struct Upload {
    scene: u64,
    /// The fitted field the scene's cells come from.
    base: u64,
    method: MethodArg,
    layout: LayoutArg,
    order: OrderArg,
    gpu_path: GpuPathArg,
    precision: PrecisionArg,
    outlines: bool,
    /// The eye the cells were sorted for (front-to-back order only).
    sorted_for: Option<[f64; 3]>,
}

/// What a refusal of the device is remembered by: the scene, method, layout and GPU path.
type RefusalKey = (u64, MethodArg, LayoutArg, GpuPathArg);

/// The last frame's figures.
#[derive(Debug, Clone, Default)]
pub struct FrameFigures {
    /// Milliseconds of the last frame.
    pub ms: f64,
    /// Where the time came from.
    pub source: Option<TimingSource>,
    /// Bytes per device buffer.
    pub buffers: Vec<BufferBytes>,
    /// The traversal's store, binding by binding (the traversal only).
    pub store: Option<StoreReport>,
    /// Pixels of the last frame.
    pub size: (u32, u32),
    /// Milliseconds of the whole picture and its rays per pixel, where it
    /// took more than one frame (anti-aliasing) or a colouring on the host.
    pub picture: Option<(f64, u32)>,
    /// A mapped colouring's legend.
    pub legend: Option<Legend>,
}

/// Why the viewer draws on the CPU.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum CpuReason {
    /// `--renderer cpu`.
    Asked,
    /// eframe's adapter cannot run the passes (what it lacks), or there is no device.
    NoDevice(String),
    /// The device refused the scene and method on screen as too large.
    Refused,
    /// `auto` on this software adapter, on which the CPU renderer is faster.
    Software(String),
    /// Several levels: the viewer composites them on the CPU's worker.
    Levels,
}

impl CpuReason {
    /// A few words for the panel.
    pub fn short(&self) -> &'static str {
        match self {
            Self::Asked => "the CPU, as asked",
            Self::NoDevice(_) => "the CPU: the adapter cannot run the passes",
            Self::Refused => "the CPU: the device refused the field",
            Self::Software(_) => "the CPU (auto: a software adapter)",
            Self::Levels => "the CPU: several levels",
        }
    }
}

impl std::fmt::Display for CpuReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Asked => write!(f, "the CPU was asked for"),
            Self::NoDevice(why) => write!(f, "{why}"),
            Self::Refused => write!(f, "the device refused the field as too large"),
            Self::Software(label) => write!(
                f,
                "{label} is a software rasterizer, on which the CPU renderer is faster"
            ),
            Self::Levels => write!(f, "the viewer composites several levels on the CPU's worker"),
        }
    }
}

/// What went wrong with a frame.
pub enum FrameTrouble {
    /// The frame could not be drawn.
    Failed(String),
    /// The device was lost and another took its place (or none could): the
    /// status line, and the view is to be drawn again.
    Replaced(String),
}

/// Draws the view on the device or the CPU and keeps the texture to show.
pub struct ViewRenderer {
    gpu: Option<GpuContext>,
    /// Why eframe's adapter cannot run the passes (the CPU draws then).
    gpu_lacks: Option<String>,
    /// `gpu` is the viewer's own device, made after eframe's was lost: its frames
    /// are read back and shown as an egui image.
    own_device: bool,
    render_state: Option<egui_wgpu::RenderState>,
    egui_ctx: egui::Context,
    device_renderer: Option<(GpuRenderer, Upload)>,
    /// Renderers made so far (a new isovalue swaps the cells instead).
    renderers_made: u64,
    texture: Option<egui::TextureId>,
    /// The renderer's colour texture registered with eframe's painter (frames
    /// drawn on eframe's device); `frame_image` holds the others.
    native_texture: Option<egui::TextureId>,
    /// The read-back frame of the viewer's own device, or the CPU's frame.
    frame_image: Option<egui::TextureHandle>,
    /// Draws the CPU's frames off the UI thread.
    cpu: CpuWorker,
    /// The last frame drawn on the CPU (none while the GPU draws).
    cpu_frame: Option<RenderOutput>,
    /// The last picture finished on the host from the device's frames
    /// (anti-aliased or colour-mapped), shown instead of its texture.
    host_frame: Option<RenderOutput>,
    /// The scene, method and layout the device refused as too large: drawn on
    /// the CPU instead until one of them changes.
    refused: Option<RefusalKey>,
    /// The last frame's figures.
    pub figures: FrameFigures,
    /// The time of the last frame drawn at full size, milliseconds.
    pub full_frame_ms: f64,
    /// Why the method cannot run on this device, with the numbers.
    pub does_not_fit: Option<String>,
}

impl ViewRenderer {
    /// A renderer on eframe's wgpu device (`render_state`), where its adapter
    /// can run the passes.
    pub fn new(render_state: Option<egui_wgpu::RenderState>, ctx: &egui::Context) -> Self {
        let (gpu, gpu_lacks) = match &render_state {
            None => (None, Some("eframe gave no wgpu device".to_string())),
            Some(rs) => {
                let missing = missing_capabilities(&rs.adapter);
                if missing.is_empty() {
                    let info = rs.adapter.get_info();
                    (
                        Some(GpuContext::from_device(rs.device.clone(), rs.queue.clone(), info)),
                        None,
                    )
                } else {
                    let label = adapter_label(&rs.adapter.get_info());
                    (None, Some(format!("{label} lacks {}", missing.join(", "))))
                }
            }
        };
        let repaint_ctx = ctx.clone();
        Self {
            gpu,
            gpu_lacks,
            own_device: false,
            render_state,
            egui_ctx: ctx.clone(),
            device_renderer: None,
            renderers_made: 0,
            texture: None,
            native_texture: None,
            frame_image: None,
            cpu: CpuWorker::new(move || repaint_ctx.request_repaint()),
            cpu_frame: None,
            host_frame: None,
            refused: None,
            figures: FrameFigures::default(),
            full_frame_ms: 0.0,
            does_not_fit: None,
        }
    }

    /// The device, where eframe gave one.
    pub fn gpu(&self) -> Option<&GpuContext> {
        self.gpu.as_ref()
    }

    /// The texture to show: the last frame drawn.
    pub fn texture(&self) -> Option<egui::TextureId> {
        self.texture
    }

    /// Whether a frame asked of the CPU has not arrived yet.
    pub fn is_drawing_on_cpu(&self) -> bool {
        self.cpu.is_pending()
    }

    /// The adapter's name and backend, or the CPU where it draws.
    pub fn adapter(&self, args: &RenderArgs, scene: Option<&Scene>) -> String {
        if self.cpu_reason(args, scene).is_some() {
            return format!("CPU ({} threads)", rayon::current_num_threads());
        }
        match self.gpu() {
            Some(g) => format!("{} ({:?})", g.adapter.name, g.adapter.backend),
            None => "none".into(),
        }
    }

    /// Why the CPU draws `args` of `scene`, `None` where the GPU does: asked
    /// for; no device that can run the passes; the device refused the scene
    /// and method on screen as too large; or under `auto`, a software adapter
    /// (on which the CPU renderer is faster) unless a setting only the GPU draws is on.
    pub fn cpu_reason(&self, args: &RenderArgs, scene: Option<&Scene>) -> Option<CpuReason> {
        let kind = args.renderer_kind();
        if kind == RendererKind::Cpu {
            return Some(CpuReason::Asked);
        }
        if self.gpu.is_none() {
            return Some(CpuReason::NoDevice(
                self.gpu_lacks.clone().unwrap_or_else(|| "no device".into()),
            ));
        }
        if self.refused.is_some() && self.refused == refusal_key(args, scene) {
            return Some(CpuReason::Refused);
        }
        if scene.is_some_and(|s| !s.more_levels.is_empty()) {
            return Some(CpuReason::Levels);
        }
        let software = self.gpu.as_ref().filter(|g| is_software(&g.adapter));
        match (software, kind, args.gpu_only_setting()) {
            (Some(gpu), RendererKind::Auto, None) => Some(CpuReason::Software(adapter_label(&gpu.adapter))),
            _ => None,
        }
    }

    /// Takes the CPU's frame where one arrived and shows it; the error where
    /// it could not be drawn. `full_width` is the viewport's width in pixels.
    pub fn poll_cpu(&mut self, full_width: u32) -> Option<String> {
        match self.cpu.poll()? {
            Ok(frame) => {
                self.show_cpu_frame(frame, full_width);
                None
            }
            Err(message) => Some(message),
        }
    }

    /// Draws `args` of `scene` (the CPU's frames arrive later, see
    /// [`Self::poll_cpu`]); the texture to show.
    pub fn render(
        &mut self,
        args: &RenderArgs,
        scene: &Scene,
        dragging: bool,
    ) -> Result<Option<egui::TextureId>, FrameTrouble> {
        if let Err(e) = self.draw(args, scene, dragging) {
            self.device_renderer = None;
            return match e {
                RenderError::TooLarge {
                    what,
                    needed,
                    available,
                } => {
                    self.does_not_fit = Some(format!(
                        "{} does not fit this device: {what} needs {}, the device allows {}; drawn on the CPU instead",
                        method_label(args.method),
                        human_bytes(needed),
                        human_bytes(available),
                    ));
                    self.refused = refusal_key(args, Some(scene));
                    match self.draw(args, scene, dragging) {
                        Ok(()) => Ok(self.texture),
                        Err(e) => Err(FrameTrouble::Failed(e.to_string())),
                    }
                }
                RenderError::DeviceLost(why) => Err(FrameTrouble::Replaced(self.recover_from_loss(&why))),
                e => Err(FrameTrouble::Failed(e.to_string())),
            };
        }
        if self.cpu_reason(args, Some(scene)).is_none() || args.renderer_kind() == RendererKind::Cpu {
            self.does_not_fit = None;
        }
        Ok(self.texture)
    }

    fn draw(&mut self, args: &RenderArgs, scene: &Scene, dragging: bool) -> Result<(), RenderError> {
        let look = view_settings(args, dragging);
        let mut camera = camera(args, &scene.spline);
        if dragging {
            // A coarser preview while the camera moves, so that a slow device
            // (lavapipe, the CPU) keeps up; the full frame follows when it stops.
            let shrink = preview_shrink(self.full_frame_ms);
            camera.width = camera.width.div_ceil(shrink);
            camera.height = camera.height.div_ceil(shrink);
        }
        if self.cpu_reason(args, Some(scene)).is_some() {
            self.draw_on_cpu(args, scene, camera, look);
            return Ok(());
        }
        self.cpu_frame = None;
        self.cpu.cancel();
        self.draw_on_device(args, scene, &camera, dragging, look)
    }

    fn draw_on_device(
        &mut self,
        args: &RenderArgs,
        scene: &Scene,
        camera: &Camera,
        dragging: bool,
        look: RenderSettings,
    ) -> Result<(), RenderError> {
        let Some(gpu) = &self.gpu else {
            return Ok(());
        };
        let wanted = Upload {
            scene: scene.id,
            base: scene.base_id,
            method: args.method,
            layout: args.layout,
            order: args.order,
            gpu_path: args.gpu_path,
            precision: args.precision,
            outlines: args.outlines,
            sorted_for: sorted_for(args, camera),
        };
        let stale = match &self.device_renderer {
            None => true,
            Some((_, made)) => {
                let moved_only = Upload {
                    sorted_for: made.sorted_for,
                    ..wanted.clone()
                } == *made;
                // While the camera moves, the cells keep the order of the last upload.
                !(moved_only && (dragging || made.sorted_for == wanted.sorted_for))
            }
        };
        // Another isovalue of the same field: only the cells go to the device.
        let new_cells_only = args.method != MethodArg::Conventional
            && self.device_renderer.as_ref().is_some_and(|(_, made)| {
                made.scene != wanted.scene
                    && Upload {
                        scene: wanted.scene,
                        sorted_for: wanted.sorted_for,
                        ..made.clone()
                    } == wanted
            });
        if new_cells_only {
            let (renderer, made) = self.device_renderer.as_mut().expect("checked above");
            renderer.set_active_cells(&scene.active, camera)?;
            if args.outlines {
                renderer.set_outlines(Some(&scene.active))?;
            }
            *made = wanted;
        } else if stale {
            self.device_renderer = None;
            let renderer = gpu_renderer(gpu, &scene.spline, &scene.active, None, camera, args)?;
            self.renderers_made += 1;
            self.device_renderer = Some((renderer, wanted));
        }
        let (renderer, _) = self.device_renderer.as_mut().expect("made above");
        renderer.set_settings(look)?;
        // Anti-aliasing, mapped colours and caps are finished on the host, from frames read back.
        let on_host = look.finishes_on_host();
        let started = std::time::Instant::now();
        let mut centre_ms = None;
        let picture = if on_host {
            let fields = HitFields {
                shape: &scene.spline,
                values: None,
            };
            Some(render_antialiased::<RenderError>(camera, &look, fields, |c| {
                centre_ms.get_or_insert(renderer.draw(c)?);
                renderer.read_frame()
            })?)
        } else {
            centre_ms = Some(renderer.draw(camera)?);
            None
        };
        let ms = centre_ms.unwrap_or_default();
        if camera.width == args.size.0 {
            self.full_frame_ms = ms;
        }
        self.figures = FrameFigures {
            ms,
            source: Some(renderer.timing_source()),
            buffers: renderer.buffer_bytes(),
            store: renderer.store_report(),
            size: (camera.width, camera.height),
            picture: on_host.then(|| (started.elapsed().as_secs_f64() * 1e3, look.aa * look.aa)),
            legend: picture.as_ref().and_then(|(_, legend)| legend.clone()),
        };
        self.host_frame = None;
        match picture {
            Some((frame, _)) => {
                self.show_image(&frame);
                self.host_frame = Some(frame);
            }
            None if self.own_device => {
                let frame = renderer.read_frame()?;
                self.show_image(&frame);
            }
            None => self.show_native(),
        }
        Ok(())
    }

    /// Shows the renderer's colour texture, registered with eframe's painter.
    fn show_native(&mut self) {
        let (Some(rs), Some((renderer, _))) = (&self.render_state, &self.device_renderer) else {
            return;
        };
        let Some(view) = renderer.display_view() else {
            return;
        };
        let mut egui_renderer = rs.renderer.write();
        let filter = wgpu::FilterMode::Nearest;
        match self.native_texture {
            Some(id) => egui_renderer.update_egui_texture_from_wgpu_texture(&rs.device, &view, filter, id),
            None => self.native_texture = Some(egui_renderer.register_native_texture(&rs.device, &view, filter)),
        }
        self.texture = self.native_texture;
    }

    /// Asks the CPU worker for the view (the sparse traversal; the whole
    /// domain's march for `conventional`); the last frame stays on screen
    /// until it arrives. Outlines and work colours are the GPU's only; the CPU
    /// draws the shaded surface.
    fn draw_on_cpu(&mut self, args: &RenderArgs, scene: &Scene, camera: Camera, mut look: RenderSettings) {
        self.device_renderer = None;
        let looks = level_looks(args, 1 + scene.more_levels.len());
        look.shading.color = looks[0].0;
        let more_levels = (scene.more_levels.iter().zip(&looks[1..]))
            .map(|(level, &(color, opacity))| CpuLevel {
                spline: std::sync::Arc::clone(&level.spline),
                active: std::sync::Arc::clone(&level.active),
                color,
                opacity,
            })
            .collect();
        self.cpu.request(CpuJob {
            scene: scene.id,
            spline: std::sync::Arc::clone(&scene.spline),
            active: std::sync::Arc::clone(&scene.active),
            method: args.method,
            camera,
            settings: look,
            opacity: looks[0].1,
            more_levels,
        });
    }

    fn show_cpu_frame(&mut self, drawn: CpuFrame, full_width: u32) {
        let CpuFrame {
            frame,
            ms,
            picture_ms,
            samples,
            legend,
            bytes,
        } = drawn;
        log::info!("cpu frame {}x{}: {ms:.1} ms", frame.width, frame.height);
        if frame.width == full_width {
            self.full_frame_ms = ms;
        }
        self.figures = FrameFigures {
            ms,
            source: Some(TimingSource::WallClock),
            buffers: vec![bytes],
            store: None,
            size: (frame.width, frame.height),
            picture: (samples > 1 || legend.is_some()).then_some((picture_ms, samples)),
            legend,
        };
        self.show_image(&frame);
        self.cpu_frame = Some(frame);
    }

    /// After the device was lost: a new device of the viewer's own (its frames
    /// are read back and shown as an image, so that eframe's painter is not
    /// needed for them), or the CPU; the status line that says which.
    fn recover_from_loss(&mut self, why: &str) -> String {
        self.device_renderer = None;
        self.texture = None;
        if let Some(id) = self.native_texture.take()
            && let Some(rs) = &self.render_state
        {
            rs.renderer.write().free_texture(&id);
        }
        self.egui_ctx.request_repaint();
        match GpuContext::from_env() {
            Ok(gpu) => {
                let status = format!(
                    "the device was lost ({why}); rendering on a new device, {}",
                    gpu.adapter.name
                );
                self.gpu = Some(gpu);
                self.own_device = true;
                status
            }
            Err(e) => {
                self.gpu_lacks = Some(format!("the device was lost and no new one could be made ({e})"));
                self.gpu = None;
                format!("the device was lost ({why}) and no new one could be made ({e}): drawing on the CPU")
            }
        }
    }

    /// Shows a frame read back from the viewer's own device, or the CPU's.
    fn show_image(&mut self, frame: &RenderOutput) {
        let size = [frame.width as usize, frame.height as usize];
        let image = egui::ColorImage::from_rgba_unmultiplied(size, frame.color.as_flattened());
        let options = egui::TextureOptions::NEAREST;
        let handle = match &mut self.frame_image {
            Some(handle) => {
                handle.set(image, options);
                handle
            }
            None => self
                .frame_image
                .insert(self.egui_ctx.load_texture("cellmarch frame", image, options)),
        };
        self.texture = Some(handle.id());
    }

    /// The last frame read back (colour, depth, normals), or the CPU's.
    pub fn read_frame(&self) -> Result<RenderOutput, RenderError> {
        if let Some(frame) = self.cpu_frame.as_ref().or(self.host_frame.as_ref()) {
            return Ok(frame.clone());
        }
        match &self.device_renderer {
            Some((r, _)) => r.read_frame(),
            None => Err(RenderError::BadSetting {
                what: "view",
                message: "nothing rendered yet".into(),
            }),
        }
    }

    /// The figures of the last frame, the scene and the device.
    pub fn figures_ui(&self, ui: &mut Ui, args: &RenderArgs, scene: Option<&Scene>) {
        ui.heading("Figures");
        let f = &self.figures;
        let reason = self.cpu_reason(args, scene);
        egui::Grid::new("figures")
            .num_columns(2)
            .min_col_width(96.0)
            .striped(true)
            .show(ui, |ui| {
                if let Some(source) = f.source {
                    let from = match source {
                        TimingSource::GpuTimestamps => "GPU timestamps",
                        TimingSource::WallClock => "wall clock",
                    };
                    row(ui, "frame time", format!("{:.2} ms ({from})", f.ms));
                    row(ui, "FPS", format!("{:.1}", 1000.0 / f.ms.max(1e-6)));
                    row(ui, "image", format!("{} x {}", f.size.0, f.size.1));
                }
                if let Some((ms, samples)) = f.picture {
                    row(ui, "picture", format!("{ms:.1} ms, {samples} rays per pixel"));
                }
                if let Some(scene) = scene {
                    scene_rows(ui, scene);
                }
                if !f.buffers.is_empty() {
                    let on = if reason.is_some() { "host bytes" } else { "device bytes" };
                    row(ui, on, human_bytes(f.buffers.iter().map(|b| b.bytes).sum()));
                }
                row(ui, "adapter", self.adapter(args, scene));
                ui.label("drawn on");
                let shown = ui.label(reason.as_ref().map_or("the GPU", |r| r.short()));
                if let Some(r) = reason {
                    shown.on_hover_text(r.to_string());
                }
                ui.end_row();
            });
        for b in &f.buffers {
            ui.small(format!("{}: {}", human_bytes(b.bytes), b.name));
        }
        if let Some(store) = &f.store {
            store_ui(ui, store);
        }
        if let Some(legend) = &f.legend {
            legend_ui(ui, legend);
        }
        if let Some(message) = &self.does_not_fit {
            ui.colored_label(ui.visuals().warn_fg_color, message);
        }
    }

    /// Renders from now on with `gpu`, as after a loss (a test's device to lose).
    #[cfg(test)]
    pub fn render_with(&mut self, gpu: GpuContext) {
        self.device_renderer = None;
        self.gpu = Some(gpu);
        self.own_device = true;
    }

    /// Whether the viewer renders on a device of its own (after a loss).
    #[cfg(test)]
    pub fn is_on_own_device(&self) -> bool {
        self.own_device
    }

    /// Renderers made so far.
    #[cfg(test)]
    pub fn renderers_made(&self) -> u64 {
        self.renderers_made
    }

    /// The settings the renderer on the device holds, and its buffers.
    #[cfg(test)]
    pub fn renderer_state(&self) -> Option<(cellmarch_render::RenderSettings, Vec<BufferBytes>)> {
        self.device_renderer
            .as_ref()
            .map(|(r, _)| (*r.settings(), r.buffer_bytes()))
    }

    /// The CPU worker (tests hold it).
    #[cfg(test)]
    pub fn cpu_worker(&self) -> &CpuWorker {
        &self.cpu
    }
}

/// The grid and its active cells, as rows of the figures.
fn scene_rows(ui: &mut Ui, scene: &Scene) {
    let g = scene.spline.grid();
    let cells = g.cell_count();
    row(ui, "grid", format!("{} x {} x {}", g.dims[0], g.dims[1], g.dims[2]));
    row(
        ui,
        "active cells",
        format!(
            "{} ({:.3} % of {cells})",
            scene.active.len(),
            100.0 * scene.active.len() as f64 / cells as f64
        ),
    );
    if !scene.more_levels.is_empty() {
        let further: Vec<String> = (scene.more_levels.iter())
            .map(|l| format!("{:.4}: {} cells", l.level, l.active.len()))
            .collect();
        row(ui, "further levels", further.join(", "));
    }
}

fn row(ui: &mut Ui, name: &str, value: String) {
    ui.label(name);
    ui.label(value);
    ui.end_row();
}

/// What a refusal of the device is remembered by, for `args` of `scene`.
fn refusal_key(args: &RenderArgs, scene: Option<&Scene>) -> Option<RefusalKey> {
    scene.map(|s| (s.id, args.method, args.layout, args.gpu_path))
}

/// A mapped colouring's legend: its title, the colour bar and its ends' values.
fn legend_ui(ui: &mut Ui, legend: &Legend) {
    ui.label(&legend.title);
    let (rect, _) = ui.allocate_exact_size(egui::vec2(ui.available_width().min(240.0), 14.0), egui::Sense::hover());
    let steps = 64;
    for k in 0..steps {
        let t = f64::from(k) / f64::from(steps - 1);
        let [r, g, b] = legend.map.srgb8(t);
        let x0 = rect.left() + rect.width() * k as f32 / steps as f32;
        let x1 = rect.left() + rect.width() * (k + 1) as f32 / steps as f32;
        let piece = egui::Rect::from_x_y_ranges(x0..=x1, rect.y_range());
        ui.painter().rect_filled(piece, 0.0, egui::Color32::from_rgb(r, g, b));
    }
    let [lo, hi] = legend.labels();
    ui.horizontal(|ui| {
        ui.small(lo);
        ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| ui.small(hi));
    });
}

/// The traversal's store: bytes per active cell, then binding by binding.
fn store_ui(ui: &mut Ui, store: &StoreReport) {
    ui.small(format!(
        "traversal store: {:.1} bytes per active cell ({:?}; compact layout 111, paper 1116)",
        store.bytes_per_active_cell(),
        store.layout.precision
    ));
    for (n, bytes) in store.binding_bytes.iter().enumerate() {
        ui.small(format!("  binding {n}: {}", human_bytes(*bytes)));
    }
}

/// The factor by which a moving view is rendered smaller: none where the last
/// frame took under 40 ms, else enough to bring it there (at most 4).
pub fn preview_shrink(last_frame_ms: f64) -> u32 {
    match last_frame_ms {
        ms if ms < 40.0 => 1,
        ms if ms < 160.0 => 2,
        _ => 4,
    }
}

/// The settings a view is drawn with: `args`' (a second field's colouring is
/// `cellmarch render`'s only, so the surface's here), anti-aliased only while
/// the camera rests.
pub fn view_settings(args: &RenderArgs, dragging: bool) -> RenderSettings {
    let mut look = settings(args);
    if look.shading.color_by == ColorBy::Field {
        look.shading.color_by = ColorBy::Surface;
    }
    if dragging {
        look.aa = 1;
    }
    look
}

/// The colour and opacity of each of `count` levels ([`RenderArgs::level_look`]).
pub fn level_looks(args: &RenderArgs, count: usize) -> Vec<([f64; 3], f64)> {
    (0..count).map(|k| args.level_look(k)).collect()
}

/// The eye the front-to-back order is sorted for; `None` where the order does not depend on it.
fn sorted_for(args: &RenderArgs, camera: &Camera) -> Option<[f64; 3]> {
    // The traversal draws no cells, so their order is not uploaded.
    (args.order == OrderArg::FrontToBack && args.method != MethodArg::Conventional && !settings(args).traverses())
        .then_some(camera.eye.to_array())
}
