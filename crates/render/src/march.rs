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

/// [`march_segment`] over one cell's part of a ray, with one more sample pair
/// at each face on the cell's own polynomial, (t0 - overlap, t0) and (t1, t1 +
/// overlap): a crossing on a face is then seen by one of its two cells,
/// whichever way each cell's value there rounds. A crossing in the entry pair
/// is put at t0. The GPU's twin is `march_cell` in `shaders/common.wgsl`.
pub(crate) fn march_cell(
    f: impl Fn(f64) -> f64,
    t0: f64,
    t1: f64,
    dd: f64,
    bisection: u32,
    overlap: f64,
) -> Option<f64> {
    if t0.is_nan() || t1.is_nan() || t1 <= t0 {
        return None;
    }
    if f(t0 - overlap) < 0.0 && f(t0) >= 0.0 {
        return Some(t0);
    }
    march_segment(&f, t0, t1, dd, bisection)
        .or_else(|| (f(t1) < 0.0 && f(t1 + overlap) >= 0.0).then(|| bisect(&f, t1, t1 + overlap, bisection)))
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

/// The entry and exit parameters of the ray o + t d through the box lo..hi
/// (faces included); entry > exit where it misses.
pub fn ray_box(o: DVec3, d: DVec3, lo: DVec3, hi: DVec3) -> (f64, f64) {
    ray_box_inv(o, d, d.recip(), lo, hi)
}

/// [`ray_box`] with the reciprocal direction `inv` computed once per ray.
pub(crate) fn ray_box_inv(o: DVec3, d: DVec3, inv: DVec3, lo: DVec3, hi: DVec3) -> (f64, f64) {
    let a = (lo - o) * inv;
    let b = (hi - o) * inv;
    let (mut near, mut far) = (a.min(b), a.max(b));
    if d.cmpeq(DVec3::ZERO).any() {
        // A ray parallel to an axis's faces: 0 * inf is NaN there, and the whole
        // line is in that slab where it lies between the faces (on one included).
        for axis in (0..3).filter(|&axis| d[axis] == 0.0) {
            let inside = (lo[axis]..=hi[axis]).contains(&o[axis]);
            (near[axis], far[axis]) = if inside {
                (f64::NEG_INFINITY, f64::INFINITY)
            } else {
                (f64::INFINITY, f64::NEG_INFINITY)
            };
        }
    }
    (near.max_element(), far.min_element())
}

/// The factor by which Lambert plus ambient light scales a linear colour on
/// a surface of `normal`.
#[inline(always)]
pub(crate) fn light_factor(normal: DVec3, light: DVec3, ambient: f64) -> f64 {
    ambient + (1.0 - ambient) * normal.dot(light).max(0.0)
}

/// A linear colour lit on a surface of `normal` ([`light_factor`]), as an
/// opaque 8-bit sRGB pixel ([`to_srgb8`]).
#[inline(always)]
pub(crate) fn lit_pixel(normal: DVec3, light: DVec3, ambient: f64, color: [f64; 3]) -> [u8; 4] {
    lit_by(light_factor(normal, light, ambient), color)
}

/// `color` scaled by the light factor `k` ([`light_factor`]), as an opaque
/// 8-bit sRGB pixel.
#[inline(always)]
pub(crate) fn lit_by(k: f64, color: [f64; 3]) -> [u8; 4] {
    let table = srgb8_table();
    // Channel by channel, not `map`: it inlines where `map` may stay a call.
    [
        table.code(color[0] * k),
        table.code(color[1] * k),
        table.code(color[2] * k),
        255,
    ]
}

/// [`lit_by`] of a `color` in [0, 1] (each channel), with fewer steps: the
/// light factor, not each channel, is clamped to [0, 1].
#[inline(always)]
pub(crate) fn lit_unit_by(k: f64, color: [f64; 3]) -> [u8; 4] {
    let table = srgb8_table();
    let k = k.clamp(0.0, 1.0);
    [
        table.unit_code(color[0] * k),
        table.unit_code(color[1] * k),
        table.unit_code(color[2] * k),
        255,
    ]
}

/// Linear to 8-bit sRGB, as an `Rgba8UnormSrgb` target stores it: the code
/// of the sRGB formula, looked up instead of computed.
pub fn to_srgb8(linear: f64) -> u8 {
    srgb8_table().code(linear)
}

/// 8-bit sRGB to linear, the inverse of [`to_srgb8`]'s formula (looked up).
pub fn from_srgb8(code: u8) -> f64 {
    static TABLE: std::sync::OnceLock<[f64; 256]> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        std::array::from_fn(|k| {
            let c = k as f64 / 255.0;
            if c <= 0.04045 {
                c / 12.92
            } else {
                ((c + 0.055) / 1.055).powf(2.4)
            }
        })
    })[usize::from(code)]
}

/// Buckets of the linear range in [`SrgbTable`]: the formula's slope is at
/// most 12.92, so a bucket spans under one code and the lookup takes at most
/// one step.
const SRGB_BUCKETS: usize = 4096;

/// Where the sRGB code steps up, and the code at the start of each bucket.
struct SrgbTable {
    /// `steps[k]`: the least linear value whose code is above k; infinite
    /// for 255, the last.
    steps: [f64; 256],
    /// `bucket_start[b]`: the code of b / `SRGB_BUCKETS`, for each bucket
    /// and for 1.
    bucket_start: [u8; SRGB_BUCKETS + 1],
}

