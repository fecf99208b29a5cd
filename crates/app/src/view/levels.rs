//! The panel's list of further levels, under the isovalue slider: each with
//! its isovalue over the histogram's range, colour and opacity, composited
//! front to back with the first (`--iso c1,c2,...`, `--colors`, `--opacity`).

use egui::Ui;

use cellmarch_render::MAX_LEVELS;

use super::look::color_row;
use crate::cli::{Colors, Opacities, RenderArgs};

/// The rows of the levels after the first, editing the isovalues asked
/// (`isos`, the first one the isovalue slider's) and `look`'s colours and
/// opacities; `range` is the field's coefficient range.
pub fn levels_rows(ui: &mut Ui, isos: &mut Vec<f64>, look: &mut RenderArgs, range: (f64, f64)) {
    let count = isos.len().max(1);
    let (mut colors, mut opacities): (Vec<[f64; 3]>, Vec<f64>) =
        super::renderer::level_looks(look, count).into_iter().unzip();
    let mut remove = None;
    if isos.len() > 1 {
        level_look_rows(ui, 0, &mut colors[0], &mut opacities[0]);
    }
    for k in 1..isos.len() {
        ui.push_id(("level", k), |ui| {
            let iso = &mut isos[k];
            let (lo, hi) = (range.0.min(*iso), range.1.max(*iso));
            ui.add(egui::Slider::new(iso, lo..=hi).text(format!("level {}", k + 1)));
            level_look_rows(ui, k, &mut colors[k], &mut opacities[k]);
            if ui.button(format!("remove level {}", k + 1)).clicked() {
                remove = Some(k);
            }
        });
    }
    if let Some(k) = remove {
        isos.remove(k);
        colors.remove(k);
        opacities.remove(k);
    }
    if !isos.is_empty()
        && isos.len() < MAX_LEVELS
        && ui
            .button("add a level")
            .on_hover_text("composited front to back with the others")
            .clicked()
    {
        let last = isos[isos.len() - 1];
        isos.push(0.5 * (last + range.1));
        let k = colors.len();
        colors.push(crate::cli::default_level_color(k, look.color));
        opacities.push(1.0);
        if k == 1 {
            // The first level, until now the only one, shows what lies inside it.
            opacities[0] = 0.5;
        }
    }
    set_looks(look, colors, opacities);
}

/// One level's colour and opacity.
fn level_look_rows(ui: &mut Ui, k: usize, color: &mut [f64; 3], opacity: &mut f64) {
    color_row(ui, color, &format!("level {} colour", k + 1));
    ui.add(egui::Slider::new(opacity, 0.0..=1.0).text(format!("level {} opacity", k + 1)));
}

/// Keeps the levels' colours and opacities in `look` while there are several;
/// with one level, its colour is the surface's and it is opaque again.
fn set_looks(look: &mut RenderArgs, colors: Vec<[f64; 3]>, opacities: Vec<f64>) {
    if colors.len() > 1 {
        look.colors = Some(Colors(colors));
        look.opacity = Some(Opacities(opacities));
        return;
    }
    if let Some(Colors(c)) = look.colors.take()
        && let Some(first) = c.first()
    {
        look.color = *first;
    }
    look.colors = None;
    look.opacity = None;
}
