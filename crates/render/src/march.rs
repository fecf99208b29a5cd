//! The marching of one ray segment and the shading of a hit: the CPU twins of
//! `shaders/common.wgsl`, written from the same description.

use glam::DVec3;

use crate::settings::MAX_STEPS;

/// Marches f along t in [t0, t1] with step `dd`: samples at t0 + k dd and at t1;
/// the first pair with f(a) < 0 <= f(b) is refined by `bisection` halvings
/// keeping f(lo) < 0 <= f(hi), and the midpoint is returned.
pub fn march_segment(f: impl Fn(f64) -> f64, t0: f64, t1: f64, dd: f64, bisection: u32) -> Option<f64> {
    if t0.is_nan() || t1.is_nan() || t1 <= t0 {
        return None;
    }
    let steps = ((t1 - t0) / dd).ceil().clamp(1.0, f64::from(MAX_STEPS)) as u32;
    let mut a = t0;
    let mut fa = f(a);
    for k in 1..=steps {
        let b = if k == steps { t1 } else { t0 + f64::from(k) * dd };
        let fb = f(b);
        if fa < 0.0 && fb >= 0.0 {
            return Some(bisect(&f, a, b, bisection));
        }
        a = b;
        fa = fb;
    }
    None
}

fn bisect(f: &impl Fn(f64) -> f64, mut lo: f64, mut hi: f64, iterations: u32) -> f64 {
    for _ in 0..iterations {
        let mid = 0.5 * (lo + hi);
        if f(mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The entry and exit parameters of the ray o + t d through the box lo..hi.
pub fn ray_box(o: DVec3, d: DVec3, lo: DVec3, hi: DVec3) -> (f64, f64) {
    let inv = d.recip();
    let a = (lo - o) * inv;
    let b = (hi - o) * inv;
    let near = a.min(b);
    let far = a.max(b);
    // NaN (a ray in a face's plane) loses to the other axes.
    let t0 = near.x.max(near.y).max(near.z);
    let t1 = far.x.min(far.y).min(far.z);
    (t0, t1)
}

/// Lambert plus ambient, linear RGB.
pub fn shade(normal: DVec3, light: DVec3, ambient: f64, color: [f64; 3]) -> [f64; 3] {
    let k = ambient + (1.0 - ambient) * normal.dot(light).max(0.0);
    color.map(|c| c * k)
}

/// Linear to 8-bit sRGB, as an `Rgba8UnormSrgb` target stores it.
pub fn to_srgb8(linear: f64) -> u8 {
    let c = linear.clamp(0.0, 1.0);
    let s = if c <= 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    };
    (s * 255.0 + 0.5) as u8
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_the_first_crossing_to_bisection_precision() {
        // Crossings at 0.3 (upwards) and 0.7 (downwards).
        let f = |t: f64| -(t - 0.3) * (t - 0.7);
        let t = march_segment(f, 0.0, 1.0, 0.05, 30).unwrap();
        assert!((t - 0.3).abs() < 1e-8, "{t}");
        assert!(march_segment(|t| t - 2.0, 0.0, 1.0, 0.1, 10).is_none());
        // A step larger than the segment still samples both ends.
        assert!(march_segment(|t| t - 0.5, 0.0, 1.0, 10.0, 20).is_some());
    }

    #[test]
    fn a_thin_positive_bump_is_missed_by_a_coarse_step() {
        let f = |t: f64| 0.01 - (t - 0.52).abs();
        assert!(march_segment(f, 0.0, 1.0, 0.1, 10).is_none());
        assert!(march_segment(f, 0.0, 1.0, 0.001, 10).is_some());
    }

    #[test]
    fn ray_box_enters_and_leaves() {
        let (t0, t1) = ray_box(DVec3::new(-1.0, 0.5, 0.5), DVec3::X, DVec3::ZERO, DVec3::ONE);
        assert!((t0 - 1.0).abs() < 1e-12 && (t1 - 2.0).abs() < 1e-12);
        let (t0, t1) = ray_box(DVec3::new(-1.0, 2.0, 0.5), DVec3::X, DVec3::ZERO, DVec3::ONE);
        assert!(t0 > t1, "misses");
    }

    #[test]
    fn srgb_matches_known_values() {
        assert_eq!(to_srgb8(0.0), 0);
        assert_eq!(to_srgb8(1.0), 255);
        assert_eq!(to_srgb8(0.5), 188);
    }
}
