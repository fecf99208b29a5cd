//! The polynomial of one cell in cell-local coordinates u in [0, 1]^3.
//!
//! Both forms store 27 values at index `p * 9 + q * 3 + r`, p along x, q along
//! y, r along z.

use glam::{DVec3, Mat3A, Mat4, Vec3A, Vec4};

use crate::basis::{bernstein_to_monomial, bspline_to_bernstein};

/// Applies a per-axis linear map of three values to all three axes of a 3x3x3 tensor.
fn tensor_map(input: &[f64; 27], map: impl Fn([f64; 3]) -> [f64; 3]) -> [f64; 27] {
    let mut t = *input;
    for stride in [9, 3, 1] {
        axis_map(&mut t, stride, &map);
    }
    t
}

/// Applies a linear map of three values to every line of a 3x3x3 tensor along
/// the axis with index stride `stride` (9: x, 3: y, 1: z).
#[inline(always)]
pub(crate) fn axis_map(t: &mut [f64; 27], stride: usize, map: impl Fn([f64; 3]) -> [f64; 3]) {
    // The lines start at the 3x3 positions the other two axes span.
    let (outer, inner) = match stride {
        9 => (3, 1),
        3 => (9, 1),
        _ => (9, 3),
    };
    for a in 0..3 {
        for b in 0..3 {
            let base = a * outer + b * inner;
            let line = [t[base], t[base + stride], t[base + 2 * stride]];
            for (n, v) in map(line).into_iter().enumerate() {
                t[base + n * stride] = v;
            }
        }
    }
}

/// The quadratic Bernstein polynomial with control values `a` at `t`: its
/// value, first and second derivatives, from its power form a0 + 2 t d0 +
/// t^2 e (d0 = a1 - a0, e = a0 - 2 a1 + a2).
#[inline(always)]
fn line_derivatives(a: [f64; 3], t: f64) -> [f64; 3] {
    let d0 = a[1] - a[0];
    let e = (a[2] - a[1]) - d0;
    [a[0] + t * (2.0 * d0 + t * e), 2.0 * (d0 + t * e), 2.0 * e]
}

/// [`line_derivatives`] of four lines at once, one per lane.
#[inline(always)]
fn lanes_derivatives([a0, a1, a2]: [Vec4; 3], t: f32) -> [Vec4; 3] {
    let d0 = a1 - a0;
    let e = (a2 - a1) - d0;
    let te = e * t;
    [a0 + (d0 * 2.0 + te) * t, (d0 + te) * 2.0, e * 2.0]
}

/// The value alone of [`line_derivatives`].
#[inline(always)]
fn line_value(a: [f64; 3], t: f64) -> f64 {
    line_derivatives(a, t)[0]
}

fn contract(values: &[f64; 27], wx: [f64; 3], wy: [f64; 3], wz: [f64; 3]) -> f64 {
    let mut sum = 0.0;
    for (x, plane) in wx.iter().zip(values.chunks_exact(9)) {
        for (y, row) in wy.iter().zip(plane.chunks_exact(3)) {
            sum += x * y * (wz[0] * row[0] + wz[1] * row[1] + wz[2] * row[2]);
        }
    }
    sum
}

/// The tensor-product Bernstein (Bezier) control values of one cell.
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct BernsteinCell(pub [f32; 27]);

impl BernsteinCell {
    /// From the 27 B-spline coefficients c_{i-1..i+1, j-1..j+1, k-1..k+1} of the cell.
    pub fn from_bspline(c: &[f64; 27]) -> Self {
        Self(tensor_map(c, bspline_to_bernstein).map(|v| v as f32))
    }

    /// The control values in double precision.
    #[inline]
    pub fn to_f64(&self) -> [f64; 27] {
        // A loop, not `map`: it inlines and vectorizes where `map` stays a call.
        let mut c = [0.0; 27];
        for (d, &v) in c.iter_mut().zip(&self.0) {
            *d = f64::from(v);
        }
        c
    }

