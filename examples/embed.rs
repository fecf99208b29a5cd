//! A host application's window (winit + wgpu) that draws a rotating mesh of
//! its own and cellmarch's implicit surface into one render pass with one depth
//! buffer, so that each hides the other where it is in front:
//! `cargo run --release --example embed --features embed-example -- [--frames N] [--out shot.png]`.
//!
//! With `--frames N` it quits after N frames; with `--out` it also draws the
//! last frame offscreen, writes it, and fails unless both the mesh and the
//! surface show (CI runs it so under Xvfb on lavapipe).
//!
//! The few calls of cellmarch's side are marked "cellmarch:".

#[path = "support/mod.rs"]
mod support;

use std::path::PathBuf;
use std::sync::Arc;

use cellmarch::field::{ActiveSearch, NoProgress, Scene, fit_scene};
use cellmarch::render::{Camera, DepthMode, GpuContext, GpuPath, GpuRenderer, HostDrawing, HostTarget, RenderSettings};
use glam::{DMat4, DVec3, Mat4, Vec3};
use support::{BoxPlacement, DEPTH_FORMAT, MeshBox, OFFSCREEN_FORMAT, Offscreen};
use winit::application::ApplicationHandler;
use winit::event::WindowEvent;
use winit::event_loop::{ActiveEventLoop, EventLoop};
use winit::window::{Window, WindowId};

type Error = Box<dyn std::error::Error>;

const SIZE: u32 = 480;
const BACKGROUND: [f64; 3] = [0.02, 0.02, 0.03];
const BAR_COLOR: [f32; 3] = [0.15, 0.35, 0.9];

/// The command line.
struct Options {
    frames: Option<u32>,
    out: Option<PathBuf>,
}

fn options() -> Result<Options, Error> {
    let mut o = Options {
        frames: None,
        out: None,
    };
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--frames" => {
                let n = args.next().ok_or("--frames needs a number")?;
                o.frames = Some(n.parse().map_err(|e| format!("--frames {n:?}: {e}"))?);
            }
            "--out" => o.out = Some(args.next().ok_or("--out needs a path")?.into()),
            other => return Err(format!("unknown argument {other:?}; expected --frames N or --out FILE.png").into()),
        }
    }
    Ok(o)
}

/// Everything made once the window exists.
struct Host {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    depth: wgpu::TextureView,
    ctx: GpuContext,
    mesh: MeshBox,
    renderer: GpuRenderer,
    on_screen: HostDrawing,
    frame: u32,
}

/// The host's camera: fixed, so that the cells keep their front-to-back order.
fn view_and_projection(width: u32, height: u32) -> (DMat4, DMat4) {
    let view = DMat4::look_at_rh(DVec3::new(1.6, 1.1, 2.6), DVec3::ZERO, DVec3::Y);
    let aspect = f64::from(width) / f64::from(height);
    (view, DMat4::perspective_rh(35f64.to_radians(), aspect, 0.1, 20.0))
}

/// The host's mesh at frame `n`: a bar through the shell, turning about y.
fn bar(n: u32) -> BoxPlacement {
    BoxPlacement {
        lo: Vec3::new(-1.0, -0.12, -0.12),
        hi: Vec3::new(1.0, 0.12, 0.12),
        model: Mat4::from_rotation_y(n as f32 * 0.05) * Mat4::from_rotation_z(0.3),
        color: BAR_COLOR,
        shade: true,
    }
}

