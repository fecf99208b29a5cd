//! The viewer's state and its frame: the panel edits one [`RenderArgs`], the
//! viewport renders it with the renderer of `cellmarch render`, on eframe's device.

use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::Instant;

use cellmarch_render::{
    BufferBytes, Camera, CpuScene, GpuContext, GpuRenderer, RenderError, RenderOutput, RendererKind, SparseCells,
    TimingSource, adapter_label, dense_cells_checked, is_software, missing_capabilities, render_cpu, render_sparse,
};
use glam::DVec3;

use super::loader::{Loader, Scene, SceneRequest};
use super::orbit::Pose;
use crate::cli::{MethodArg, OrderArg, RenderArgs};
use crate::render::{camera, cpu_cell_bytes, gpu_renderer, settings};

/// What the uploaded renderer was made for: a change of any of these uploads again.
#[derive(Debug, Clone, PartialEq)]
struct Upload {
    scene: u64,
    /// The fitted field the scene's cells come from.
    base: u64,
    method: MethodArg,
    layout: crate::cli::LayoutArg,
    order: OrderArg,
    outlines: bool,
    /// The eye the cells were sorted for (front-to-back order only).
    sorted_for: Option<[f64; 3]>,
}

/// The last frame's figures.
#[derive(Debug, Clone, Default)]
pub struct FrameFigures {
    /// Milliseconds of the last frame.
    pub ms: f64,
    /// Where the time came from.
    pub source: Option<TimingSource>,
    /// Bytes per device buffer.
    pub buffers: Vec<BufferBytes>,
    /// Pixels of the last frame.
    pub size: (u32, u32),
}

/// The viewer.
pub struct Viewer {
    /// The settings of the view on screen, as `cellmarch render` takes them.
    pub args: RenderArgs,
    /// The scene the panel asks for (applied once loaded).
    pub wanted: SceneRequest,
    /// The scene on screen.
    pub scene: Option<Scene>,
    /// Background fitting.
    pub loader: Loader,
    /// The path field of the panel.
    pub path_text: String,
    /// The last error (a load or an upload that failed), shown in the panel.
    pub error: Option<String>,
    /// Why the method cannot run on this device, with the numbers.
    pub does_not_fit: Option<String>,
    /// A line about the last action (saved files, copied command).
    pub status: Option<String>,
    /// The last frame's figures.
    pub figures: FrameFigures,
    /// The help window is open.
    pub help_open: bool,
    /// Light azimuth and elevation in degrees, where the light is set by hand.
    pub light_angles: (f64, f64),
    /// The viewport changed since the last frame.
    pub dirty: bool,
    /// A pointer button is down over the viewport (the camera is moving).
    pub dragging: bool,
    /// Save a screenshot of the window, then quit.
    pub screenshot: Option<PathBuf>,
    /// The screenshot was asked for.
    pub screenshot_asked: bool,
    /// Why saving the screenshot failed.
    pub screenshot_failure: Arc<Mutex<Option<String>>>,
    /// The time of the last frame drawn at full size, milliseconds.
    pub full_frame_ms: f64,
    /// Where the panel's save buttons write (the current directory).
    pub save_dir: PathBuf,
    gpu: Option<GpuContext>,
    /// Why eframe's adapter cannot run the passes (the CPU draws then).
    gpu_lacks: Option<String>,
    /// `gpu` is the viewer's own device, made after eframe's was lost: its frames
    /// are read back and shown as an egui image.
    own_device: bool,
    render_state: Option<egui_wgpu::RenderState>,
    egui_ctx: egui::Context,
    renderer: Option<(GpuRenderer, Upload)>,
    /// Renderers made so far (a new isovalue swaps the cells instead).
    renderers_made: u64,
    texture: Option<egui::TextureId>,
    /// The renderer's colour texture registered with eframe's painter (frames
    /// drawn on eframe's device); `frame_image` holds the others.
    native_texture: Option<egui::TextureId>,
    /// The read-back frame of the viewer's own device, or the CPU's frame.
    frame_image: Option<egui::TextureHandle>,
    /// The scene's cells as the CPU renderer reads them.
    cpu_cells: Option<CpuCells>,
    /// The last frame drawn on the CPU (none while the GPU draws).
    cpu_frame: Option<RenderOutput>,
    /// The scene, method and layout the device refused as too large: drawn on
    /// the CPU instead until one of them changes.
    refused: Option<(u64, MethodArg, crate::cli::LayoutArg)>,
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
}

