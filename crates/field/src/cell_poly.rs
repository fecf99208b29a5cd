//! The polynomial of one cell in cell-local coordinates u in [0, 1]^3.
//!
//! Both forms store 27 values at index `p * 9 + q * 3 + r`, p along x, q along
//! y, r along z.

use glam::DVec3;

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

/// Quadratic Bernstein basis at u.
fn bernstein3(u: f64) -> [f64; 3] {
    let v = 1.0 - u;
    [v * v, 2.0 * u * v, u * u]
}

/// Derivative of the quadratic Bernstein basis at u.
fn bernstein3_derivative(u: f64) -> [f64; 3] {
    [-2.0 * (1.0 - u), 2.0 - 4.0 * u, 2.0 * u]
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

    /// f at local coordinates u, in double precision.
    pub fn eval(&self, u: DVec3) -> f64 {
        contract(&self.to_f64(), bernstein3(u.x), bernstein3(u.y), bernstein3(u.z))
    }

    /// f at local coordinates u, in single precision as a shader computes it.
    pub fn eval_f32(&self, u: [f32; 3]) -> f32 {
        let b = |t: f32| {
            let s = 1.0 - t;
            [s * s, 2.0 * t * s, t * t]
        };
        let (wx, wy, wz) = (b(u[0]), b(u[1]), b(u[2]));
        let mut sum = 0.0f32;
        for (x, plane) in wx.iter().zip(self.0.chunks_exact(9)) {
            for (y, row) in wy.iter().zip(plane.chunks_exact(3)) {
                sum += x * y * (wz[0] * row[0] + wz[1] * row[1] + wz[2] * row[2]);
            }
        }
        sum
    }

    /// The gradient of f with respect to the local coordinates u.
    pub fn gradient_local(&self, u: DVec3) -> DVec3 {
        let c = self.to_f64();
        let (bx, by, bz) = (bernstein3(u.x), bernstein3(u.y), bernstein3(u.z));
        let (dx, dy, dz) = (
            bernstein3_derivative(u.x),
            bernstein3_derivative(u.y),
            bernstein3_derivative(u.z),
        );
        DVec3::new(
            contract(&c, dx, by, bz),
            contract(&c, bx, dy, bz),
            contract(&c, bx, by, dz),
        )
    }

    /// f, its gradient and its Hessian at cell-local point `u`, in world units
    /// for a cell of size `h`.
    pub fn derivatives(&self, u: DVec3, h: DVec3) -> crate::Derivatives {
        // Each basis function's second derivative is (2, -4, 2).
        let kinds = |u: f64| [bernstein3(u), bernstein3_derivative(u), [2.0, -4.0, 2.0]];
        crate::Derivatives::of_tensor(&self.to_f64(), [kinds(u.x), kinds(u.y), kinds(u.z)], h)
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
            prop_assert!((got.gradient * h - BernsteinCell::from_bspline(&c).gradient_local(u)).abs().max_element() < 1e-9);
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
