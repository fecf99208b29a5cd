//! The part of a cell where its surface can lie: a box inside the cell, found by
//! clipping with the convex hull of the Bernstein control values per axis
//! (Bézier clipping, Sederberg & Nishita 1990), then quantized outward to
//! 1/255 of the cell edge.
//!
//! Along axis x, f(u) = sum_i B_i(x) g_i(y, z) with g_i between the smallest
//! and largest control value of the slab i, m_i and M_i; so f can vanish only
//! where the quadratic with control values m_i is at most 0 and the one with
//! M_i at least 0, which the convex hulls of the points (i / 2, m_i) and (i / 2, M_i)
//! bound. Restricting the polynomial to the smaller box and repeating shrinks
//! the box further; a round that shrinks its volume by less than a fifth ends.
//! Renderers that draw this box instead of the cell rasterize fewer fragments
//! in front of the surface and give each ray a shorter segment.

use glam::DVec3;

use crate::BernsteinCell;
use crate::cell_poly::axis_map;

/// Quantization steps per cell edge of a [`SurfaceBox`].
pub const SURFACE_BOX_STEPS: u8 = 255;

/// Control values within this share of the largest magnitude count as zero, so
/// that single-precision evaluation by a renderer (about 27 rounding errors of
/// 6e-8 each) cannot put a root outside the box.
pub const SURFACE_BOX_SLACK: f64 = 1e-5;

/// Clipping rounds at most.
const MAX_ROUNDS: usize = 8;

/// A box in cell-local coordinates, corners `lo / 255` and `hi / 255`, that
/// holds every point of the cell where its polynomial can vanish.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct SurfaceBox {
    /// Low corner, in 1/255 of the cell edge.
    pub lo: [u8; 3],
    /// High corner, in 1/255 of the cell edge.
    pub hi: [u8; 3],
}

impl SurfaceBox {
    /// The whole cell.
    pub const CELL: Self = Self {
        lo: [0; 3],
        hi: [SURFACE_BOX_STEPS; 3],
    };

    /// The low corner in cell-local coordinates.
    pub fn lo(&self) -> DVec3 {
        DVec3::from_array(self.lo.map(|v| f64::from(v) / f64::from(SURFACE_BOX_STEPS)))
    }

    /// The high corner in cell-local coordinates.
    pub fn hi(&self) -> DVec3 {
        DVec3::from_array(self.hi.map(|v| f64::from(v) / f64::from(SURFACE_BOX_STEPS)))
    }

    /// Two words as `shaders/exact.wgsl` reads them: lo x, y, z and hi x in the
    /// bytes of the first (lowest first), hi y and z in the low bytes of the second.
    pub fn pack(&self) -> [u32; 2] {
        let [lx, ly, lz] = self.lo.map(u32::from);
        let [hx, hy, hz] = self.hi.map(u32::from);
        [lx | ly << 8 | lz << 16 | hx << 24, hy | hz << 8]
    }

    /// The smallest quantized box around the local box `lo..hi`, one step larger
    /// on each side, within the cell.
    fn around(lo: DVec3, hi: DVec3) -> Self {
        let steps = f64::from(SURFACE_BOX_STEPS);
        let down = |v: f64| ((v * steps).floor() - 1.0).clamp(0.0, steps) as u8;
        let up = |v: f64| ((v * steps).ceil() + 1.0).clamp(0.0, steps) as u8;
        Self {
            lo: lo.to_array().map(down),
            hi: hi.to_array().map(up),
        }
    }
}

impl BernsteinCell {
    /// The box within the cell where its surface can lie, quantized outward, or
    /// `None` when clipping shows that the polynomial has no zero in the cell.
    pub fn surface_box(&self) -> Option<SurfaceBox> {
        let c = self.to_f64();
        if c.iter().any(|v| !v.is_finite()) {
            return Some(SurfaceBox::CELL);
        }
        clip_box(&c).map(|(lo, hi)| SurfaceBox::around(lo, hi))
    }
}

/// The clipped box `lo..hi` (cell-local) of the tri-quadratic with Bernstein
/// control values `c`, before quantization, or `None` if it has no zero.
pub fn clip_box(c: &[f64; 27]) -> Option<(DVec3, DVec3)> {
    let slack = SURFACE_BOX_SLACK * c.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let (mut lo, mut hi) = (DVec3::ZERO, DVec3::ONE);
    for _ in 0..MAX_ROUNDS {
        let sub = restrict(c, lo, hi);
        let slabs = slab_ranges(&sub);
        let (mut new_lo, mut new_hi) = (lo, hi);
        for axis in 0..3 {
            let (s, e) = axis_range(&slabs[axis], slack)?;
            let width = hi[axis] - lo[axis];
            new_lo[axis] = lo[axis] + width * s;
            new_hi[axis] = lo[axis] + width * e;
        }
        let kept = ((new_hi - new_lo) / (hi - lo).max(DVec3::splat(f64::MIN_POSITIVE))).element_product();
        (lo, hi) = (new_lo, new_hi);
        if kept > 0.8 || (hi - lo).min_element() < 1e-9 {
            break;
        }
    }
    Some((lo, hi))
}

