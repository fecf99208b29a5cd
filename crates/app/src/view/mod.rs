//! `cellmarch view`: eframe with the wgpu renderer, one wgpu device shared by
//! egui and cellmarch's renderer; a side panel edits the settings of
//! `cellmarch render` and the viewport shows them live.

mod app;
mod clipping;
mod cpu;
mod labels;
mod levels;
mod loader;
mod look;
mod orbit;
mod panel;
mod renderer;
mod scene;
#[cfg(test)]
mod tests;
mod viewport;

use std::path::Path;
use std::sync::{Arc, OnceLock};

use anyhow::{Context, Result};
use cellmarch_render::GpuContext;

pub use app::Viewer;
use scene::SceneState;

use crate::cli::ViewArgs;

/// Opens the viewer and runs until its window closes.
pub fn run(mut args: ViewArgs) -> Result<()> {
    args.render.fold_cpu_flag();
    args.render.clip()?;
    args.render.levels(0.0)?;
    let (w, h) = args.window;
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("cellmarch")
            .with_inner_size([w as f32, h as f32])
            .with_drag_and_drop(true),
        renderer: eframe::Renderer::Wgpu,
        wgpu_options: wgpu_configuration(),
        ..Default::default()
    };
    let screenshot = args.screenshot.clone();
    let failure = Arc::new(std::sync::Mutex::new(None));
    let failed = Arc::clone(&failure);
    // The first scene loads while the window and its device are made; it
    // wakes the window once there is one.
    let render = app::with_default_scene(args.render);
    let window: Arc<OnceLock<egui::Context>> = Arc::default();
    let wake = Arc::clone(&window);
    let scene = SceneState::new(app::request_of(&render), move || {
        if let Some(ctx) = wake.get() {
            ctx.request_repaint();
        }
    });
    eframe::run_native(
        "cellmarch",
        options,
        Box::new(move |cc| {
            let _ = window.set(cc.egui_ctx.clone());
            let mut viewer = Viewer::with_scene(render, scene, cc.wgpu_render_state.clone(), &cc.egui_ctx);
            viewer.screenshot.path = screenshot;
            viewer.screenshot.failure = failed;
            Ok(Box::new(viewer))
        }),
    )
    .map_err(|e| anyhow::anyhow!("the viewer's window: {e}"))
    .context("cellmarch view needs a display (X11 or Wayland) and a Vulkan or GL driver")?;
    match failure.lock().unwrap_or_else(|e| e.into_inner()).take() {
        Some(e) => anyhow::bail!("--screenshot: {e}"),
        None => Ok(()),
    }
}

/// eframe's wgpu set-up: the adapter the command line would pick, and a device
/// with the limits cellmarch asks for.
pub fn wgpu_configuration() -> egui_wgpu::WgpuConfiguration {
    egui_wgpu::WgpuConfiguration {
        wgpu_setup: wgpu_setup(),
        ..Default::default()
    }
}

/// The set-up of [`wgpu_configuration`] (also for the UI tests' harness).
pub fn wgpu_setup() -> egui_wgpu::WgpuSetup {
    let mut setup = egui_wgpu::WgpuSetupCreateNew::without_display_handle();
    // The window paints on any adapter; where it cannot run the passes, the
    // viewer draws its frames on the CPU.
    setup.native_adapter_selector = Some(Arc::new(|adapters, _surface| {
        cellmarch_render::choose_display_adapter(adapters).map_err(|e| e.to_string())
    }));
    setup.device_descriptor = Arc::new(|adapter| {
        let mut descriptor = GpuContext::device_descriptor(adapter);
        // egui sizes its surface up to 8192 pixels a side.
        let limits = &mut descriptor.required_limits;
        limits.max_texture_dimension_2d = limits
            .max_texture_dimension_2d
            .max(8192)
            .min(adapter.limits().max_texture_dimension_2d);
        descriptor
    });
    egui_wgpu::WgpuSetup::CreateNew(setup)
}

impl eframe::App for Viewer {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let ctx = ui.ctx().clone();
        self.update_scene();
        if let Some(path) = ctx.input(|i| i.raw.dropped_files.first().map(|f| f.path().to_path_buf())) {
            self.scene.load_file(path);
            self.update_scene();
        }
        egui::Panel::left("settings")
            .resizable(true)
            .default_size(320.0)
            .show(ui, |ui| {
                panel::panel(ui, self);
            });
        egui::CentralPanel::default()
            .frame(egui::Frame::NONE)
            .show(ui, |ui| viewport::viewport(ui, self));
        panel::help_window(&ctx, &mut self.help_open);
        // What the panel asked for starts loading in this frame.
        self.update_scene();
        self.take_screenshot(&ctx);
    }
}

impl Viewer {
    /// `--screenshot`: once the first frame is shown, asks for the window's
    /// pixels; the callback saves them and closes the window.
    fn take_screenshot(&mut self, ctx: &egui::Context) {
        let Some(path) = self.screenshot.path.clone() else {
            return;
        };
        // Once a frame was drawn (or found not to fit) and nothing is loading
        // or being drawn on the CPU.
        // A viewport without pixels (a window narrower than the panel) draws no
        // frame: the screenshot shows the window as it is instead of waiting.
        let waiting_for_frame = self.dirty && !self.viewport_empty;
        if self.screenshot.asked || self.current_scene().is_none() || waiting_for_frame || !self.is_idle() {
            // The loader and the CPU worker wake the UI when they finish; this
            // only covers a wake-up missed. A repaint at once, every frame, kept
            // the window drawing (on lavapipe, on the CPU) beside the job.
            ctx.request_repaint_after(std::time::Duration::from_secs(1));
            return;
        }
        self.screenshot.asked = true;
        let what = match self.viewport_empty {
            true => "the window on screen without room for a frame",
            false => "first frame on screen",
        };
        log::info!(
            "{what}: {:.2} s after the start",
            crate::progress::process_start().elapsed().as_secs_f64()
        );
        let (done_ctx, failure) = (ctx.clone(), Arc::clone(&self.screenshot.failure));
        let callback = egui::ScreenshotCallback::new(move |image| {
            if let Err(e) = save_color_image(&image, &path) {
                *failure.lock().unwrap_or_else(|e| e.into_inner()) = Some(format!("{e:#}"));
            }
            done_ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            done_ctx.request_repaint();
        });
        ctx.send_viewport_cmd(egui::ViewportCommand::Screenshot(callback));
        ctx.request_repaint();
    }
}

/// Writes an egui image as a PNG, atomically.
pub fn save_color_image(image: &egui::ColorImage, path: &Path) -> Result<()> {
    let [w, h] = image.size;
    let rgba: Vec<u8> = image.pixels.iter().flat_map(|p| p.to_array()).collect();
    cellmarch_field::io::write_atomically(path, |out| {
        use image::ImageEncoder as _;
        image::codecs::png::PngEncoder::new(out)
            .write_image(&rgba, w as u32, h as u32, image::ExtendedColorType::Rgba8)
            .map_err(std::io::Error::other)
    })
    .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}