impl CpuReason {
    /// A few words for the panel.
    pub fn short(&self) -> &'static str {
        match self {
            Self::Asked => "the CPU, as asked",
            Self::NoDevice(_) => "the CPU: the adapter cannot run the passes",
            Self::Refused => "the CPU: the device refused the field",
            Self::Software(_) => "the CPU (auto: a software adapter)",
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
        }
    }
}

/// A scene's cells for the CPU renderer: the sparse traversal's bricks, or
/// every cell for `conventional`'s march of the whole domain.
struct CpuCells {
    scene: u64,
    cells: CpuCellsKind,
}

enum CpuCellsKind {
    Sparse(SparseCells),
    Dense(Vec<cellmarch_field::BernsteinCell>),
}

impl CpuCells {
    /// The cells `method` needs for `scene`; the dense cells of `conventional`
    /// only where they fit in the host's available memory.
    fn new(scene: &Scene, method: MethodArg) -> Result<Self, String> {
        let cells = match method {
            MethodArg::Conventional => {
                CpuCellsKind::Dense(dense_cells_checked(&scene.spline).map_err(|e| e.to_string())?)
            }
            _ => CpuCellsKind::Sparse(SparseCells::new(&scene.active)),
        };
        Ok(Self { scene: scene.id, cells })
    }

    /// Whether these are the cells `method` needs for `scene`.
    fn serve(&self, scene: &Scene, method: MethodArg) -> bool {
        let dense = matches!(self.cells, CpuCellsKind::Dense(_));
        self.scene == scene.id && dense == (method == MethodArg::Conventional)
    }

    fn render(&self, scene: &Scene, camera: &Camera, settings: &cellmarch_render::RenderSettings) -> RenderOutput {
        match &self.cells {
            CpuCellsKind::Sparse(cells) => render_sparse(cells, camera, settings),
            CpuCellsKind::Dense(cells) => {
                let dense = CpuScene::Dense {
                    grid: *scene.spline.grid(),
                    cells,
                };
                render_cpu(&dense, camera, settings)
            }
        }
    }

    fn bytes(&self) -> BufferBytes {
        match &self.cells {
            CpuCellsKind::Sparse(cells) => cpu_cell_bytes(Some(cells), &[]),
            CpuCellsKind::Dense(cells) => cpu_cell_bytes(None, cells),
        }
    }
}

impl Viewer {
    /// A viewer of `args`, rendering on eframe's wgpu device (`render_state`);
    /// the first scene starts loading at once.
    pub fn new(args: RenderArgs, render_state: Option<egui_wgpu::RenderState>, ctx: &egui::Context) -> Self {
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
        let mut args = args;
        if args.input.path.is_none() && args.input.scene.is_none() {
            args.input.scene = Some(cellmarch_field::Scene::HoleySphere.name().into());
        }
        let wanted = SceneRequest {
            input: args.input.clone(),
            active: args.active,
            samples: args.samples,
        };
        let mut loader = Loader::new(move || repaint_ctx.request_repaint());
        loader.start(wanted.clone(), None);
        let path_text = args
            .input
            .path
            .as_ref()
            .map(|p| p.display().to_string())
            .unwrap_or_default();
        let light_angles = args.light.map(angles_of).unwrap_or((30.0, 40.0));
        Self {
            args,
            wanted,
            scene: None,
            loader,
            path_text,
            error: None,
            does_not_fit: None,
            status: None,
            figures: FrameFigures::default(),
            help_open: false,
            light_angles,
            dirty: true,
            dragging: false,
            screenshot: None,
            screenshot_asked: false,
            screenshot_failure: Arc::default(),
            save_dir: PathBuf::from("."),
            full_frame_ms: 0.0,
            gpu,
            gpu_lacks,
            own_device: false,
            render_state,
            egui_ctx: ctx.clone(),
            renderer: None,
            renderers_made: 0,
            texture: None,
            native_texture: None,
            frame_image: None,
            cpu_cells: None,
            cpu_frame: None,
            refused: None,
        }
    }

    /// The device, where eframe gave one.
    pub fn gpu(&self) -> Option<&GpuContext> {
        self.gpu.as_ref()
    }

    /// The adapter's name and backend, or the CPU where it draws.
    pub fn adapter(&self) -> String {
        if self.on_cpu() {
            return format!("CPU ({} threads)", rayon::current_num_threads());
        }
        match self.gpu() {
            Some(g) => format!("{} ({:?})", g.adapter.name, g.adapter.backend),
            None => "none".into(),
        }
    }

    /// Whether frames are drawn on the CPU (see [`Self::cpu_reason`]).
    pub fn on_cpu(&self) -> bool {
        self.cpu_reason().is_some()
    }