/// The control values of the same polynomial on the sub-box `lo..hi`,
/// reparametrized to [0, 1]^3 (blossoming per axis).
fn restrict(c: &[f64; 27], lo: DVec3, hi: DVec3) -> [f64; 27] {
    let mut t = *c;
    for (axis, stride) in [9, 3, 1].into_iter().enumerate() {
        let (a, b) = (lo[axis], hi[axis]);
        // The whole axis maps each value to itself (exactly): nothing to do.
        if a == 0.0 && b == 1.0 {
            continue;
        }
        axis_map(&mut t, stride, |v| {
            let blossom =
                |s: f64, u: f64| v[0] * (1.0 - s) * (1.0 - u) + v[1] * (s * (1.0 - u) + u * (1.0 - s)) + v[2] * s * u;
            [blossom(a, a), blossom(a, b), blossom(b, b)]
        });
    }
    t
}

/// The smallest and largest control value of each slab along each axis:
/// `[axis][slab]`, slab i of axis x holding the values with x index i.
fn slab_ranges(c: &[f64; 27]) -> [[(f64, f64); 3]; 3] {
    let mut ranges = [[(f64::INFINITY, f64::NEG_INFINITY); 3]; 3];
    // Constant bounds, so that the loops unroll and the ranges stay in registers.
    for i in 0..3 {
        for j in 0..3 {
            for k in 0..3 {
                let v = c[i * 9 + j * 3 + k];
                for (axis, slab) in [i, j, k].into_iter().enumerate() {
                    let r = &mut ranges[axis][slab];
                    *r = (r.0.min(v), r.1.max(v));
                }
            }
        }
    }
    ranges
}

/// The range of an axis in [0, 1] where the polynomial can vanish, by the
/// hulls of its slabs' smallest and largest control values.
fn axis_range(slabs: &[(f64, f64); 3], slack: f64) -> Option<(f64, f64)> {
    let (a0, a1) = hull_nonpositive(slabs.map(|r| r.0 - slack))?;
    let (b0, b1) = hull_nonpositive(slabs.map(|r| -(r.1 + slack)))?;
    let (s, e) = (a0.max(b0), a1.min(b1));
    (s <= e).then_some((s, e))
}

