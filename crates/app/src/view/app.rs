//! The viewer's state, in parts: the settings on screen (one [`RenderArgs`], as
//! `cellmarch render` takes them), the scene, the look and the renderer; the
//! panel and the viewport edit the parts, and the frame is rendered here.

use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use cellmarch_render::{Camera, RenderError, RenderOutput};
use glam::DVec3;

use super::clipping::{ClipView, Clipping};
use super::loader::{Scene, SceneRequest};
use super::look::Look;
use super::orbit::Pose;
use super::renderer::{CpuReason, FrameTrouble, ViewRenderer};
use super::scene::{Loaded, SceneState};
use crate::cli::RenderArgs;
use crate::render::camera;

/// `--screenshot`: where the window's pixels go once the first frame is shown.
#[derive(Default)]
pub struct Screenshot {
    /// Save a screenshot of the window, then quit.
    pub path: Option<PathBuf>,
    /// The screenshot was asked for.
    pub asked: bool,
    /// Why saving the screenshot failed.
    pub failure: Arc<Mutex<Option<String>>>,
}

/// `args` with the holey sphere as the scene where neither a file nor a scene is given.
pub fn with_default_scene(mut args: RenderArgs) -> RenderArgs {
    if args.input.path.is_none() && args.input.scene.is_none() {
        args.input.scene = Some(cellmarch_field::Scene::HoleySphere.name().into());
    }
    args
}

/// The viewer.
pub struct Viewer {
    /// The settings of the view on screen, as `cellmarch render` takes them.
    pub args: RenderArgs,
    /// The scene asked for and the scene on screen.
    pub scene: SceneState,
    /// The light's angles beside the settings.
    pub look: Look,
    /// Whether a clip plane follows the camera.
    pub clipping: Clipping,
    /// The renderer, its frame and its figures.
    pub renderer: ViewRenderer,
    /// The last error (a load or a frame that failed), shown in the panel.
    pub error: Option<String>,
    /// A line about the last action (saved files, copied command).
    pub status: Option<String>,
    /// The help window is open.
    pub help_open: bool,
    /// The viewport changed since the last frame.
    pub dirty: bool,
    /// The viewport had no pixels at the last frame (the panel takes the window).
    pub viewport_empty: bool,
    /// A pointer button is down over the viewport (the camera is moving).
    pub dragging: bool,
    /// `--screenshot`.
    pub screenshot: Screenshot,
    /// Where the panel's save buttons write (the current directory).
    pub save_dir: PathBuf,
}

impl Viewer {
    /// A viewer of `args`, rendering on eframe's wgpu device (`render_state`);
    /// the first scene starts loading at once.
    #[cfg(test)]
    pub fn new(args: RenderArgs, render_state: Option<egui_wgpu::RenderState>, ctx: &egui::Context) -> Self {
        let args = with_default_scene(args);
        let repaint_ctx = ctx.clone();
        let scene = SceneState::new(request_of(&args), move || repaint_ctx.request_repaint());
        Self::with_scene(args, scene, render_state, ctx)
    }

    /// A viewer of `args` whose first scene is already loading in `scene`
    /// (started before the window opened, so that the two overlap).
    pub fn with_scene(
        args: RenderArgs,
        scene: SceneState,
        render_state: Option<egui_wgpu::RenderState>,
        ctx: &egui::Context,
    ) -> Self {
        let args = with_default_scene(args);
        Self {
            scene,
            look: Look::new(&args),
            clipping: Clipping::default(),
            renderer: ViewRenderer::new(render_state, ctx),
            args,
            error: None,
            status: None,
            help_open: false,
            dirty: true,
            viewport_empty: false,
            dragging: false,
            screenshot: Screenshot::default(),
            save_dir: PathBuf::from("."),
        }
    }

    /// The scene on screen.
    pub fn current_scene(&self) -> Option<&Scene> {
        self.scene.current()
    }

    /// The device, where eframe gave one.
    #[cfg(test)]
    pub fn gpu(&self) -> Option<&cellmarch_render::GpuContext> {
        self.renderer.gpu()
    }

    /// The adapter's name and backend, or the CPU where it draws.
    #[cfg(test)]
    pub fn adapter(&self) -> String {
        self.renderer.adapter(&self.args, self.scene.current())
    }

    /// Whether frames are drawn on the CPU (see [`Self::cpu_reason`]).
    pub fn on_cpu(&self) -> bool {
        self.cpu_reason().is_some()
    }

    /// Why the CPU draws, `None` where the GPU does (see [`ViewRenderer::cpu_reason`]).
    pub fn cpu_reason(&self) -> Option<CpuReason> {
        self.renderer.cpu_reason(&self.args, self.scene.current())
    }

    /// Whether nothing is loading and no frame is being drawn on the CPU.
    pub fn is_idle(&self) -> bool {
        !self.scene.is_loading() && !self.renderer.is_drawing_on_cpu()
    }

    /// The camera of the view on screen (the framing of the domain before the first scene).
    pub fn camera(&self) -> Option<Camera> {
        self.scene.current().map(|s| camera(&self.args, &s.spline))
    }

    /// The domain and camera the clipping section places planes by.
    pub fn clip_view(&self) -> Option<ClipView> {
        let grid = *self.scene.current()?.spline.grid();
        Some(ClipView {
            domain: [grid.min, grid.max()],
            camera: self.camera()?,
        })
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
        match self.scene.update(request_of(&self.args)) {
            Some(Loaded::Scene { request, new_domain }) => {
                self.args.input = request.input;
                self.args.active = request.active;
                self.args.samples = request.samples;
                self.error = None;
                // A new domain gets its own framing; the first scene keeps the
                // camera of the command line.
                if new_domain {
                    self.args.eye = None;
                    self.args.target = None;
                }
                self.dirty = true;
            }
            Some(Loaded::Failed(e)) => self.error = Some(e),
            None => {}
        }
    }

    /// Renders the view where something changed (the CPU's frame arrives
    /// later, on a worker) and takes a CPU frame that arrived; the texture to show.
    pub fn render(&mut self, size: (u32, u32)) -> Option<egui::TextureId> {
        self.viewport_empty = size.0 == 0 || size.1 == 0;
        if self.viewport_empty {
            return self.renderer.texture();
        }
        if self.args.size != size {
            self.args.size = size;
            self.dirty = true;
        }
        if let Some(e) = self.renderer.poll_cpu(self.args.size.0) {
            self.error = Some(e);
        }
        if !self.dirty {
            return self.renderer.texture();
        }
        self.dirty = false;
        let Some(scene) = self.scene.current() else {
            return self.renderer.texture();
        };
        match self.renderer.render(&self.args, scene, self.dragging) {
            Ok(texture) => texture,
            Err(FrameTrouble::Failed(e)) => {
                self.error = Some(e);
                None
            }
            Err(FrameTrouble::Replaced(status)) => {
                self.status = Some(status);
                self.dirty = true;
                None
            }
        }
    }

    /// The last frame read back (colour, depth, normals), or the CPU's.
    pub fn read_frame(&self) -> Result<RenderOutput, RenderError> {
        self.renderer.read_frame()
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

    /// Renders from now on with `gpu`, as after a loss (a test's device to lose).
    #[cfg(test)]
    pub fn render_with(&mut self, gpu: cellmarch_render::GpuContext) {
        self.renderer.render_with(gpu);
        self.dirty = true;
    }
}

/// The scene request of the settings on screen.
pub(super) fn request_of(args: &RenderArgs) -> SceneRequest {
    SceneRequest {
        input: args.input.clone(),
        active: args.active,
        samples: args.samples,
    }
}