    /// Why the CPU draws, `None` where the GPU does: asked for; no device
    /// that can run the passes; the device refused the scene and method on
    /// screen as too large; or under `auto`, a software adapter (on which the
    /// CPU renderer is faster) unless a setting only the GPU draws is on.
    pub fn cpu_reason(&self) -> Option<CpuReason> {
        let kind = self.args.renderer_kind();
        if kind == RendererKind::Cpu {
            return Some(CpuReason::Asked);
        }
        if self.gpu.is_none() {
            return Some(CpuReason::NoDevice(
                self.gpu_lacks.clone().unwrap_or_else(|| "no device".into()),
            ));
        }
        if self.refused.is_some() && self.refused == self.refusal_key() {
            return Some(CpuReason::Refused);
        }
        let software = self.gpu.as_ref().filter(|g| is_software(&g.adapter));
        match (software, kind, self.args.gpu_only_setting()) {
            (Some(gpu), RendererKind::Auto, None) => Some(CpuReason::Software(adapter_label(&gpu.adapter))),
            _ => None,
        }
    }

    /// What a refusal of the device is remembered by.
    fn refusal_key(&self) -> Option<(u64, MethodArg, crate::cli::LayoutArg)> {
        self.scene.as_ref().map(|s| (s.id, self.args.method, self.args.layout))
    }

    /// Whether nothing is loading.
    pub fn is_idle(&self) -> bool {
        self.loader.pending().is_none()
    }

    /// The camera of the view on screen (the framing of the domain before the first scene).
    pub fn camera(&self) -> Option<Camera> {
        self.scene.as_ref().map(|s| camera(&self.args, &s.spline))
    }

    /// The camera pose, the defaults filled in.
    pub fn pose(&self) -> Option<Pose> {
        self.camera().map(|c| Pose {
            eye: c.eye,
            target: c.target,
            up: c.up,
        })
    }

    /// Sets eye and target (up stays).
    pub fn set_pose(&mut self, pose: Pose) {
        self.args.eye = Some(pose.eye.to_array());
        self.args.target = Some(pose.target.to_array());
        self.dirty = true;
    }

    /// Back to the documented framing of the domain.
    pub fn reset_camera(&mut self) {
        let d = crate::command_line::default_render_args();
        self.args.eye = None;
        self.args.target = None;
        self.args.up = d.up;
        self.args.fov = d.fov;
        self.dirty = true;
    }

    /// Takes a finished job and starts one where the panel asks for another scene.
    pub fn update_scene(&mut self) {
        if let Some((request, outcome)) = self.loader.poll() {
            match outcome {
                Ok(scene) => {
                    // A new domain gets its own framing; the first scene keeps the
                    // camera of the command line.
                    let bounds = |g: &cellmarch_field::Grid| (g.min, g.max());
                    let new_domain = self
                        .scene
                        .as_ref()
                        .is_some_and(|s| bounds(s.spline.grid()) != bounds(scene.spline.grid()));
                    self.args.input = request.input;
                    self.args.active = request.active;
                    self.args.samples = request.samples;
                    self.scene = Some(scene);
                    self.error = None;
                    if new_domain {
                        self.args.eye = None;
                        self.args.target = None;
                    }
                    self.dirty = true;
                }
                Err(e) => {
                    self.error = Some(e);
                    // The panel goes back to what is on screen.
                    self.wanted = SceneRequest {
                        input: self.args.input.clone(),
                        active: self.args.active,
                        samples: self.args.samples,
                    };
                }
            }
        }
        let on_screen = self.scene.as_ref().map(|s| &s.request);
        if Some(&self.wanted) != on_screen && Some(&self.wanted) != self.loader.pending() {
            self.loader.start(self.wanted.clone(), self.scene.as_ref());
        }
    }

    /// Renders the view into the renderer's colour texture and registers it
    /// with egui, where something changed; the texture to show.
    pub fn render(&mut self, size: (u32, u32)) -> Option<egui::TextureId> {
        if size.0 == 0 || size.1 == 0 {
            return self.texture;
        }
        if self.args.size != size {
            self.args.size = size;
            self.dirty = true;
        }
        if !self.dirty {
            return self.texture;
        }
        self.dirty = false;
        if let Err(e) = self.draw() {
            self.renderer = None;
            match e {
                RenderError::TooLarge {
                    what,
                    needed,
                    available,
                } => {
                    self.does_not_fit = Some(format!(
                        "{} does not fit this device: {what} needs {}, the device allows {}; drawn on the CPU instead",
                        method_label(self.args.method),
                        super::panel::bytes(needed),
                        super::panel::bytes(available),
                    ));
                    self.refused = self.refusal_key();
                    return match self.draw() {
                        Ok(()) => self.texture,
                        Err(e) => {
                            self.error = Some(e.to_string());
                            None
                        }
                    };
                }
                RenderError::DeviceLost(why) => self.recover_from_loss(&why),
                e => self.error = Some(e.to_string()),
            }
            return None;
        }
        if !self.on_cpu() || self.args.renderer_kind() == RendererKind::Cpu {
            self.does_not_fit = None;
        }
        self.texture
    }

