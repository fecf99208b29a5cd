//! The side panel: the parts' sections (scene, method and parameters, look,
//! figures) and the actions.

use std::path::{Path, PathBuf};

use egui::Ui;

use super::app::Viewer;
use super::labels::method_label;
use crate::cli::{GpuPathArg, LayoutArg, MethodArg, OrderArg, PrecisionArg, RenderArgs, RendererArg};
use crate::command_line::{render_words, shell_line};

/// The whole panel; a change of the settings on screen marks the view for drawing.
pub fn panel(ui: &mut Ui, v: &mut Viewer) {
    let before = v.args.clone();
    egui::ScrollArea::vertical().show(ui, |ui| {
        v.scene.ui(ui, v.error.as_deref(), &mut v.args);
        ui.separator();
        let on_cpu = v.on_cpu();
        method_section(ui, &mut v.args, on_cpu);
        ui.separator();
        let on_cpu = v.on_cpu();
        v.look.ui(ui, &mut v.args, on_cpu);
        ui.separator();
        let clip_view = v.clip_view();
        v.clipping.ui(ui, &mut v.args, clip_view.as_ref());
        ui.separator();
        v.renderer.figures_ui(ui, &v.args, v.scene.current());
        ui.separator();
        actions_section(ui, v);
    });
    if v.args != before {
        v.dirty = true;
    }
}

/// The method, the renderer and their parameters, editing `a`; `on_cpu` where
/// the CPU draws (which leaves out the GPU's layout and draw order).
fn method_section(ui: &mut Ui, a: &mut RenderArgs, on_cpu: bool) {
    ui.heading("Method");
    ui.horizontal(|ui| {
        for m in [MethodArg::Conventional, MethodArg::Proposed, MethodArg::Exact] {
            ui.radio_value(&mut a.method, m, method_label(m));
        }
    });
    a.fold_cpu_flag();
    ui.horizontal(|ui| {
        ui.label("renderer");
        ui.radio_value(&mut a.renderer, RendererArg::Auto, "auto");
        ui.radio_value(&mut a.renderer, RendererArg::Gpu, "GPU");
        ui.radio_value(&mut a.renderer, RendererArg::Cpu, "CPU");
    })
    .response
    .on_hover_text(
        "auto: the GPU on a hardware adapter, the CPU on a software rasterizer. \
         CPU: the sparse traversal on all cores (conventional: the march of the whole domain)",
    );
    // The GPU path, the layout and the draw order are the GPU's (the CPU traverses cells).
    let traverses = crate::render::settings(a).traverses();
    if a.method == MethodArg::Proposed && !on_cpu && !traverses {
        ui.horizontal(|ui| {
            ui.label("layout");
            ui.radio_value(&mut a.layout, LayoutArg::Compact, "compact");
            ui.radio_value(&mut a.layout, LayoutArg::Paper, "paper");
        });
    }
    if a.method != MethodArg::Conventional && a.layout == LayoutArg::Compact && !on_cpu {
        gpu_path_rows(ui, a);
    }
    if a.method == MethodArg::Exact {
        ui.add(
            egui::Slider::new(&mut a.tolerance, 1e-7..=0.5)
                .logarithmic(true)
                .text("tolerance (cells)"),
        );
    } else {
        ui.add(
            egui::Slider::new(&mut a.steps, 10..=20000)
                .logarithmic(true)
                .text("M (steps)"),
        );
        ui.add(egui::Slider::new(&mut a.bisection, 0..=30).text("bisection"));
    }
    if a.method != MethodArg::Conventional && !on_cpu && !traverses {
        ui.horizontal(|ui| {
            ui.label("draw order");
            ui.radio_value(&mut a.order, OrderArg::FrontToBack, "front to back");
            ui.radio_value(&mut a.order, OrderArg::Index, "index");
        });
    }
}

/// The GPU path (traversal or raster) and the traversal's coefficient precision.
fn gpu_path_rows(ui: &mut Ui, a: &mut RenderArgs) {
    ui.horizontal(|ui| {
        ui.label("GPU path");
        ui.radio_value(&mut a.gpu_path, GpuPathArg::Traversal, "traversal");
        ui.radio_value(&mut a.gpu_path, GpuPathArg::Raster, "raster");
    })
    .response
    .on_hover_text(
        "traversal: a compute pass walks each pixel's ray through the sparse cells (a frame costs its pixels). \
         raster: every active cell is drawn (a frame costs its cells)",
    );
    if a.gpu_path == GpuPathArg::Traversal {
        ui.horizontal(|ui| {
            ui.label("coefficients");
            ui.radio_value(&mut a.precision, PrecisionArg::F32, "f32");
            ui.radio_value(&mut a.precision, PrecisionArg::F16, "f16");
        });
    }
}

fn actions_section(ui: &mut Ui, v: &mut Viewer) {
    ui.horizontal_wrapped(|ui| {
        if ui.button("Save screenshot (PNG)").clicked() {
            let path = free_name(&v.save_dir, "cellmarch-view", "png");
            v.status = Some(match v.read_frame().and_then(|f| f.write_png(&path)) {
                Ok(()) => format!("wrote {}", path.display()),
                Err(e) => format!("screenshot: {e}"),
            });
        }
        if ui.button("Save depth (EXR)").clicked() {
            let path = free_name(&v.save_dir, "cellmarch-depth", "exr");
            v.status = Some(match v.read_frame().and_then(|f| f.write_depth_exr(&path)) {
                Ok(()) => format!("wrote {}", path.display()),
                Err(e) => format!("depth: {e}"),
            });
        }
        if ui.button("Reset camera").clicked() {
            v.reset_camera();
        }
        if ui.button("Copy command line").clicked() {
            let line = command_line(v);
            ui.ctx().copy_text(line.clone());
            v.status = Some(format!("copied: {line}"));
        }
        if ui.button("Help").clicked() {
            v.help_open = true;
        }
    });
    if let Some(status) = &v.status {
        ui.label(status);
    }
}

/// The `cellmarch render` command line of the view on screen.
pub fn command_line(v: &Viewer) -> String {
    let mut args = v.args.clone();
    // Spell out the camera, so that the command does not depend on the defaults' framing.
    if let Some(c) = v.camera() {
        args.eye = Some(c.eye.to_array());
        args.target = Some(c.target.to_array());
    }
    shell_line(&render_words(&args, Path::new("view.png")))
}

/// `stem.ext` in `dir`, or `stem-2.ext` and so on where that exists.
fn free_name(dir: &Path, stem: &str, ext: &str) -> PathBuf {
    (1..)
        .map(|n| match n {
            1 => dir.join(format!("{stem}.{ext}")),
            n => dir.join(format!("{stem}-{n}.{ext}")),
        })
        .find(|p| !p.exists())
        .expect("some name is free")
}

/// The help window: the camera's mouse and keys.
pub fn help_window(ctx: &egui::Context, open: &mut bool) {
    egui::Window::new("Camera").open(open).show(ctx, |ui| {
        egui::Grid::new("keys").num_columns(2).show(ui, |ui| {
            for (what, how) in HELP {
                ui.label(*what);
                ui.label(*how);
                ui.end_row();
            }
        });
    });
}

/// The viewport's controls, as the help window lists them.
pub const HELP: &[(&str, &str)] = &[
    ("orbit", "left drag, or the arrow keys"),
    ("pan", "right or middle drag, or Shift + arrow keys"),
    ("zoom", "mouse wheel, or + and -"),
    ("focus", "double-click a surface point"),
    ("reset camera", "R"),
    ("this help", "H or F1"),
];
