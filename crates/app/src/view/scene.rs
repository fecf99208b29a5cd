//! The scene part of the viewer: the scene the panel asks for, the one on
//! screen, the background job between them, and the panel's scene section.

use std::path::PathBuf;
use std::sync::Arc;

use egui::Ui;

use super::levels::levels_rows;
use super::loader::{Loader, Scene, SceneRequest};
use crate::cli::{RenderArgs, SearchKind};

/// How often the panel redraws its progress bar while a job runs: often enough
/// to read, seldom enough to leave the cores to the job.
const LOADING_REPAINT: std::time::Duration = std::time::Duration::from_millis(500);

/// Grid resolutions offered.
pub const RESOLUTIONS: [u32; 6] = [32, 64, 128, 256, 512, 1024];

/// What a finished job brought.
pub enum Loaded {
    /// A new scene is on screen, made from `request`; `new_domain` where its
    /// domain differs from the last scene's.
    Scene {
        /// What it was made from.
        request: SceneRequest,
        /// Its domain differs from the scene it replaced.
        new_domain: bool,
    },
    /// The job failed: the panel went back to the scene on screen.
    Failed(String),
}

/// The scene asked for, the scene on screen, and the loader between them.
pub struct SceneState {
    /// The scene the panel asks for (applied once loaded).
    pub wanted: SceneRequest,
    /// The scene on screen.
    current: Option<Scene>,
    /// Background fitting.
    pub loader: Loader,
    /// The path field of the panel.
    pub path_text: String,
}

impl SceneState {
    /// Starts loading `wanted` at once; `repaint` wakes the UI as the job advances.
    pub fn new(wanted: SceneRequest, repaint: impl Fn() + Send + Sync + 'static) -> Self {
        let mut loader = Loader::new(repaint);
        loader.start(wanted.clone(), None);
        let path_text = wanted
            .input
            .path
            .as_ref()
            .map(|p| p.display().to_string())
            .unwrap_or_default();
        Self {
            wanted,
            current: None,
            loader,
            path_text,
        }
    }

    /// The scene on screen.
    pub fn current(&self) -> Option<&Scene> {
        self.current.as_ref()
    }

    /// Whether a job is in flight.
    pub fn is_loading(&self) -> bool {
        self.loader.pending().is_some()
    }

    /// Asks for `path` as the scene (the drag-and-drop and the path field).
    pub fn load_file(&mut self, path: PathBuf) {
        self.path_text = path.display().to_string();
        self.wanted.input.path = Some(path);
        self.wanted.input.scene = None;
    }

    /// Takes a finished job, then starts one where the panel asks for another
    /// scene. On a failure the panel goes back to `on_screen`, the request of
    /// the settings on screen.
    pub fn update(&mut self, on_screen: SceneRequest) -> Option<Loaded> {
        let loaded = self.loader.poll().map(|(request, outcome)| match outcome {
            Ok(scene) => {
                let bounds = |g: &cellmarch_field::Grid| (g.min, g.max());
                let new_domain = self
                    .current
                    .as_ref()
                    .is_some_and(|s| bounds(s.spline.grid()) != bounds(scene.spline.grid()));
                self.current = Some(scene);
                Loaded::Scene { request, new_domain }
            }
            Err(e) => {
                self.wanted = on_screen;
                Loaded::Failed(e)
            }
        });
        let shown = self.current.as_ref().map(|s| &s.request);
        if Some(&self.wanted) != shown && Some(&self.wanted) != self.loader.pending() {
            self.loader.start(self.wanted.clone(), self.current.as_ref());
        }
        loaded
    }

    /// The panel's scene section: built-in scene or file, resolution, search,
    /// isovalue and further levels (their colours and opacities in `look`),
    /// the job's progress and `error`.
    pub fn ui(&mut self, ui: &mut Ui, error: Option<&str>, look: &mut RenderArgs) {
        ui.heading("Scene");
        self.source_rows(ui);
        egui::ComboBox::from_label("grid resolution")
            .selected_text(self.wanted.input.res.to_string())
            .show_ui(ui, |ui| {
                for res in RESOLUTIONS {
                    ui.selectable_value(&mut self.wanted.input.res, res, res.to_string());
                }
            });
        ui.horizontal(|ui| {
            ui.label("active cells");
            ui.radio_value(&mut self.wanted.active, SearchKind::Exact, "exact search");
            ui.radio_value(&mut self.wanted.active, SearchKind::Sampled, "sampled search");
        });
        if self.wanted.active == SearchKind::Sampled {
            ui.add(egui::Slider::new(&mut self.wanted.samples, 2..=16).text("samples per cell axis"));
        }
        self.isovalue_row(ui, look);
        if let Some(progress) = self.loader.progress() {
            ui.ctx().request_repaint_after(LOADING_REPAINT);
            let (phase, done) = progress.state();
            ui.add(egui::ProgressBar::new(done).text(phase).show_percentage());
        }
        if let Some(e) = error {
            ui.colored_label(ui.visuals().error_fg_color, e);
        }
    }

    /// The built-in scene's list, and the path field with its button.
    fn source_rows(&mut self, ui: &mut Ui) {
        let shown = self.wanted.input.scene.clone().unwrap_or_else(|| "file".into());
        egui::ComboBox::from_label("built-in scene")
            .selected_text(shown)
            .show_ui(ui, |ui| {
                for scene in cellmarch_field::Scene::ALL {
                    let name = scene.name();
                    if ui
                        .selectable_label(self.wanted.input.scene.as_deref() == Some(name), name)
                        .clicked()
                    {
                        self.wanted.input.scene = Some(name.into());
                        self.wanted.input.path = None;
                    }
                }
            });
        ui.horizontal(|ui| {
            ui.add(
                egui::TextEdit::singleline(&mut self.path_text)
                    .hint_text(".npy, .nii(.gz), .nrrd, .vdb, .cmf, .obj, .ply"),
            );
            if ui.button("Load").clicked() {
                let path = PathBuf::from(self.path_text.trim());
                self.load_file(path);
            }
        });
    }

    /// The isovalue slider over the field's coefficient range, its histogram
    /// behind it with a mark at each level, and the further levels' rows.
    fn isovalue_row(&mut self, ui: &mut Ui, look: &mut RenderArgs) {
        let Some((histogram, drawn)) = self.current.as_ref().map(|s| (Arc::clone(&s.histogram), s.level)) else {
            return;
        };
        let wanted = self.wanted.input.iso.first().copied().unwrap_or(drawn);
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
            let further = self.wanted.input.iso.iter().skip(1).copied();
            for level in std::iter::once(wanted).chain(further) {
                let at = rect.min.x + ((level - lo) / (hi - lo)).clamp(0.0, 1.0) as f32 * rect.width();
                painter.vline(at, rect.y_range(), ui.visuals().selection.stroke);
            }
        }
        let mut iso = wanted;
        let range = lo.min(iso)..=hi.max(iso);
        ui.add_enabled(hi > lo, egui::Slider::new(&mut iso, range).text("isovalue"));
        let mut isos = self.wanted.input.iso.clone();
        if isos.is_empty() {
            isos.push(iso);
        }
        isos[0] = iso;
        levels_rows(ui, &mut isos, look, (lo, hi));
        // The isovalue asked for stays unset while it is the default, alone.
        if isos.len() > 1 || iso != wanted || !self.wanted.input.iso.is_empty() {
            self.wanted.input.iso = isos;
        }
    }
}
