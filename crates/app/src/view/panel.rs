//! The side panel: scene, method and parameters, look, figures, actions.

use std::path::{Path, PathBuf};

use egui::Ui;

use super::app::{Viewer, direction_of, method_label};
use crate::cli::{ColorByArg, LayoutArg, MethodArg, OrderArg, RendererArg, SearchKind};
use crate::command_line::{render_words, shell_line};

/// Grid resolutions offered.
pub const RESOLUTIONS: [u32; 6] = [32, 64, 128, 256, 512, 1024];

/// The whole panel.
pub fn panel(ui: &mut Ui, v: &mut Viewer) {
    egui::ScrollArea::vertical().show(ui, |ui| {
        scene_section(ui, v);
        ui.separator();
        method_section(ui, v);
        ui.separator();
        look_section(ui, v);
        ui.separator();
        figures_section(ui, v);
        ui.separator();
        actions_section(ui, v);
    });
}

fn scene_section(ui: &mut Ui, v: &mut Viewer) {
    ui.heading("Scene");
    let shown = v.wanted.input.scene.clone().unwrap_or_else(|| "file".into());
    egui::ComboBox::from_label("built-in scene")
        .selected_text(shown)
        .show_ui(ui, |ui| {
            for scene in cellmarch_field::Scene::ALL {
                let name = scene.name();
                if ui
                    .selectable_label(v.wanted.input.scene.as_deref() == Some(name), name)
                    .clicked()
                {
                    v.wanted.input.scene = Some(name.into());
                    v.wanted.input.path = None;
                }
            }
        });
    ui.horizontal(|ui| {
        ui.add(egui::TextEdit::singleline(&mut v.path_text).hint_text(".npy, .cmf, .obj or .ply"));
        if ui.button("Load").clicked() {
            let path = PathBuf::from(v.path_text.trim());
            load_file(v, path);
        }
    });
    egui::ComboBox::from_label("grid resolution")
        .selected_text(v.wanted.input.res.to_string())
        .show_ui(ui, |ui| {
            for res in RESOLUTIONS {
                ui.selectable_value(&mut v.wanted.input.res, res, res.to_string());
            }
        });
    ui.horizontal(|ui| {
        ui.label("active cells");
        ui.radio_value(&mut v.wanted.active, SearchKind::Exact, "exact search");
        ui.radio_value(&mut v.wanted.active, SearchKind::Sampled, "sampled search");
    });
    if v.wanted.active == SearchKind::Sampled {
        ui.add(egui::Slider::new(&mut v.wanted.samples, 2..=16).text("samples per cell axis"));
    }
    isovalue_row(ui, v);
    if let Some(progress) = v.loader.progress() {
        ui.ctx().request_repaint_after(std::time::Duration::from_millis(100));
        let (phase, done) = progress.state();
        ui.add(egui::ProgressBar::new(done).text(phase).show_percentage());
    }
    if let Some(e) = &v.error {
        ui.colored_label(ui.visuals().error_fg_color, e);
    }
}

/// The isovalue slider over the field's coefficient range, its histogram behind it.
fn isovalue_row(ui: &mut Ui, v: &mut Viewer) {
    let Some(histogram) = v.scene.as_ref().map(|s| std::sync::Arc::clone(&s.histogram)) else {
        return;
    };
    let (lo, hi) = histogram.range;
    let (rect, _) = ui.allocate_exact_size(egui::vec2(ui.available_width().min(300.0), 32.0), egui::Sense::hover());
    let most = histogram.counts.iter().copied().max().unwrap_or(1).max(1) as f32;
    let bar = rect.width() / histogram.counts.len() as f32;
    let painter = ui.painter_at(rect);
    for (n, &count) in histogram.counts.iter().enumerate() {
        // Square root of the counts, so that sparse bins still show.
        let height = rect.height() * (count as f32 / most).sqrt();
        let x = rect.min.x + n as f32 * bar;
        let r = egui::Rect::from_min_max(
            egui::pos2(x, rect.max.y - height),
            egui::pos2(x + bar * 0.9, rect.max.y),
        );
        painter.rect_filled(r, 0.0, ui.visuals().widgets.inactive.bg_fill);
    }
    if hi > lo {
        let at = rect.min.x + ((v.wanted.input.iso - lo) / (hi - lo)).clamp(0.0, 1.0) as f32 * rect.width();
        painter.vline(at, rect.y_range(), ui.visuals().selection.stroke);
    }
    let mut iso = v.wanted.input.iso;
    let range = lo.min(iso)..=hi.max(iso);
    ui.add_enabled(hi > lo, egui::Slider::new(&mut iso, range).text("isovalue"));
    if iso != v.wanted.input.iso {
        v.wanted.input.iso = iso;
    }
}

/// Asks for `path` as the scene (the drag-and-drop and the path field).
pub fn load_file(v: &mut Viewer, path: PathBuf) {
    v.path_text = path.display().to_string();
    v.wanted.input.path = Some(path);
    v.wanted.input.scene = None;
}

