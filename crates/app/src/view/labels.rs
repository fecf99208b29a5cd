//! Words and angles the viewer's parts share: the method's name on the command
//! line, and the light's direction as azimuth and elevation.

use glam::DVec3;

use crate::cli::MethodArg;

/// The method's name on the command line.
pub fn method_label(m: MethodArg) -> &'static str {
    match m {
        MethodArg::Proposed => "proposed",
        MethodArg::Conventional => "conventional",
        MethodArg::Exact => "exact",
    }
}

/// Azimuth and elevation (degrees) of a direction.
pub fn angles_of(d: [f64; 3]) -> (f64, f64) {
    let v = DVec3::from_array(d).normalize_or(DVec3::Y);
    (v.x.atan2(v.z).to_degrees(), v.y.clamp(-1.0, 1.0).asin().to_degrees())
}

/// The direction of an azimuth and elevation (degrees).
pub fn direction_of(azimuth: f64, elevation: f64) -> [f64; 3] {
    let (a, e) = (azimuth.to_radians(), elevation.to_radians());
    [a.sin() * e.cos(), e.sin(), a.cos() * e.cos()]
}
