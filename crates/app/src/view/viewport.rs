//! The viewport: the rendered frame as an egui image, and the camera's mouse and keys.

use egui::{Key, PointerButton, Rect, Sense, Ui, Vec2};

use super::app::Viewer;

/// Radians of orbit per point dragged.
const ORBIT_PER_POINT: f64 = 0.01;
/// Radians of orbit per arrow-key press.
const ORBIT_PER_KEY: f64 = 0.1;
/// Zoom factor per point scrolled.
const ZOOM_PER_POINT: f64 = 0.002;

/// Shows the view in the rest of `ui` and moves the camera by the input on it.
pub fn viewport(ui: &mut Ui, v: &mut Viewer) {
    let rect = ui.available_rect_before_wrap();
    let response = ui.allocate_rect(rect, Sense::click_and_drag());
    let ppp = ui.ctx().pixels_per_point();
    let size = (
        (rect.width() * ppp).round() as u32,
        (rect.height() * ppp).round() as u32,
    );
    handle_mouse(ui, v, &response, rect, ppp);
    handle_keys(ui, v);
    match v.render(size) {
        Some(texture) => {
            let uv = Rect::from_min_max(egui::pos2(0.0, 0.0), egui::pos2(1.0, 1.0));
            ui.painter().image(texture, rect, uv, egui::Color32::WHITE);
        }
        None => {
            let text = if v.current_scene().is_none() {
                "loading…"
            } else {
                "no image"
            };
            ui.painter().text(
                rect.center(),
                egui::Align2::CENTER_CENTER,
                text,
                egui::FontId::proportional(18.0),
                ui.visuals().text_color(),
            );
        }
    }
}

fn handle_mouse(ui: &Ui, v: &mut Viewer, response: &egui::Response, rect: Rect, ppp: f32) {
    let Some(pose) = v.pose() else {
        return;
    };
    v.dragging = response.dragged();
    if response.dragged_by(PointerButton::Primary) {
        let d = response.drag_delta();
        v.set_pose(pose.orbit(-f64::from(d.x) * ORBIT_PER_POINT, f64::from(d.y) * ORBIT_PER_POINT));
    } else if response.dragged_by(PointerButton::Secondary) || response.dragged_by(PointerButton::Middle) {
        let d = response.drag_delta() / rect.height().max(1.0);
        v.set_pose(pose.pan(-f64::from(d.x), f64::from(d.y)));
    }
    if response.drag_stopped() {
        // Sort the cells for where the camera came to rest.
        v.dirty = true;
    }
    if response.hovered() {
        let scroll = ui.input(|i| i.smooth_scroll_delta.y);
        if scroll != 0.0 {
            v.set_pose(pose.zoom((-f64::from(scroll) * ZOOM_PER_POINT).exp()));
        }
    }
    if response.double_clicked()
        && let Some(at) = response.interact_pointer_pos().or(response.hover_pos())
    {
        let pixel: Vec2 = (at - rect.min) * ppp;
        if let (Some(point), Some(scene)) = (v.surface_point(pixel.x as u32, pixel.y as u32), v.current_scene()) {
            let nearest = scene.spline.grid().h.min_element() * 2.0;
            v.set_pose(pose.focus(point, nearest));
        }
    }
}

fn handle_keys(ui: &Ui, v: &mut Viewer) {
    if ui.ctx().egui_wants_keyboard_input() {
        return;
    }
    let Some(pose) = v.pose() else {
        return;
    };
    let (pressed, shift) = ui.input(|i| {
        let keys = [
            Key::ArrowLeft,
            Key::ArrowRight,
            Key::ArrowUp,
            Key::ArrowDown,
            Key::Plus,
            Key::Equals,
            Key::Minus,
            Key::R,
            Key::H,
            Key::F1,
        ];
        (keys.map(|k| i.key_pressed(k)), i.modifiers.shift)
    });
    let [left, right, up, down, plus, equals, minus, reset, h, f1] = pressed;
    let (dx, dy) = (
        f64::from(u8::from(right)) - f64::from(u8::from(left)),
        f64::from(u8::from(up)) - f64::from(u8::from(down)),
    );
    if dx != 0.0 || dy != 0.0 {
        v.set_pose(if shift {
            pose.pan(dx * 0.05, dy * 0.05)
        } else {
            pose.orbit(-dx * ORBIT_PER_KEY, dy * ORBIT_PER_KEY)
        });
    }
    if plus || equals {
        v.set_pose(pose.zoom(0.9));
    }
    if minus {
        v.set_pose(pose.zoom(1.0 / 0.9));
    }
    if reset {
        v.reset_camera();
    }
    if h || f1 {
        v.help_open = !v.help_open;
    }
}