    fn draw(&mut self) -> Result<(), RenderError> {
        let Some(scene) = &self.scene else {
            return Ok(());
        };
        let mut camera = camera(&self.args, &scene.spline);
        if self.dragging {
            // A coarser preview while the camera moves, so that a slow device
            // (lavapipe, the CPU) keeps up; the full frame follows when it stops.
            let shrink = preview_shrink(self.full_frame_ms);
            camera.width = camera.width.div_ceil(shrink);
            camera.height = camera.height.div_ceil(shrink);
        }
        if self.on_cpu() {
            self.draw_on_cpu(&camera);
            return Ok(());
        }
        self.cpu_frame = None;
        let (Some(gpu), Some(scene)) = (&self.gpu, &self.scene) else {
            return Ok(());
        };
        let wanted = Upload {
            scene: scene.id,
            base: scene.base_id,
            method: self.args.method,
            layout: self.args.layout,
            order: self.args.order,
            outlines: self.args.outlines,
            sorted_for: sorted_for(&self.args, &camera),
        };
        let stale = match &self.renderer {
            None => true,
            Some((_, made)) => {
                let moved_only = Upload {
                    sorted_for: made.sorted_for,
                    ..wanted.clone()
                } == *made;
                // While the camera moves, the cells keep the order of the last upload.
                !(moved_only && (self.dragging || made.sorted_for == wanted.sorted_for))
            }
        };
        // Another isovalue of the same field: only the cells go to the device.
        let new_cells_only = self.args.method != MethodArg::Conventional
            && self.renderer.as_ref().is_some_and(|(_, made)| {
                made.scene != wanted.scene
                    && Upload {
                        scene: wanted.scene,
                        sorted_for: wanted.sorted_for,
                        ..made.clone()
                    } == wanted
            });
        if new_cells_only {
            let (renderer, made) = self.renderer.as_mut().expect("checked above");
            renderer.set_active_cells(&scene.active, &camera)?;
            if self.args.outlines {
                renderer.set_outlines(Some(&scene.active))?;
            }
            *made = wanted;
        } else if stale {
            self.renderer = None;
            let renderer = gpu_renderer(gpu, &scene.spline, &scene.active, &camera, &self.args)?;
            self.renderers_made += 1;
            self.renderer = Some((renderer, wanted));
        }
        let (renderer, _) = self.renderer.as_mut().expect("made above");
        renderer.set_settings(settings(&self.args))?;
        let ms = renderer.draw(&camera)?;
        if camera.width == self.args.size.0 {
            self.full_frame_ms = ms;
        }
        self.figures = FrameFigures {
            ms,
            source: Some(renderer.timing_source()),
            buffers: renderer.buffer_bytes(),
            size: (camera.width, camera.height),
        };
        if self.own_device {
            let frame = renderer.read_frame()?;
            self.show_read_back(&frame);
        } else if let (Some(rs), Some(view)) = (&self.render_state, renderer.display_view()) {
            let mut egui_renderer = rs.renderer.write();
            let filter = wgpu::FilterMode::Nearest;
            match self.native_texture {
                Some(id) => egui_renderer.update_egui_texture_from_wgpu_texture(&rs.device, &view, filter, id),
                None => self.native_texture = Some(egui_renderer.register_native_texture(&rs.device, &view, filter)),
            }
            self.texture = self.native_texture;
        }
        Ok(())
    }