    /// f at local coordinates u, in double precision: one axis at a time,
    /// each line in power form a0 + 2 t (a1 - a0) + t^2 (a0 - 2 a1 + a2).
    pub fn eval(&self, u: DVec3) -> f64 {
        let c = self.to_f64();
        let line = |at: usize| line_value([c[at], c[at + 1], c[at + 2]], u.z);
        let plane = |at: usize| line_value([line(at), line(at + 3), line(at + 6)], u.y);
        line_value([plane(0), plane(9), plane(18)], u.x)
    }

    /// f at local coordinates u, in single precision ([`LanedCell::eval_f32`]).
    #[inline]
    pub fn eval_f32(&self, u: [f32; 3]) -> f32 {
        self.laned().eval_f32(u)
    }

    /// The same control values laid out to be evaluated three at a time.
    pub fn laned(&self) -> LanedCell {
        let c = &self.0;
        let mut laned = [0.0; 28];
        for at in 0..9 {
            for x in 0..3 {
                laned[3 * at + x] = c[9 * x + at];
            }
        }
        LanedCell(laned)
    }

    /// The gradient of f with respect to the local coordinates u.
    pub fn gradient_local(&self, u: DVec3) -> DVec3 {
        let lines = self.lines_along_z(u.z);
        // Each plane across x: f, f_y and f_z there.
        let plane = |[a, b, c]: [[f64; 3]; 3]| {
            let [f, fy, _] = line_derivatives([a[0], b[0], c[0]], u.y);
            [f, fy, line_value([a[1], b[1], c[1]], u.y)]
        };
        let [p, q, r] = [
            plane([lines[0], lines[1], lines[2]]),
            plane([lines[3], lines[4], lines[5]]),
            plane([lines[6], lines[7], lines[8]]),
        ];
        DVec3::new(
            line_derivatives([p[0], q[0], r[0]], u.x)[1],
            line_value([p[1], q[1], r[1]], u.x),
            line_value([p[2], q[2], r[2]], u.x),
        )
    }

    /// f, its gradient and its Hessian at cell-local point `u`, in world units
    /// for a cell of size `h`, in single precision, like the GPU's traversal
    /// (a frame finds them at every hit): one axis at a time, each line's
    /// value, slope and curvature from its power form, the three lines along
    /// x side by side in the lanes of one vector.
    #[inline]
    pub fn derivatives(&self, u: DVec3, h: DVec3) -> crate::Derivatives {
        let l = self.lane_derivatives(u.as_vec3a());
        let inv = h.recip();
        let (xy, xz, yz) = (
            f64::from(l.slope_x.y) * (inv.x * inv.y),
            f64::from(l.slope_x.z) * (inv.x * inv.z),
            f64::from(l.mixed.x) * (inv.y * inv.z),
        );
        crate::Derivatives {
            value: f64::from(l.at_x.x),
            gradient: DVec3::new(f64::from(l.slope_x.x), f64::from(l.at_x.y), f64::from(l.at_x.z)) * inv,
            hessian: glam::DMat3::from_cols_array(&[
                f64::from(l.curve_x.x) * (inv.x * inv.x),
                xy,
                xz,
                xy,
                f64::from(l.at_x.w) * (inv.y * inv.y),
                yz,
                xz,
                yz,
                f64::from(l.mixed.y) * (inv.z * inv.z),
            ]),
        }
    }

    /// The gradient and Hessian of [`Self::derivatives`] at cell-local point
    /// `u`, in world units for a cell of size `1 / inv_h`, scaled in single
    /// precision too. Always inlined, so that a caller that reads only the
    /// gradient computes only that.
    #[inline(always)]
    pub fn gradient_hessian_f32(&self, u: Vec3A, inv_h: Vec3A) -> (Vec3A, Mat3A) {
        let l = self.lane_derivatives(u);
        let gradient = Vec3A::new(l.slope_x.x, l.at_x.y, l.at_x.z) * inv_h;
        // Column a is row a, by symmetry: the second derivatives along a and
        // each axis, scaled by both cell sizes.
        let column = |d: [f32; 3], a: f32| Vec3A::from_array(d) * inv_h * a;
        let hessian = Mat3A::from_cols(
            column([l.curve_x.x, l.slope_x.y, l.slope_x.z], inv_h.x),
            column([l.slope_x.y, l.at_x.w, l.mixed.x], inv_h.y),
            column([l.slope_x.z, l.mixed.x, l.mixed.y], inv_h.z),
        );
        (gradient, hessian)
    }