fn method_section(ui: &mut Ui, v: &mut Viewer) {
    ui.heading("Method");
    let before = v.args.clone();
    let on_cpu = v.on_cpu();
    let a = &mut v.args;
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
    // The layout and the draw order are the GPU's (the CPU traverses cells).
    if a.method == MethodArg::Proposed && !on_cpu {
        ui.horizontal(|ui| {
            ui.label("layout");
            ui.radio_value(&mut a.layout, LayoutArg::Compact, "compact");
            ui.radio_value(&mut a.layout, LayoutArg::Paper, "paper");
        });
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
    if a.method != MethodArg::Conventional && !on_cpu {
        ui.horizontal(|ui| {
            ui.label("draw order");
            ui.radio_value(&mut a.order, OrderArg::FrontToBack, "front to back");
            ui.radio_value(&mut a.order, OrderArg::Index, "index");
        });
    }
    if v.args != before {
        v.dirty = true;
    }
}

fn look_section(ui: &mut Ui, v: &mut Viewer) {
    ui.heading("Look");
    let before = v.args.clone();
    let mut by_hand = v.args.light.is_some();
    ui.checkbox(&mut by_hand, "light set by hand (else over the right shoulder)");
    if by_hand {
        let (mut az, mut el) = v.light_angles;
        ui.add(egui::Slider::new(&mut az, -180.0..=180.0).text("light azimuth °"));
        ui.add(egui::Slider::new(&mut el, -90.0..=90.0).text("light elevation °"));
        if v.args.light.is_none() || (az, el) != v.light_angles {
            v.light_angles = (az, el);
            v.args.light = Some(direction_of(az, el));
        }
    } else {
        v.args.light = None;
    }
    color_row(ui, &mut v.args.color, "surface (linear RGB)");
    color_row(ui, &mut v.args.background, "background (linear RGB)");
    ui.checkbox(&mut v.args.outlines, "outline the active cells");
    ui.horizontal(|ui| {
        ui.label("colour by");
        ui.radio_value(&mut v.args.color_by, ColorByArg::Surface, "surface");
        ui.radio_value(&mut v.args.color_by, ColorByArg::Work, "work (steps)");
    });
    if v.on_cpu() && (v.args.outlines || v.args.color_by == ColorByArg::Work) {
        ui.small("outlines and work colours are drawn on the GPU only");
    }
    if v.args != before {
        v.dirty = true;
    }
}

fn rgb32(c: &[f64; 3]) -> [f32; 3] {
    c.map(|x| x as f32)
}

fn color_row(ui: &mut Ui, color: &mut [f64; 3], label: &str) {
    ui.horizontal(|ui| {
        let mut c = rgb32(color);
        // egui edits linear RGB here; the values are kept as f64 so that the
        // command line repeats them exactly.
        if ui.color_edit_button_rgb(&mut c).changed() {
            *color = c.map(f64::from);
        }
        ui.label(label);
    });
}

fn figures_section(ui: &mut Ui, v: &mut Viewer) {
    ui.heading("Figures");
    let f = &v.figures;
    egui::Grid::new("figures")
        .num_columns(2)
        .min_col_width(96.0)
        .striped(true)
        .show(ui, |ui| {
            if let Some(source) = f.source {
                let from = match source {
                    cellmarch_render::TimingSource::GpuTimestamps => "GPU timestamps",
                    cellmarch_render::TimingSource::WallClock => "wall clock",
                };
                row(ui, "frame time", format!("{:.2} ms ({from})", f.ms));
                row(ui, "FPS", format!("{:.1}", 1000.0 / f.ms.max(1e-6)));
                row(ui, "image", format!("{} x {}", f.size.0, f.size.1));
            }
            if let Some(scene) = &v.scene {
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
            }
            if !f.buffers.is_empty() {
                let on = if v.on_cpu() { "host bytes" } else { "device bytes" };
                row(ui, on, bytes(f.buffers.iter().map(|b| b.bytes).sum()));
            }
            row(ui, "adapter", v.adapter());
            ui.label("drawn on");
            let reason = v.cpu_reason();
            let shown = ui.label(reason.as_ref().map_or("the GPU", |r| r.short()));
            if let Some(r) = reason {
                shown.on_hover_text(r.to_string());
            }
            ui.end_row();
        });
    for b in &f.buffers {
        ui.small(format!("{}: {}", bytes(b.bytes), b.name));
    }
    if let Some(message) = &v.does_not_fit {
        ui.colored_label(ui.visuals().warn_fg_color, message);
    }
}

fn row(ui: &mut Ui, name: &str, value: String) {
    ui.label(name);
    ui.label(value);
    ui.end_row();
}

/// Bytes in the unit that keeps 3 to 4 digits.
pub fn bytes(n: u64) -> String {
    match n {
        n if n >= 1 << 30 => format!("{:.2} GiB", n as f64 / f64::from(1u32 << 30)),
        n if n >= 1 << 20 => format!("{:.2} MiB", n as f64 / f64::from(1u32 << 20)),
        n if n >= 1 << 10 => format!("{:.1} KiB", n as f64 / 1024.0),
        n => format!("{n} B"),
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
