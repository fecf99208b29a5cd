//! Camera moves of the viewport, on the command line's eye, target and up: orbit
//! around the target, pan in the view plane, zoom towards the target, focus.

use glam::{DQuat, DVec3};

/// A camera pose: where it is, what it looks at, which way is up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// The eye.
    pub eye: DVec3,
    /// The point looked at.
    pub target: DVec3,
    /// The up direction.
    pub up: DVec3,
}

/// Pitch stops this far (radians) short of the poles, so that up stays defined.
const POLE_MARGIN: f64 = 0.01;

impl Pose {
    /// Turns the eye around the target: `yaw` about `up`, `pitch` about the
    /// camera's right axis, radians, stopping short of the poles.
    pub fn orbit(self, yaw: f64, pitch: f64) -> Self {
        let up = self.up.normalize();
        let offset = self.eye - self.target;
        let polar = offset.normalize().dot(up).clamp(-1.0, 1.0).acos();
        let pitch = pitch.clamp(polar - std::f64::consts::PI + POLE_MARGIN, polar - POLE_MARGIN);
        let right = (-offset).cross(up).normalize_or_zero();
        let turned = DQuat::from_axis_angle(up, yaw) * DQuat::from_axis_angle(right, -pitch) * offset;
        Self {
            eye: self.target + turned,
            ..self
        }
    }

    /// Moves eye and target together by `dx`, `dy` of the view plane, in units
    /// of the distance to the target.
    pub fn pan(self, dx: f64, dy: f64) -> Self {
        let forward = (self.target - self.eye).normalize();
        let right = forward.cross(self.up).normalize_or_zero();
        let up = right.cross(forward);
        let distance = (self.target - self.eye).length();
        let shift = (right * dx + up * dy) * distance;
        Self {
            eye: self.eye + shift,
            target: self.target + shift,
            ..self
        }
    }

    /// Moves the eye towards the target (`factor` < 1) or away (> 1).
    pub fn zoom(self, factor: f64) -> Self {
        let factor = factor.clamp(1e-3, 1e3);
        Self {
            eye: self.target + (self.eye - self.target) * factor,
            ..self
        }
    }

    /// Looks at `point` from the same direction, at a quarter of the old distance
    /// (but no nearer than `nearest`).
    pub fn focus(self, point: DVec3, nearest: f64) -> Self {
        let direction = (self.eye - self.target).normalize();
        let distance = ((self.eye - point).length() * 0.25).max(nearest);
        Self {
            eye: point + direction * distance,
            target: point,
            ..self
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose() -> Pose {
        Pose {
            eye: DVec3::new(0.0, 0.0, 5.0),
            target: DVec3::new(0.0, 0.0, 0.0),
            up: DVec3::Y,
        }
    }

    #[test]
    fn orbit_keeps_the_distance_and_a_full_turn_comes_back() {
        let mut p = pose();
        for _ in 0..8 {
            p = p.orbit(std::f64::consts::FRAC_PI_4, 0.0);
            assert!(((p.eye - p.target).length() - 5.0).abs() < 1e-12);
        }
        assert!((p.eye - pose().eye).length() < 1e-9);
        let quarter = pose().orbit(std::f64::consts::FRAC_PI_2, 0.0);
        assert!(
            (quarter.eye - DVec3::new(5.0, 0.0, 0.0)).length() < 1e-9,
            "{}",
            quarter.eye
        );
    }

    #[test]
    fn pitch_moves_the_eye_up_and_stops_short_of_the_pole() {
        let up = pose().orbit(0.0, 0.5);
        assert!(up.eye.y > 0.0, "{}", up.eye);
        let over = pose().orbit(0.0, 10.0);
        let polar = (over.eye - over.target).normalize().dot(DVec3::Y).acos();
        assert!((polar - POLE_MARGIN).abs() < 1e-9, "{polar}");
    }

    #[test]
    fn pan_moves_both_and_zoom_and_focus_move_the_eye() {
        let p = pose().pan(0.1, 0.0);
        assert!((p.eye - p.target - (pose().eye - pose().target)).length() < 1e-12);
        assert!((p.target - DVec3::new(0.5, 0.0, 0.0)).length() < 1e-12, "{}", p.target);
        let z = pose().zoom(0.5);
        assert!((z.eye - DVec3::new(0.0, 0.0, 2.5)).length() < 1e-12);
        let f = pose().focus(DVec3::new(1.0, 0.0, 0.0), 0.1);
        assert_eq!(f.target, DVec3::new(1.0, 0.0, 0.0));
        assert!((f.eye - f.target).normalize().dot(DVec3::Z) > 0.999);
    }
}