impl SrgbTable {
    /// [`to_srgb8`] of `linear`.
    #[inline(always)]
    fn code(&self, linear: f64) -> u8 {
        self.unit_code(linear.clamp(0.0, 1.0))
    }

    /// [`to_srgb8`] of `c` in [0, 1] (or NaN).
    #[inline(always)]
    fn unit_code(&self, c: f64) -> u8 {
        // NaN goes to bucket 0 and code 0, as the formula gives it; `u32`, a
        // cheaper cast than `usize`, holds every bucket.
        let code = self.bucket_start[(c * SRGB_BUCKETS as f64) as u32 as usize];
        // At most one step (`SRGB_BUCKETS`), taken without a branch; never
        // past 255, whose step is infinite.
        code + u8::from(c >= self.steps[usize::from(code)])
    }
}

fn srgb8_table() -> &'static SrgbTable {
    static TABLE: std::sync::OnceLock<Box<SrgbTable>> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        let steps: [f64; 256] = std::array::from_fn(|k| {
            if k == 255 {
                return f64::INFINITY;
            }
            // Bisection over the doubles in [0, 1], whose bits are ordered as
            // they are: `hi` ends as the least one whose code is above k.
            let (mut lo, mut hi) = (0u64, 1.0f64.to_bits());
            while hi - lo > 1 {
                let mid = lo + (hi - lo) / 2;
                if srgb8_formula(f64::from_bits(mid)) > k as u8 {
                    hi = mid
                } else {
                    lo = mid
                }
            }
            f64::from_bits(hi)
        });
        let bucket_start = std::array::from_fn(|b| srgb8_formula(b as f64 / SRGB_BUCKETS as f64));
        Box::new(SrgbTable { steps, bucket_start })
    })
}

/// Linear to 8-bit sRGB by the sRGB transfer function.
fn srgb8_formula(linear: f64) -> u8 {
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
    fn a_crossing_just_past_either_face_is_seen_by_the_cell() {
        // Rounded to the other side at the face: f(t0) >= 0 already, f(t1) < 0 still.
        let entry = |t: f64| t + 1e-9;
        assert_eq!(march_segment(entry, 0.0, 1.0, 0.1, 10), None);
        assert_eq!(march_cell(entry, 0.0, 1.0, 0.1, 10, 1e-4), Some(0.0));
        let exit = |t: f64| t - 1.0 - 1e-9;
        assert_eq!(march_segment(exit, 0.0, 1.0, 0.1, 10), None);
        let t = march_cell(exit, 0.0, 1.0, 0.1, 20, 1e-4).unwrap();
        assert!((t - 1.0).abs() < 1e-6, "{t}");
        // Inside, as march_segment.
        assert_eq!(
            march_cell(|t| t - 0.5, 0.0, 1.0, 0.1, 10, 1e-4),
            march_segment(|t| t - 0.5, 0.0, 1.0, 0.1, 10)
        );
    }

    #[test]
    fn a_ray_in_a_face_plane_is_in_the_box() {
        let (lo, hi) = (DVec3::ZERO, DVec3::ONE);
        // Along the face y = 0, and along the edge y = 0, z = 1.
        for (o, d) in [
            (DVec3::new(-1.0, 0.0, 0.5), DVec3::X),
            (DVec3::new(-1.0, 0.0, 1.0), DVec3::X),
            (DVec3::new(-1.0, 1.0, 0.25), DVec3::new(1.0, 0.0, 0.5)),
        ] {
            let (t0, t1) = ray_box(o, d, lo, hi);
            assert!(t0 <= t1 && t0.is_finite() && t1.is_finite(), "{o} {d}: {t0} {t1}");
        }
        let (t0, t1) = ray_box(DVec3::new(-1.0, 1.5, 0.5), DVec3::X, lo, hi);
        assert!(t0 > t1, "beside the box: {t0} {t1}");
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
        assert_eq!(to_srgb8(f64::NAN), 0);
        assert_eq!(to_srgb8(-1.0), 0);
        assert_eq!(to_srgb8(7.0), 255);
        for code in 0..=255u8 {
            assert_eq!(to_srgb8(from_srgb8(code)), code);
        }
    }

    #[test]
    fn unit_colours_are_lit_as_any_colour() {
        let table = srgb8_table();
        for k in 0..=1000 {
            let k = f64::from(k) / 1000.0;
            for code in 0..=255u8 {
                let c = from_srgb8(code);
                let color = [c, 1.0 - c, c * c];
                assert_eq!(lit_unit_by(k, color), lit_by(k, color), "{k} {c}");
            }
        }
        // Where the product lands on a step.
        for &step in &table.steps[..255] {
            assert_eq!(lit_unit_by(1.0, [step; 3]), lit_by(1.0, [step; 3]), "{step}");
        }
        assert_eq!(lit_unit_by(f64::NAN, [0.5; 3]), [0, 0, 0, 255]);
        assert_eq!(lit_unit_by(1.5, [1.0; 3]), [255; 4]);
    }

    #[test]
    fn the_srgb_table_gives_the_formulas_code() {
        let n = 1 << 20;
        for k in 0..=n {
            let c = f64::from(k) / f64::from(n);
            assert_eq!(to_srgb8(c), srgb8_formula(c), "{c}");
        }
        // At each step and a few doubles either side of it.
        for &step in &srgb8_table().steps[..255] {
            for ulps in -3i64..=3 {
                let c = f64::from_bits((step.to_bits() as i64 + ulps) as u64);
                assert_eq!(to_srgb8(c), srgb8_formula(c), "{c} near the step {step}");
            }
        }
    }
}
