//! The tri-quadratic B-spline: a grid plus its coefficients.

use glam::DVec3;

use crate::basis::{segment_weight_derivatives, segment_weights};
use crate::{BernsteinCell, CoefficientBricks, FieldError, Grid};

/// f(x) = sum c_ijk b(tx - i) b(ty - j) b(tz - k) over a grid of cells.
#[derive(Debug, Clone, PartialEq)]
pub struct Spline {
    grid: Grid,
    coefficients: CoefficientBricks,
}

impl Spline {
    /// A spline from its grid and coefficients; the coefficients' extent must be
    /// the grid's dims plus two.
    pub fn new(grid: Grid, coefficients: CoefficientBricks) -> Result<Self, FieldError> {
        let want = grid.dims.map(|n| n + 2);
        if coefficients.extent() != want {
            return Err(FieldError::bad_parameter(
                "coefficients",
                format!(
                    "extent {:?} does not match grid dims {:?} plus 2",
                    coefficients.extent(),
                    grid.dims
                ),
            ));
        }
        Ok(Self { grid, coefficients })
    }

    /// The grid.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// The coefficients.
    pub fn coefficients(&self) -> &CoefficientBricks {
        &self.coefficients
    }

    /// The 27 B-spline coefficients that act on cell `cell`, or `None` where the
    /// field stores none (outside a band-limited field's band).
    pub fn cell_bspline(&self, cell: [u32; 3]) -> Option<[f64; 27]> {
        let mut c = [0.0; 27];
        for (n, value) in c.iter_mut().enumerate() {
            let a = [
                i64::from(cell[0]) + (n / 9) as i64,
                i64::from(cell[1]) + (n / 3 % 3) as i64,
                i64::from(cell[2]) + (n % 3) as i64,
            ];
            let v = self.coefficients.get(a);
            if v.is_nan() {
                return None;
            }
            *value = f64::from(v);
        }
        Some(c)
    }

    /// The cell-local Bernstein form of cell `cell`.
    pub fn cell_bernstein(&self, cell: [u32; 3]) -> Option<BernsteinCell> {
        self.cell_bspline(cell).map(|c| BernsteinCell::from_bspline(&c))
    }

    /// f(x), or `None` outside the domain or where no coefficients are stored.
    pub fn eval(&self, x: DVec3) -> Option<f64> {
        let (cell, u) = self.grid.locate(x)?;
        let c = self.cell_bspline(cell)?;
        let w = [segment_weights(u.x), segment_weights(u.y), segment_weights(u.z)];
        Some(weighted_sum(&c, w))
    }

    /// The analytic gradient of f at x (world units).
    pub fn gradient(&self, x: DVec3) -> Option<DVec3> {
        let (cell, u) = self.grid.locate(x)?;
        let c = self.cell_bspline(cell)?;
        let w = [segment_weights(u.x), segment_weights(u.y), segment_weights(u.z)];
        let d = [
            segment_weight_derivatives(u.x),
            segment_weight_derivatives(u.y),
            segment_weight_derivatives(u.z),
        ];
        let g = DVec3::new(
            weighted_sum(&c, [d[0], w[1], w[2]]),
            weighted_sum(&c, [w[0], d[1], w[2]]),
            weighted_sum(&c, [w[0], w[1], d[2]]),
        );
        Some(g / self.grid.h)
    }
}

fn weighted_sum(c: &[f64; 27], w: [[f64; 3]; 3]) -> f64 {
    let mut sum = 0.0;
    for (n, &v) in c.iter().enumerate() {
        sum += w[0][n / 9] * w[1][n / 3 % 3] * w[2][n % 3] * v;
    }
    sum
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bspline_basis;
    use proptest::prelude::*;

    fn random_spline(dims: [u32; 3], seed: u64) -> Spline {
        crate::test_util::random_spline(dims, DVec3::new(-1.0, 0.5, 2.0), DVec3::new(1.0, 2.0, 3.5), 0.0, seed)
    }

    /// The formula of the issue, summed over every coefficient.
    fn by_definition(s: &Spline, x: DVec3) -> f64 {
        let t = s.grid().to_grid(x);
        let e = s.coefficients().extent();
        let mut sum = 0.0;
        for a in 0..e[0] as i64 {
            for b in 0..e[1] as i64 {
                for c in 0..e[2] as i64 {
                    let w = bspline_basis(t.x - (a - 1) as f64)
                        * bspline_basis(t.y - (b - 1) as f64)
                        * bspline_basis(t.z - (c - 1) as f64);
                    if w != 0.0 {
                        sum += w * f64::from(s.coefficients().get([a, b, c]));
                    }
                }
            }
        }
        sum
    }

    proptest! {
        #[test]
        fn eval_matches_the_definition(x in 0.0f64..1.0, y in 0.0f64..1.0, z in 0.0f64..1.0) {
            let s = random_spline([5, 4, 3], 7);
            let p = s.grid().min + DVec3::new(x, y, z) * (s.grid().max() - s.grid().min) * 0.999999;
            let got = s.eval(p).unwrap();
            prop_assert!((got - by_definition(&s, p)).abs() < 1e-12);
        }

        #[test]
        fn gradient_matches_finite_differences(x in 0.05f64..0.95, y in 0.05f64..0.95, z in 0.05f64..0.95) {
            let s = random_spline([6, 5, 4], 3);
            let p = s.grid().min + DVec3::new(x, y, z) * (s.grid().max() - s.grid().min);
            let g = s.gradient(p).unwrap();
            let e = 1e-6;
            for axis in 0..3 {
                let mut d = DVec3::ZERO;
                d[axis] = e;
                let fd = (by_definition(&s, p + d) - by_definition(&s, p - d)) / (2.0 * e);
                prop_assert!((fd - g[axis]).abs() < 1e-4 * (1.0 + g[axis].abs()), "axis {} fd {} g {}", axis, fd, g[axis]);
            }
        }
    }

    #[test]
    fn outside_the_domain_is_none() {
        let s = random_spline([2, 2, 2], 1);
        assert!(s.eval(DVec3::new(-2.0, 1.0, 2.5)).is_none());
    }
}