    /// The derivatives of f along x of its lines at `u` (cell units): lanes
    /// (f, f_y, f_z, f_yy) of `at_x`, `slope_x` and `curve_x` (their values,
    /// first and second derivatives along x), and of `mixed` (f_yz, f_zz).
    #[inline(always)]
    fn lane_derivatives(&self, u: Vec3A) -> LaneDerivatives {
        let [ux, uy, uz] = u.to_array();
        // Along z, each y: f, f_z, f_zz.
        let (v0, v1, v2) = (self.along_z(0, uz), self.along_z(3, uz), self.along_z(6, uz));
        // Along y: f, f_y, f_yy; f_z, f_yz; f_zz.
        let [f, fy, fyy] = lanes_derivatives([v0[0], v1[0], v2[0]], uy);
        let [fz, fyz, _] = lanes_derivatives([v0[1], v1[1], v2[1]], uy);
        let [fzz, _, _] = lanes_derivatives([v0[2], v1[2], v2[2]], uy);
        // Along x, the lanes turned into vectors: (f, f_y, f_z, f_yy) and (f_yz, f_zz).
        let first = Mat4::from_cols(f, fy, fz, fyy).transpose();
        let [at_x, slope_x, curve_x] = lanes_derivatives([first.x_axis, first.y_axis, first.z_axis], ux);
        let second = Mat4::from_cols(fyz, fzz, Vec4::ZERO, Vec4::ZERO).transpose();
        let [mixed, _, _] = lanes_derivatives([second.x_axis, second.y_axis, second.z_axis], ux);
        LaneDerivatives {
            at_x,
            slope_x,
            curve_x,
            mixed,
        }
    }

    /// f, f_z and f_zz at height `z` of the three lines along z at y = `y` / 3,
    /// side by side (lane p: the line at x = p).
    #[inline(always)]
    fn along_z(&self, y: usize, z: f32) -> [Vec4; 3] {
        let c = &self.0;
        // Lane p holds the coefficient at x = p of the line (y, z) = (at / 3, at % 3).
        let across_x = |at: usize| Vec4::new(c[at], c[9 + at], c[18 + at], 0.0);
        lanes_derivatives([across_x(y), across_x(y + 1), across_x(y + 2)], z)
    }

    /// f, f_z and f_zz along each of the nine lines along z at height `z`, line
    /// (x, y) at 3 x + y ([`line_derivatives`]).
    #[inline(always)]
    fn lines_along_z(&self, z: f64) -> [[f64; 3]; 9] {
        let c = self.to_f64();
        let line = |at: usize| line_derivatives([c[at], c[at + 1], c[at + 2]], z);
        [
            line(0),
            line(3),
            line(6),
            line(9),
            line(12),
            line(15),
            line(18),
            line(21),
            line(24),
        ]
    }

    /// The smallest and largest control value: a conservative range of f over the cell.
    pub fn range(&self) -> (f32, f32) {
        self.0.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        })
    }

    /// Whether the convex-hull test allows a zero in the cell: false only when all
    /// 27 control values have the same strict sign.
    pub fn may_contain_zero(&self) -> bool {
        let (lo, hi) = self.range();
        lo <= 0.0 && hi >= 0.0
    }

    /// The monomial form of the same polynomial.
    pub fn to_monomial(&self) -> MonomialCell {
        MonomialCell(tensor_map(&self.to_f64(), bernstein_to_monomial).map(|v| v as f32))
    }
}

/// A cell's Bernstein control values, line by line along x: the values at x
/// = 0, 1, 2 of the line (y, z) at `3 * (3 y + z)`, then one of padding, so
/// that each line loads as one vector whose first three lanes are the three
/// lines along x at that (y, z) ([`BernsteinCell::laned`]).
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
pub struct LanedCell(pub [f32; 28]);