impl Host {
    fn new(window: Arc<Window>) -> Result<Self, Error> {
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let surface = instance.create_surface(Arc::clone(&window))?;
        let adapters = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()));
        let usable: Vec<wgpu::Adapter> = adapters
            .into_iter()
            .filter(|a| a.is_surface_supported(&surface))
            .collect();
        // cellmarch: the adapter choice of the command line, and the device it needs.
        let adapter = GpuContext::choose_adapter(&usable)?;
        let (device, queue) = pollster::block_on(adapter.request_device(&GpuContext::device_descriptor(&adapter)))?;
        let ctx = GpuContext::from_device(device, queue, adapter.get_info());
        let size = window.inner_size();
        let mut config = surface
            .get_default_config(&adapter, size.width.max(1), size.height.max(1))
            .ok_or("the surface does not fit this adapter")?;
        let caps = surface.get_capabilities(&adapter);
        config.format = caps
            .formats
            .iter()
            .copied()
            .find(|f| f.is_srgb())
            .unwrap_or(config.format);
        surface.configure(&ctx.device, &config);
        let depth = depth_view(&ctx.device, config.width, config.height);
        // cellmarch: a field, its active cells, a renderer and its pipeline for this pass.
        let spline = fit_scene(Scene::HoleySphere, 48, &NoProgress)?;
        let active = spline.active_cells(ActiveSearch::Exact, &NoProgress);
        let settings = RenderSettings {
            depth: DepthMode::Hit,
            // A host's pass takes the rasterized cells (the traversal draws into its own targets).
            gpu_path: GpuPath::Raster,
            ..RenderSettings::default()
        };
        let (view, projection) = view_and_projection(config.width, config.height);
        let camera = Camera::from_matrices(view, projection, config.width, config.height)?;
        let renderer = GpuRenderer::new(&ctx, &spline, &active, settings, &camera)?;
        let on_screen = renderer.host_drawing(HostTarget::new(config.format))?;
        let mesh = MeshBox::new(&ctx.device, config.format, DEPTH_FORMAT);
        Ok(Self {
            window,
            surface,
            config,
            depth,
            ctx,
            mesh,
            renderer,
            on_screen,
            frame: 0,
        })
    }

    fn resize(&mut self, width: u32, height: u32) {
        if width == 0 || height == 0 {
            return;
        }
        self.config.width = width;
        self.config.height = height;
        self.surface.configure(&self.ctx.device, &self.config);
        self.depth = depth_view(&self.ctx.device, width, height);
    }

    fn draw(&mut self) -> Result<(), Error> {
        let frame = match self.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(f) | wgpu::CurrentSurfaceTexture::Suboptimal(f) => f,
            wgpu::CurrentSurfaceTexture::Outdated => {
                self.surface.configure(&self.ctx.device, &self.config);
                return Ok(());
            }
            wgpu::CurrentSurfaceTexture::Timeout | wgpu::CurrentSurfaceTexture::Occluded => return Ok(()),
            other => return Err(format!("no surface texture: {other:?}").into()),
        };
        let color = frame.texture.create_view(&Default::default());
        let target = Target {
            drawing: &self.on_screen,
            mesh: &self.mesh,
            color: &color,
            depth: &self.depth,
            size: (self.config.width, self.config.height),
        };
        let commands = record(&self.ctx, &mut self.renderer, self.frame, &target)?;
        self.ctx.queue.submit([commands]);
        self.window.pre_present_notify();
        self.ctx.queue.present(frame);
        self.frame += 1;
        Ok(())
    }

    /// The current frame drawn offscreen, written to `path`; fails unless both
    /// the mesh and the surface show.
    fn save(&mut self, path: &std::path::Path) -> Result<(), Error> {
        let (w, h) = (SIZE, SIZE);
        let target = Offscreen::new(&self.ctx.device, w, h);
        let drawing = self.renderer.host_drawing(HostTarget::new(OFFSCREEN_FORMAT))?;
        let mesh = MeshBox::new(&self.ctx.device, OFFSCREEN_FORMAT, DEPTH_FORMAT);
        let color = target.color.create_view(&Default::default());
        let depth = target.depth.create_view(&Default::default());
        let into = Target {
            drawing: &drawing,
            mesh: &mesh,
            color: &color,
            depth: &depth,
            size: (w, h),
        };
        let commands = record(&self.ctx, &mut self.renderer, self.frame, &into)?;
        self.ctx.queue.submit([commands]);
        let pixels = target.read(&self.ctx.device, &self.ctx.queue);
        let bluish = pixels
            .iter()
            .filter(|p| p[2] > 100 && p[2] > p[0].saturating_add(40))
            .count();
        let orange = pixels
            .iter()
            .filter(|p| p[0] > 100 && p[0] > p[2].saturating_add(40))
            .count();
        let image = image::RgbaImage::from_raw(w, h, pixels.concat()).ok_or("a whole image")?;
        image.save(path)?;
        println!(
            "wrote {} after {} frames: {bluish} pixels of the host's bar, {orange} of cellmarch's surface",
            path.display(),
            self.frame
        );
        if bluish < 500 || orange < 5000 {
            return Err("the frame does not show both the bar and the surface".into());
        }
        Ok(())
    }
}