    /// Draws the view with the CPU renderer (the sparse traversal; the whole
    /// domain's march for `conventional`) and shows it as an image. Outlines
    /// and work colours are the GPU's only; the CPU draws the shaded surface.
    fn draw_on_cpu(&mut self, camera: &Camera) {
        let Some(scene) = &self.scene else { return };
        self.renderer = None;
        if !self
            .cpu_cells
            .as_ref()
            .is_some_and(|c| c.serve(scene, self.args.method))
        {
            // The old cells go first: a dense grid can be large.
            self.cpu_cells = None;
            match CpuCells::new(scene, self.args.method) {
                Ok(cells) => self.cpu_cells = Some(cells),
                Err(message) => {
                    self.error = Some(message);
                    return;
                }
            }
        }
        let cells = self.cpu_cells.as_ref().expect("made above");
        let started = Instant::now();
        let frame = cells.render(scene, camera, &settings(&self.args));
        let ms = started.elapsed().as_secs_f64() * 1e3;
        if camera.width == self.args.size.0 {
            self.full_frame_ms = ms;
        }
        self.figures = FrameFigures {
            ms,
            source: Some(TimingSource::WallClock),
            buffers: vec![cells.bytes()],
            size: (camera.width, camera.height),
        };
        self.show_read_back(&frame);
        self.cpu_frame = Some(frame);
    }

    /// After the device was lost: a new device of the viewer's own (its frames
    /// are read back and shown as an image, so that eframe's painter is not
    /// needed for them), and the scene drawn again on it.
    fn recover_from_loss(&mut self, why: &str) {
        self.renderer = None;
        self.texture = None;
        if let Some(id) = self.native_texture.take()
            && let Some(rs) = &self.render_state
        {
            rs.renderer.write().free_texture(&id);
        }
        match GpuContext::from_env() {
            Ok(gpu) => {
                self.status = Some(format!(
                    "the device was lost ({why}); rendering on a new device, {}",
                    gpu.adapter.name
                ));
                self.gpu = Some(gpu);
                self.own_device = true;
                self.dirty = true;
                self.egui_ctx.request_repaint();
            }
            Err(e) => {
                self.status = Some(format!(
                    "the device was lost ({why}) and no new one could be made ({e}): drawing on the CPU"
                ));
                self.gpu_lacks = Some(format!("the device was lost and no new one could be made ({e})"));
                self.gpu = None;
                self.dirty = true;
                self.egui_ctx.request_repaint();
            }
        }
    }

    /// Shows a frame read back from the viewer's own device.
    fn show_read_back(&mut self, frame: &cellmarch_render::RenderOutput) {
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

    /// Renders from now on with `gpu`, as after a loss (a test's device to lose).
    #[cfg(test)]
    pub fn render_with(&mut self, gpu: GpuContext) {
        self.renderer = None;
        self.gpu = Some(gpu);
        self.own_device = true;
        self.dirty = true;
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
        self.renderer.as_ref().map(|(r, _)| (*r.settings(), r.buffer_bytes()))
    }

    /// The last frame read back (colour, depth, normals), or the CPU's.
    pub fn read_frame(&self) -> Result<cellmarch_render::RenderOutput, RenderError> {
        if let Some(frame) = &self.cpu_frame {
            return Ok(frame.clone());
        }
        match &self.renderer {
            Some((r, _)) => r.read_frame(),
            None => Err(RenderError::BadSetting {
                what: "view",
                message: "nothing rendered yet".into(),
            }),
        }
    }

    /// The surface point under viewport pixel (`px`, `py`), from the last frame's depth.
    pub fn surface_point(&self, px: u32, py: u32) -> Option<DVec3> {
        let out = self.read_frame().ok()?;
        let camera = self.camera()?;
        if px >= out.width || py >= out.height {
            return None;
        }
        let z = f64::from(out.depth[(py * out.width + px) as usize]);
        if !z.is_finite() {
            return None;
        }
        let ray = camera.ray(px, py);
        Some(camera.eye + ray * (z / ray.dot(camera.frame().forward)))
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

/// The eye the front-to-back order is sorted for; `None` where the order does not depend on it.
fn sorted_for(args: &RenderArgs, camera: &Camera) -> Option<[f64; 3]> {
    (args.order == OrderArg::FrontToBack && args.method != MethodArg::Conventional).then_some(camera.eye.to_array())
}

/// The method's name on the command line.
pub fn method_label(m: MethodArg) -> &'static str {
    match m {
        MethodArg::Proposed => "proposed",
        MethodArg::Conventional => "conventional",
        MethodArg::Exact => "exact",
    }
}

/// Azimuth and elevation (degrees) of a direction.
pub fn angles_of(d: [f64; 3]) -> (f64, f64) {
    let v = DVec3::from_array(d).normalize_or(DVec3::Y);
    (v.x.atan2(v.z).to_degrees(), v.y.clamp(-1.0, 1.0).asin().to_degrees())
}

/// The direction of an azimuth and elevation (degrees).
pub fn direction_of(azimuth: f64, elevation: f64) -> [f64; 3] {
    let (a, e) = (azimuth.to_radians(), elevation.to_radians());
    [a.sin() * e.cos(), e.sin(), a.cos() * e.cos()]
}