impl LanedCell {
    /// f at local coordinates u, in single precision: one axis at a time, each
    /// line in power form ([`BernsteinCell::derivatives`]), the three lines
    /// along x side by side in the lanes of one vector.
    #[inline]
    pub fn eval_f32(&self, u: [f32; 3]) -> f32 {
        // Lane 3 holds the next line's first value: computed with, never read.
        let line = |at: usize| Vec4::from_slice(&self.0[3 * at..3 * at + 4]);
        let along_z = |y: usize| lanes_derivatives([line(y), line(y + 1), line(y + 2)], u[2])[0];
        let f = lanes_derivatives([along_z(0), along_z(3), along_z(6)], u[1])[0];
        let d0 = f.y - f.x;
        let e = (f.z - f.y) - d0;
        f.x + u[0] * (2.0 * d0 + u[0] * e)
    }
}

/// [`BernsteinCell::lane_derivatives`]' lanes.
struct LaneDerivatives {
    at_x: Vec4,
    slope_x: Vec4,
    curve_x: Vec4,
    mixed: Vec4,
}

/// The monomial coefficients alpha^(p,q,r) of u^p v^q w^r (the paper's eq. (3),
/// in cell-local coordinates).
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct MonomialCell(pub [f32; 27]);

impl MonomialCell {
    /// f at local coordinates u, by Horner's rule in single precision.
    pub fn eval_f32(&self, u: [f32; 3]) -> f32 {
        let a = &self.0;
        let line = |p: usize, q: usize| {
            let i = p * 9 + q * 3;
            a[i] + u[2] * (a[i + 1] + u[2] * a[i + 2])
        };
        let plane = |p: usize| line(p, 0) + u[1] * (line(p, 1) + u[1] * line(p, 2));
        plane(0) + u[0] * (plane(1) + u[0] * plane(2))
    }