/// The x-range of the part with y <= 0 of the triangle (0, y0), (1/2, y1), (1, y2).
fn hull_nonpositive(y: [f64; 3]) -> Option<(f64, f64)> {
    let points = [(0.0, y[0]), (0.5, y[1]), (1.0, y[2])];
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for &(x, v) in &points {
        if v <= 0.0 {
            (lo, hi) = (lo.min(x), hi.max(x));
        }
    }
    for (a, b) in [(0, 1), (1, 2), (0, 2)] {
        let ((xa, va), (xb, vb)) = (points[a], points[b]);
        if (va <= 0.0) != (vb <= 0.0) {
            let x = xa + (xb - xa) * va / (va - vb);
            (lo, hi) = (lo.min(x), hi.max(x));
        }
    }
    (lo <= hi).then_some((lo, hi))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Bernstein control values of a polynomial given as a closure, by fitting
    /// its values at the 27 points (i/2, j/2, k/2) (exact for tri-quadratics).
    fn bernstein_of(f: impl Fn(DVec3) -> f64) -> [f64; 27] {
        // Values at the half-grid are the monomial-free interpolation data; the
        // Bernstein values follow from the 1D map [f(0), f(1/2), f(1)] -> [f(0), 2 f(1/2) - (f(0) + f(1)) / 2, f(1)].
        let mut t = [0.0; 27];
        for (n, v) in t.iter_mut().enumerate() {
            let u = DVec3::new((n / 9) as f64, (n / 3 % 3) as f64, (n % 3) as f64) * 0.5;
            *v = f(u);
        }
        for stride in [9, 3, 1] {
            axis_map(&mut t, stride, |v| [v[0], 2.0 * v[1] - 0.5 * (v[0] + v[2]), v[2]]);
        }
        t
    }

    fn cell(c: [f64; 27]) -> BernsteinCell {
        BernsteinCell(c.map(|v| v as f32))
    }

    #[test]
    fn a_plane_across_x_gives_a_thin_slab() {
        let c = bernstein_of(|u| u.x - 0.3);
        let (lo, hi) = clip_box(&c).unwrap();
        assert!((lo.x - 0.3).abs() < 1e-4 && (hi.x - 0.3).abs() < 1e-4, "{lo} {hi}");
        assert_eq!((lo.y, lo.z, hi.y, hi.z), (0.0, 0.0, 1.0, 1.0));
        let b = cell(c).surface_box().unwrap();
        assert_eq!((b.lo[0], b.hi[0]), (75, 78)); // 0.3 * 255 = 76.5, one step of margin
    }

    #[test]
    fn a_sphere_cap_is_boxed_tightly() {
        // f = r^2 - |u - centre|^2 with the centre below the cell: a cap near z = 0.
        let c = bernstein_of(|u| 1.2f64.powi(2) - (u - DVec3::new(0.5, 0.5, -1.0)).length_squared());
        let (lo, hi) = clip_box(&c).unwrap();
        // The cap's z-range over the cell: from 1.2 - 1 at the corners' distance to 0.2 at the centre.
        // At the corners it is below the cell (z = sqrt(1.44 - 0.5) - 1 < 0), at the centre z = 0.2.
        assert!(lo.z <= 1e-9 && hi.z >= 0.2 - 1e-9, "{lo} {hi}");
        // Conservative (slab minima and maxima ignore where in the slab they are) but far below the cell.
        assert!(hi.z - lo.z < 0.45, "{lo} {hi}");
    }

    #[test]
    fn a_cell_without_zero_has_no_box() {
        // Positive everywhere, though its control values straddle zero.
        let c = bernstein_of(|u| 0.05 + (u.x - 0.5).powi(2));
        assert!(c.iter().any(|&v| v < 0.0));
        assert_eq!(clip_box(&c), None);
        // Zero exactly touching the face x = 1 is kept.
        let c = bernstein_of(|u| u.x - 1.0);
        let b = cell(c).surface_box().unwrap();
        assert_eq!(b.hi[0], SURFACE_BOX_STEPS);
    }

    #[test]
    fn packed_words_hold_the_bytes() {
        let b = SurfaceBox {
            lo: [1, 2, 3],
            hi: [250, 251, 252],
        };
        assert_eq!(b.pack(), [1 | 2 << 8 | 3 << 16 | 250 << 24, 251 | 252 << 8]);
        assert_eq!(SurfaceBox::CELL.lo(), DVec3::ZERO);
        assert_eq!(SurfaceBox::CELL.hi(), DVec3::ONE);
    }

    /// The first sign change of f along p..q by sampling and bisection, in f64.
    fn roots_along(f: &impl Fn(DVec3) -> f64, p: DVec3, q: DVec3) -> Vec<DVec3> {
        let n = 200;
        let at = |t: f64| p + (q - p) * t;
        let mut out = Vec::new();
        for k in 0..n {
            let (mut a, mut b) = (k as f64 / n as f64, (k + 1) as f64 / n as f64);
            if (f(at(a)) < 0.0) == (f(at(b)) < 0.0) {
                continue;
            }
            for _ in 0..60 {
                let m = 0.5 * (a + b);
                if (f(at(m)) < 0.0) == (f(at(a)) < 0.0) {
                    a = m;
                } else {
                    b = m;
                }
            }
            out.push(at(0.5 * (a + b)));
        }
        out
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]

        /// Every zero of a random cell polynomial (a random plane plus a random
        /// quadratic perturbation) lies in the quantized box.
        #[test]
        fn every_zero_lies_in_the_box(
            noise in prop::array::uniform27(-1.0f64..1.0),
            normal in prop::array::uniform3(-1.0f64..1.0),
            offset in -1.0f64..1.0,
            scale in 0.0f64..0.5,
            lines in prop::collection::vec((prop::array::uniform3(0.0f64..1.0), prop::array::uniform3(0.0f64..1.0)), 16),
        ) {
            let plane = bernstein_of(|u| DVec3::from_array(normal).dot(u - 0.5) - offset * 0.5);
            let c: [f64; 27] = std::array::from_fn(|n| plane[n] + scale * noise[n]);
            let single = cell(c);
            // The polynomial the renderers see: the single-precision values.
            let c32 = single.to_f64();
            let f = |u: DVec3| single.eval(u);
            let b = single.surface_box();
            for (p, q) in lines {
                for r in roots_along(&f, DVec3::from_array(p), DVec3::from_array(q)) {
                    let b = b.unwrap_or_else(|| panic!("no box, yet a zero at {r}: {c32:?}"));
                    prop_assert!(r.cmpge(b.lo()).all() && r.cmple(b.hi()).all(), "{r} outside {:?}", b);
                }
            }
        }
    }
}
