//! The look part of the viewer: the light, the colours, outlines and colouring,
//! and the panel's look section that edits them.

use egui::Ui;

use super::labels::{angles_of, direction_of};
use cellmarch_render::{ColorMap, Curvature, MAX_AA};

use crate::cli::{ColorByArg, RenderArgs};

/// What the look keeps beside the settings: the light's angles while it is set by hand.
pub struct Look {
    /// Light azimuth and elevation in degrees, where the light is set by hand.
    pub light_angles: (f64, f64),
}

impl Look {
    /// The look of `args`: the light's angles from its direction, else a default.
    pub fn new(args: &RenderArgs) -> Self {
        Self {
            light_angles: args.light.map(angles_of).unwrap_or((30.0, 40.0)),
        }
    }

    /// The panel's look section, editing `args`; `on_cpu` where the CPU draws
    /// (which leaves out outlines and work colours).
    pub fn ui(&mut self, ui: &mut Ui, args: &mut RenderArgs, on_cpu: bool) {
        ui.heading("Look");
        self.light_rows(ui, args);
        // With several levels, each has its colour in the scene section.
        if args.colors.is_none() {
            color_row(ui, &mut args.color, "surface (linear RGB)");
        }
        color_row(ui, &mut args.background, "background (linear RGB)");
        ui.checkbox(&mut args.outlines, "outline the active cells");
        ui.horizontal(|ui| {
            ui.label("colour by");
            ui.radio_value(&mut args.color_by, ColorByArg::Surface, "surface");
            ui.radio_value(&mut args.color_by, ColorByArg::Work, "work (steps)");
            let curvature = matches!(args.color_by, ColorByArg::Curvature(_));
            if ui.radio(curvature, "curvature").clicked() && !curvature {
                args.color_by = ColorByArg::Curvature(Curvature::Mean);
            }
        });
        if let ColorByArg::Curvature(kind) = &mut args.color_by {
            ui.horizontal(|ui| {
                ui.radio_value(kind, Curvature::Mean, "mean");
                ui.radio_value(kind, Curvature::Gaussian, "Gaussian");
                ui.radio_value(kind, Curvature::Max, "max |principal|");
            });
        }
        if matches!(args.color_by, ColorByArg::Field(_)) {
            ui.small("a second field's colours are drawn by `cellmarch render`; the viewer shows the surface");
        }
        if args.color_by.color_by().is_mapped() {
            color_map_row(ui, args);
        }
        if on_cpu && (args.outlines || args.color_by == ColorByArg::Work) {
            ui.small("outlines and work colours are drawn on the GPU only");
        }
        ui.add(egui::Slider::new(&mut args.aa, 1..=MAX_AA).text("anti-aliasing (N x N rays, at rest)"));
    }

    fn light_rows(&mut self, ui: &mut Ui, args: &mut RenderArgs) {
        let mut by_hand = args.light.is_some();
        ui.checkbox(&mut by_hand, "light set by hand (else over the right shoulder)");
        if !by_hand {
            args.light = None;
            return;
        }
        let (mut az, mut el) = self.light_angles;
        ui.add(egui::Slider::new(&mut az, -180.0..=180.0).text("light azimuth °"));
        ui.add(egui::Slider::new(&mut el, -90.0..=90.0).text("light elevation °"));
        if args.light.is_none() || (az, el) != self.light_angles {
            self.light_angles = (az, el);
            args.light = Some(direction_of(az, el));
        }
    }
}

/// The colour map and whether its range is the frame's or set by hand.
fn color_map_row(ui: &mut Ui, args: &mut RenderArgs) {
    let default = match args.color_by {
        ColorByArg::Field(_) => ColorMap::Viridis,
        _ => ColorMap::RedBlue,
    };
    let mut map = args.color_map.unwrap_or(default);
    egui::ComboBox::from_label("colour map")
        .selected_text(map.name())
        .show_ui(ui, |ui| {
            for m in ColorMap::ALL {
                ui.selectable_value(&mut map, m, m.name());
            }
        });
    if map != default || args.color_map.is_some() {
        args.color_map = Some(map);
    }
    let mut by_hand = args.color_range.is_some();
    ui.checkbox(
        &mut by_hand,
        "range set by hand (else the frame's 2nd to 98th percentile)",
    );
    match (by_hand, args.color_range) {
        (false, _) => args.color_range = None,
        (true, None) => args.color_range = Some([-1.0, 1.0]),
        (true, Some(_)) => {}
    }
    if let Some([lo, hi]) = &mut args.color_range {
        ui.horizontal(|ui| {
            ui.add(egui::DragValue::new(lo).speed(0.01).prefix("low "));
            ui.add(egui::DragValue::new(hi).speed(0.01).prefix("high "));
        });
        if *hi <= *lo {
            *hi = *lo + 1e-3;
        }
    }
}

fn rgb32(c: &[f64; 3]) -> [f32; 3] {
    c.map(|x| x as f32)
}

/// A colour button editing linear RGB `color`, and its label.
pub(super) fn color_row(ui: &mut Ui, color: &mut [f64; 3], label: &str) {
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