/// What one frame is drawn into, with the pipelines for its formats.
struct Target<'a> {
    drawing: &'a HostDrawing,
    mesh: &'a MeshBox,
    color: &'a wgpu::TextureView,
    depth: &'a wgpu::TextureView,
    size: (u32, u32),
}

/// Updates the host's and cellmarch's uniforms for frame `n`, then records
/// the mesh and the cells into one pass over the target.
fn record(
    ctx: &GpuContext,
    renderer: &mut GpuRenderer,
    n: u32,
    target: &Target<'_>,
) -> Result<wgpu::CommandBuffer, Error> {
    let (width, height) = target.size;
    let (view, projection) = view_and_projection(width, height);
    target.mesh.update(&ctx.queue, (projection * view).as_mat4(), &bar(n));
    // cellmarch: the host's camera, then the draw into the host's pass.
    renderer.prepare(&Camera::from_matrices(view, projection, width, height)?)?;
    let mut encoder = ctx.device.create_command_encoder(&Default::default());
    {
        let mut pass = support::begin_pass(&mut encoder, target.color, target.depth, BACKGROUND);
        target.mesh.draw(&mut pass);
        renderer.draw_into(target.drawing, &mut pass);
    }
    Ok(encoder.finish())
}

fn depth_view(device: &wgpu::Device, width: u32, height: u32) -> wgpu::TextureView {
    let usage = wgpu::TextureUsages::RENDER_ATTACHMENT;
    support::attachment_texture(device, width, height, DEPTH_FORMAT, usage, "window depth")
        .create_view(&Default::default())
}

struct App {
    options: Options,
    host: Option<Host>,
    failure: Option<Error>,
}

impl App {
    fn fail(&mut self, event_loop: &ActiveEventLoop, e: Error) {
        self.failure = Some(e);
        event_loop.exit();
    }
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.host.is_some() {
            return;
        }
        let attributes = Window::default_attributes()
            .with_title("cellmarch embedded in a host's wgpu frame")
            .with_inner_size(winit::dpi::PhysicalSize::new(SIZE, SIZE));
        let made = event_loop
            .create_window(attributes)
            .map_err(Error::from)
            .and_then(|w| Host::new(Arc::new(w)));
        match made {
            Ok(host) => {
                host.window.request_redraw();
                self.host = Some(host);
            }
            Err(e) => self.fail(event_loop, e),
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _: WindowId, event: WindowEvent) {
        let Some(host) = self.host.as_mut() else { return };
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::Resized(size) => host.resize(size.width, size.height),
            WindowEvent::RedrawRequested => {
                if let Err(e) = host.draw() {
                    return self.fail(event_loop, e);
                }
                if self.options.frames.is_some_and(|n| host.frame >= n) {
                    if let Some(out) = self.options.out.clone()
                        && let Err(e) = host.save(&out)
                    {
                        return self.fail(event_loop, e);
                    }
                    event_loop.exit();
                } else {
                    host.window.request_redraw();
                }
            }
            _ => {}
        }
    }
}

fn main() -> std::process::ExitCode {
    match run() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("embed: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}

fn run() -> Result<(), Error> {
    let options = options()?;
    let event_loop = EventLoop::new()?;
    let mut app = App {
        options,
        host: None,
        failure: None,
    };
    event_loop.run_app(&mut app)?;
    match app.failure {
        Some(e) => Err(e),
        None => Ok(()),
    }
}
