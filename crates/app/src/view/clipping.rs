//! The panel's clipping section: clip planes dragged along their normals,
//! turned to face the camera (once, or as it moves) or set by numbers, a clip
//! box, and the caps' colour; all kept in the [`RenderArgs`] as `--clip`,
//! `--clip-box` and `--cap-color` take them.

use egui::Ui;
use glam::DVec3;

use cellmarch_render::{Camera, MAX_CLIP_PLANES};

use super::look::color_row;
use crate::cli::RenderArgs;

/// What the clipping section keeps beside the settings.
#[derive(Debug, Default)]
pub struct Clipping {
    /// Plane 1 turns with the camera, facing it.
    pub follow_camera: bool,
}

/// The domain and the camera the section places planes by.
pub struct ClipView {
    /// The domain's min and max corners.
    pub domain: [DVec3; 2],
    /// The view on screen.
    pub camera: Camera,
}

impl Clipping {
    /// The section, editing `args`; where no scene is shown yet (`view`
    /// `None`), the planes given are listed but none is added.
    pub fn ui(&mut self, ui: &mut Ui, args: &mut RenderArgs, view: Option<&ClipView>) {
        ui.heading("Clipping");
        if let (true, Some(view), Some(first)) = (self.follow_camera, view, args.clip.first_mut()) {
            // Only a turn of the camera turns it: no redraw for rounding.
            let turned = facing(view, *first);
            if turned.iter().zip(first.iter()).any(|(a, b)| (a - b).abs() > 1e-9) {
                *first = turned;
            }
        }
        let mut remove = None;
        for (k, plane) in args.clip.iter_mut().enumerate() {
            ui.push_id(k, |ui| {
                if plane_rows(ui, k, plane, view) {
                    remove = Some(k);
                }
            });
        }
        if let Some(k) = remove {
            args.clip.remove(k);
        }
        if !args.clip.is_empty() {
            ui.checkbox(&mut self.follow_camera, "plane 1 turns with the camera");
        }
        if let Some(view) = view
            && args.clip.len() < MAX_CLIP_PLANES
            && ui.button("add a clip plane (facing the camera)").clicked()
        {
            let centre = (view.domain[0] + view.domain[1]) * 0.5;
            let n = -view.camera.frame().forward;
            args.clip.push([n.x, n.y, n.z, n.dot(centre)]);
        }
        box_rows(ui, args, view);
        if !args.clip.is_empty() || args.clip_box.is_some() {
            color_row(ui, &mut args.cap_color, "caps (linear RGB)");
        }
    }
}

/// One plane's rows: its offset dragged along its normal, its normal by
/// numbers, and buttons; true where it is to be removed.
fn plane_rows(ui: &mut Ui, k: usize, plane: &mut [f64; 4], view: Option<&ClipView>) -> bool {
    let before = *plane;
    let [nx, ny, nz, d] = plane;
    if let Some(view) = view {
        let n = DVec3::new(*nx, *ny, *nz);
        let (lo, hi) = reach(n, view.domain);
        // Never clamped: showing the slider leaves an offset from the command line as it is.
        ui.add(
            egui::Slider::new(d, lo..=hi)
                .clamping(egui::SliderClamping::Never)
                .text(format!("plane {}: offset along n", k + 1)),
        );
    }
    ui.horizontal(|ui| {
        ui.label("n");
        for v in [&mut *nx, &mut *ny, &mut *nz] {
            ui.add(egui::DragValue::new(v).speed(0.01));
        }
        ui.label("d");
        ui.add(egui::DragValue::new(&mut *d).speed(0.01));
    });
    if [*nx, *ny, *nz] == [0.0; 3] {
        *plane = before;
    }
    ui.horizontal(|ui| {
        if let Some(view) = view
            && ui.button("face the camera").clicked()
        {
            *plane = facing(view, *plane);
        }
        ui.button("remove").clicked()
    })
    .inner
}

/// The range of n . x over the domain's corners.
fn reach(n: DVec3, [lo, hi]: [DVec3; 2]) -> (f64, f64) {
    let values = (0..8).map(|c| {
        let corner = DVec3::new(
            if c & 1 == 0 { lo.x } else { hi.x },
            if c & 2 == 0 { lo.y } else { hi.y },
            if c & 4 == 0 { lo.z } else { hi.z },
        );
        n.dot(corner)
    });
    values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)))
}

/// `plane` turned to face the camera (its kept side away from the eye),
/// through the point of it nearest the domain's centre.
fn facing(view: &ClipView, plane: [f64; 4]) -> [f64; 4] {
    let [x, y, z, d] = plane;
    let old = DVec3::new(x, y, z);
    let centre = (view.domain[0] + view.domain[1]) * 0.5;
    let through = centre - old * ((old.dot(centre) - d) / old.length_squared());
    let n = -view.camera.frame().forward;
    [n.x, n.y, n.z, n.dot(through)]
}

/// The clip box's switch and its corners by numbers.
fn box_rows(ui: &mut Ui, args: &mut RenderArgs, view: Option<&ClipView>) {
    let mut on = args.clip_box.is_some();
    ui.checkbox(&mut on, "clip box");
    match (on, args.clip_box, view) {
        (false, _, _) => args.clip_box = None,
        (true, None, Some(view)) => {
            let [lo, hi] = view.domain;
            args.clip_box = Some([lo.x, lo.y, lo.z, hi.x, hi.y, hi.z]);
        }
        _ => {}
    }
    let Some(b) = &mut args.clip_box else { return };
    let before = *b;
    for (row, label) in [(0, "min"), (3, "max")] {
        ui.horizontal(|ui| {
            ui.label(label);
            for v in &mut b[row..row + 3] {
                ui.add(egui::DragValue::new(v).speed(0.01));
            }
        });
    }
    if (0..3).any(|a| b[a] >= b[a + 3]) {
        *b = before;
    }
}