    /// f at local coordinates u, in double precision.
    pub fn eval(&self, u: DVec3) -> f64 {
        let p = |t: f64| [1.0, t, t * t];
        contract(&self.0.map(f64::from), p(u.x), p(u.y), p(u.z))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::basis::segment_weights;
    use proptest::prelude::*;

    fn direct(c: &[f64; 27], u: DVec3) -> f64 {
        contract(c, segment_weights(u.x), segment_weights(u.y), segment_weights(u.z))
    }

    /// Quadratic Bernstein basis at u.
    fn bernstein3(u: f64) -> [f64; 3] {
        let v = 1.0 - u;
        [v * v, 2.0 * u * v, u * u]
    }

    proptest! {
        #[test]
        fn forms_agree_with_the_spline(
            c in proptest::array::uniform27(-3.0f64..3.0),
            u in proptest::array::uniform3(0.0f64..=1.0),
        ) {
            let u = DVec3::from_array(u);
            let want = direct(&c, u);
            let bern = BernsteinCell::from_bspline(&c);
            prop_assert!((bern.eval(u) - want).abs() < 1e-5);
            prop_assert!((bern.to_monomial().eval(u) - want).abs() < 1e-5);
            prop_assert!((f64::from(bern.eval_f32(u.as_vec3().to_array())) - want).abs() < 1e-5);
            prop_assert!((f64::from(bern.to_monomial().eval_f32(u.as_vec3().to_array())) - want).abs() < 1e-4);
        }

        /// The power form along each axis is the Bernstein sum, to rounding.
        #[test]
        fn the_value_is_the_bernstein_sum(
            c in proptest::array::uniform27(-3.0f32..3.0),
            u in proptest::array::uniform3(0.0f64..=1.0),
        ) {
            let cell = BernsteinCell(c);
            let u = DVec3::from_array(u);
            let want = contract(&cell.to_f64(), bernstein3(u.x), bernstein3(u.y), bernstein3(u.z));
            prop_assert!((cell.eval(u) - want).abs() < 1e-13, "{} {}", cell.eval(u), want);
            // The derivatives' value, in single precision.
            prop_assert!((cell.derivatives(u, DVec3::ONE).value - want).abs() < 1e-5);
        }

        #[test]
        fn gradient_matches_finite_differences(
            c in proptest::array::uniform27(-3.0f64..3.0),
            u in proptest::array::uniform3(0.01f64..0.99),
        ) {
            let bern = BernsteinCell::from_bspline(&c);
            let u = DVec3::from_array(u);
            let g = bern.gradient_local(u);
            let e = 1e-5;
            for axis in 0..3 {
                let mut d = DVec3::ZERO;
                d[axis] = e;
                let fd = (bern.eval(u + d) - bern.eval(u - d)) / (2.0 * e);
                prop_assert!((fd - g[axis]).abs() < 1e-5, "axis {} fd {} g {}", axis, fd, g[axis]);
            }
        }

        /// The Bernstein form's derivatives are the B-spline form's
        /// (`Spline::local_derivatives`' tensor), in a cell of uneven size.
        #[test]
        fn derivatives_match_the_bspline_forms(
            c in proptest::array::uniform27(-3.0f64..3.0),
            u in proptest::array::uniform3(0.0f64..=1.0),
        ) {
            let u = DVec3::from_array(u);
            let h = DVec3::new(0.5, 0.25, 2.0);
            let kinds = |u: f64| [
                segment_weights(u),
                crate::basis::segment_weight_derivatives(u),
                [1.0, -2.0, 1.0],
            ];
            let want = crate::Derivatives::of_tensor(&c, [kinds(u.x), kinds(u.y), kinds(u.z)], h);
            let got = BernsteinCell::from_bspline(&c).derivatives(u, h);
            // The Bernstein coefficients are f32.
            prop_assert!((got.value - want.value).abs() < 1e-5);
            prop_assert!((got.gradient - want.gradient).abs().max_element() < 1e-4);
            for (g, w) in got.hessian.to_cols_array().iter().zip(want.hessian.to_cols_array()) {
                prop_assert!((g - w).abs() < 1e-3, "{} {}", g, w);
            }
            // In single precision, against the double one's.
            prop_assert!((got.gradient * h - BernsteinCell::from_bspline(&c).gradient_local(u)).abs().max_element() < 1e-5);
            // Scaled in single precision: the same derivatives to its rounding.
            let cell = BernsteinCell::from_bspline(&c);
            let inv_h = h.recip().as_vec3a();
            let (gradient, hessian) = cell.gradient_hessian_f32(u.as_vec3a(), inv_h);
            let close = |a: f64, b: f64| (a - b).abs() <= 1e-6 * (1.0 + b.abs());
            for (a, b) in gradient.to_array().iter().zip(got.gradient.to_array()) {
                prop_assert!(close(f64::from(*a), b), "{} {}", a, b);
            }
            for (a, b) in hessian.to_cols_array().iter().zip(got.hessian.to_cols_array()) {
                prop_assert!(close(f64::from(*a), b), "{} {}", a, b);
            }
        }

        #[test]
        fn range_bounds_the_values(
            c in proptest::array::uniform27(-3.0f64..3.0),
            u in proptest::array::uniform3(0.0f64..=1.0),
        ) {
            let bern = BernsteinCell::from_bspline(&c);
            let (lo, hi) = bern.range();
            let v = bern.eval(DVec3::from_array(u));
            prop_assert!(v >= f64::from(lo) - 1e-6 && v <= f64::from(hi) + 1e-6);
        }
    }

    #[test]
    fn corners_interpolate_the_corner_control_values() {
        let c: [f64; 27] = std::array::from_fn(|i| (i as f64).sin());
        let bern = BernsteinCell::from_bspline(&c);
        assert!((bern.eval(DVec3::ZERO) - f64::from(bern.0[0])).abs() < 1e-7);
        assert!((bern.eval(DVec3::ONE) - f64::from(bern.0[26])).abs() < 1e-7);
        assert!((bern.eval(DVec3::X) - f64::from(bern.0[18])).abs() < 1e-7);
    }
}
