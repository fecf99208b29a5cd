//! The tri-quadratic B-spline: a grid plus its coefficients.

use std::sync::OnceLock;

use glam::{DMat3, DVec3};

use crate::basis::{segment_weight_derivatives, segment_weights};
use crate::sides::Sides;
use crate::{BernsteinCell, CoefficientBricks, FieldError, Grid};

/// f(x) = sum c_ijk b(tx - i) b(ty - j) b(tz - k) over a grid of cells.
#[derive(Debug, Clone)]
pub struct Spline {
    grid: Grid,
    coefficients: CoefficientBricks,
    /// Built on the first [`Spline::is_inside`]; `None` where the table does
    /// not fit the host's memory.
    sides: OnceLock<Option<Sides>>,
    /// Found on the first [`Spline::stores_whole_bricks`] (a level set
    /// keeps it: shifting leaves the missing coefficients missing).
    complete: OnceLock<bool>,
}

impl PartialEq for Spline {
    fn eq(&self, other: &Self) -> bool {
        self.grid == other.grid && self.coefficients == other.coefficients
    }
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
        Ok(Self {
            grid,
            coefficients,
            sides: OnceLock::new(),
            complete: OnceLock::new(),
        })
    }

    /// f - `iso`: its zero set is the level set f = `iso` of this field, inside
    /// where f > `iso`, with the same gradient and normals. Each coefficient is
    /// shifted (the basis sums to one) and rounded to f32 once. A band-limited
    /// field stores coefficients only near its zero level, so its other levels
    /// exist only within that band; a volume's are everywhere.
    pub fn level_set(&self, iso: f64) -> Spline {
        self.clone().into_level_set(iso)
    }

    /// [`Spline::level_set`] of a spline it takes, shifted in place: no second
    /// copy of the coefficients.
    pub fn into_level_set(mut self, iso: f64) -> Spline {
        self.coefficients.shift(iso);
        self.sides = OnceLock::new();
        self
    }

    /// Whether each stored brick stores every one of its coefficients (in the
    /// extent): a volume's field, or a band-limited fit of whole bricks, but
    /// not a point cloud's fit, which leaves out coefficients far from its
    /// points inside a brick. Found once, in one pass.
    pub fn stores_whole_bricks(&self) -> bool {
        *self.complete.get_or_init(|| {
            let stored = rayon::iter::ParallelIterator::count(self.coefficients.par_stored_values());
            stored as u64 == self.coefficients.stored_coefficients()
        })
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
        // One brick lookup per brick the 3^3 block touches (at most 8).
        let mut block = [0.0f32; 27];
        self.coefficients.gather(cell.map(i64::from), 3, &mut block);
        if block.iter().any(|v| v.is_nan()) {
            return None;
        }
        Some(block.map(f64::from))
    }

    /// The cell-local Bernstein form of cell `cell`.
    pub fn cell_bernstein(&self, cell: [u32; 3]) -> Option<BernsteinCell> {
        self.cell_bspline(cell).map(|c| BernsteinCell::from_bspline(&c))
    }

    /// f(x), or `None` outside the domain or where no coefficients are stored.
    pub fn eval(&self, x: DVec3) -> Option<f64> {
        let (cell, u) = self.grid.locate(x)?;
        Some(Self::local_value(&self.cell_bspline(cell)?, u))
    }

    /// f at local point `u` (0..1 on each axis) of the cell whose 27
    /// B-spline coefficients are `c` ([`Spline::cell_bspline`]).
    pub fn local_value(c: &[f64; 27], u: DVec3) -> f64 {
        weighted_sum(c, [segment_weights(u.x), segment_weights(u.y), segment_weights(u.z)])
    }

    /// Whether f(x) >= 0 (inside), or `None` outside the domain: from f where
    /// the coefficients of x's cell are stored, else from its central
    /// coefficient: its sign where stored, else the side found for it once,
    /// on the first call, by a flood fill from the stored coefficients (over
    /// the coefficients a stored brick leaves out, and over the bricks not
    /// stored, beyond the band, from the stored bricks' faces).
    pub fn is_inside(&self, x: DVec3) -> Option<bool> {
        self.inside_cursor().is_inside(x)
    }

    /// The one side of f = 0 that the whole world box `lo..=hi` (clamped to
    /// the domain) lies on, where the bricks of the coefficients acting on it
    /// all lie on that side: bricks beyond the stored band, and stored bricks
    /// whose coefficients share one sign (the basis is positive, so f shares
    /// it). `None` where they do not (the box may hold the surface).
    pub fn side_of_box(&self, lo: DVec3, hi: DVec3) -> Option<bool> {
        let sides = self.sides()?;
        let last = self.grid.dims.map(|n| f64::from(n - 1));
        let cell = |x: DVec3| {
            let t = self.grid.to_grid(x);
            [0, 1, 2].map(|a| t[a].floor().clamp(0.0, last[a]) as u32)
        };
        if !(lo.is_finite() && hi.is_finite()) {
            return None;
        }
        // One cell more on each side: a point of the box may round into the next.
        let (a, b) = (cell(lo), cell(hi));
        let d = self.grid.dims;
        sides.side_of(
            a.map(|v| v.saturating_sub(1)),
            [0, 1, 2].map(|k| (b[k] + 3).min(d[k] + 1)),
        )
    }

    /// The table of the bricks' sides, built on the first call (`None`, with a
    /// warning logged, where it does not fit the host's memory).
    fn sides(&self) -> Option<&Sides> {
        self.sides
            .get_or_init(|| {
                Sides::new(&self.coefficients)
                    .inspect_err(|e| log::warn!("no side of f = 0 beyond the band: {e}"))
                    .ok()
            })
            .as_ref()
    }

    /// [`Spline::is_inside`] for many points in turn, each cell's coefficients
    /// fetched once for a run of points in it.
    pub fn inside_cursor(&self) -> InsideCursor<'_> {
        InsideCursor {
            spline: self,
            sides: self.sides(),
            cell: None,
            side: CellSide::Uniform(false),
        }
    }

    /// The analytic gradient of f at x (world units).
    pub fn gradient(&self, x: DVec3) -> Option<DVec3> {
        let (cell, u) = self.grid.locate(x)?;
        Some(self.local_derivatives(&self.cell_bspline(cell)?, u).gradient)
    }

    /// The analytic Hessian of f at x (world units), rows and columns x, y, z:
    /// constant along each axis inside a cell, where the quadratic pieces have
    /// constant second derivatives.
    pub fn hessian(&self, x: DVec3) -> Option<DMat3> {
        let (cell, u) = self.grid.locate(x)?;
        Some(self.local_derivatives(&self.cell_bspline(cell)?, u).hessian)
    }

    /// f, its gradient and its Hessian (world units) at local point `u`
    /// (0..1 on each axis) of the cell whose 27 B-spline coefficients are
    /// `c` ([`Spline::cell_bspline`]): for callers that evaluate many points of
    /// one cell with its coefficients fetched once.
    pub fn local_derivatives(&self, c: &[f64; 27], u: DVec3) -> Derivatives {
        let kinds = |u: f64| [segment_weights(u), segment_weight_derivatives(u), [1.0, -2.0, 1.0]];
        // Each weight's second derivative in u is (1, -2, 1).
        Derivatives::of_tensor(c, [kinds(u.x), kinds(u.y), kinds(u.z)], self.grid.h)
    }
}

/// [`Spline::is_inside`] with the last cell's coefficients kept
/// ([`Spline::inside_cursor`]).
pub struct InsideCursor<'a> {
    spline: &'a Spline,
    sides: Option<&'a Sides>,
    cell: Option<[u32; 3]>,
    side: CellSide,
}

/// What decides the side of the points of one cell.
#[allow(clippy::large_enum_variant, reason = "one per cursor, kept in place")]
enum CellSide {
    /// Its 27 B-spline coefficients.
    Coefficients([f64; 27]),
    /// One side for the whole cell (its coefficients are not all stored).
    Uniform(bool),
    /// Not known: beyond the band, without the side table.
    Unknown,
}

impl InsideCursor<'_> {
    /// Whether f(x) >= 0, or `None` outside the domain, or beyond the band
    /// where the side table did not fit ([`Spline::is_inside`]).
    pub fn is_inside(&mut self, x: DVec3) -> Option<bool> {
        let (cell, u) = self.spline.grid.locate(x)?;
        if self.cell != Some(cell) {
            self.cell = Some(cell);
            self.side = match self.sides {
                Some(sides) => self.cell_side(sides, cell),
                None => match self.spline.cell_bspline(cell) {
                    Some(c) => CellSide::Coefficients(c),
                    None => CellSide::Unknown,
                },
            };
        }
        match &self.side {
            CellSide::Uniform(inside) => Some(*inside),
            CellSide::Coefficients(c) => {
                let w = [segment_weights(u.x), segment_weights(u.y), segment_weights(u.z)];
                Some(weighted_sum(c, w) >= 0.0)
            }
            CellSide::Unknown => None,
        }
    }

    /// The cell's coefficients, or where they are not all stored, its central
    /// coefficient's sign, else its brick's side; one side too where all 27
    /// coefficients share their sign (the basis is positive).
    fn cell_side(&self, sides: &Sides, cell: [u32; 3]) -> CellSide {
        let Some(c) = self.spline.cell_bspline(cell) else {
            // Not all stored: its central coefficient's side.
            let inside = match sides.coefficient(&self.spline.coefficients, cell.map(|v| v + 1)) {
                Ok(v) => v >= 0.0,
                Err(inside) => inside,
            };
            return CellSide::Uniform(inside);
        };
        match (c.iter().any(|&v| v >= 0.0), c.iter().any(|&v| v < 0.0)) {
            (true, true) => CellSide::Coefficients(c),
            (inside, _) => CellSide::Uniform(inside),
        }
    }
}

/// f and its first and second derivatives at a point ([`Spline::local_derivatives`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Derivatives {
    /// f.
    pub value: f64,
    /// Its gradient, world units.
    pub gradient: DVec3,
    /// Its Hessian, world units (symmetric).
    pub hessian: DMat3,
}

impl Derivatives {
    /// The derivatives of the tensor-product polynomial with the 27 values
    /// `c` (index `(x * 3 + y) * 3 + z`) whose basis along axis a has the
    /// values, first and second derivatives `kinds[a]` at the point, in a
    /// cell of size `h`: one axis contracted at a time.
    pub(crate) fn of_tensor(c: &[f64; 27], kinds: [[[f64; 3]; 3]; 3], h: DVec3) -> Self {
        let [kx, ky, kz] = kinds;
        let dot3 = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        // along_z[i][j][r]: c's line (i, j) weighted by the r-th derivative along z.
        let mut along_z = [[[0.0; 3]; 3]; 3];
        for (i, plane) in along_z.iter_mut().enumerate() {
            for (j, line) in plane.iter_mut().enumerate() {
                let at = i * 9 + j * 3;
                let values = [c[at], c[at + 1], c[at + 2]];
                *line = [dot3(values, kz[0]), dot3(values, kz[1]), dot3(values, kz[2])];
            }
        }
        // along_y[i][q][r]: then by the q-th along y.
        let mut along_y = [[[0.0; 3]; 3]; 3];
        for (plane, z) in along_y.iter_mut().zip(&along_z) {
            for (q, line) in plane.iter_mut().enumerate() {
                for (r, v) in line.iter_mut().enumerate() {
                    *v = dot3([z[0][r], z[1][r], z[2][r]], ky[q]);
                }
            }
        }
        // t(p, q, r): c weighted by the p-th, q-th and r-th derivatives along x, y and z.
        let t = |p: usize, q: usize, r: usize| dot3([along_y[0][q][r], along_y[1][q][r], along_y[2][q][r]], kx[p]);
        let (xy, xz, yz) = (
            t(1, 1, 0) / (h.x * h.y),
            t(1, 0, 1) / (h.x * h.z),
            t(0, 1, 1) / (h.y * h.z),
        );
        Self {
            value: t(0, 0, 0),
            gradient: DVec3::new(t(1, 0, 0), t(0, 1, 0), t(0, 0, 1)) / h,
            hessian: DMat3::from_cols_array(&[
                t(2, 0, 0) / (h.x * h.x),
                xy,
                xz,
                xy,
                t(0, 2, 0) / (h.y * h.y),
                yz,
                xz,
                yz,
                t(0, 0, 2) / (h.z * h.z),
            ]),
        }
    }
}

fn weighted_sum(c: &[f64; 27], w: [[f64; 3]; 3]) -> f64 {
    // One axis at a time: z along each line, then y, then x.
    let dot3 = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let line = |at: usize| dot3([c[at], c[at + 1], c[at + 2]], w[2]);
    let plane = |at: usize| dot3([line(at), line(at + 3), line(at + 6)], w[1]);
    dot3([plane(0), plane(9), plane(18)], w[0])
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

        #[test]
        fn hessian_matches_finite_differences_of_the_gradient(x in 0.05f64..0.95, y in 0.05f64..0.95, z in 0.05f64..0.95) {
            let s = random_spline([6, 5, 4], 5);
            let p = s.grid().min + DVec3::new(x, y, z) * (s.grid().max() - s.grid().min);
            let (_, u) = s.grid().locate(p).unwrap();
            // Central differences straddling a cell face would average two cells' pieces.
            prop_assume!(u.min_element() > 1e-3 && u.max_element() < 1.0 - 1e-3);
            let h = s.hessian(p).unwrap();
            let (cell, u) = s.grid().locate(p).unwrap();
            let all = s.local_derivatives(&s.cell_bspline(cell).unwrap(), u);
            prop_assert!((all.value - by_definition(&s, p)).abs() < 1e-12);
            let e = 1e-7;
            for axis in 0..3 {
                let mut d = DVec3::ZERO;
                d[axis] = e;
                let fd = (s.gradient(p + d).unwrap() - s.gradient(p - d).unwrap()) / (2.0 * e);
                let column = h.col(axis);
                prop_assert!((fd - column).abs().max_element() < 1e-5 * (1.0 + column.abs().max_element()), "axis {} fd {} h {}", axis, fd, column);
            }
            prop_assert!((h - h.transpose()).abs().to_cols_array().iter().all(|&v| v < 1e-9), "symmetric");
        }
    }

    #[test]
    fn outside_the_domain_is_none() {
        let s = random_spline([2, 2, 2], 1);
        assert!(s.eval(DVec3::new(-2.0, 1.0, 2.5)).is_none());
    }
}

#[cfg(test)]
mod level_set_tests {
    use super::*;
    use crate::{ActiveSearch, NoProgress, Volume, fit_volume};
    use proptest::prelude::*;

    fn volume(n: u32, values: &[f64]) -> Spline {
        let data: Vec<f32> = (0..n * n * n)
            .map(|i| values[i as usize % values.len()] as f32)
            .collect();
        let volume = Volume { dims: [n; 3], data };
        fit_volume(
            &volume,
            Grid::new([n; 3], DVec3::ZERO, DVec3::splat(f64::from(n))).unwrap(),
        )
        .unwrap()
    }

    proptest! {
        #[test]
        fn the_cells_active_for_c_are_those_whose_control_values_straddle_c(
            values in prop::collection::vec(-1.0f64..1.0, 7..40),
            c in -0.8f64..0.8,
        ) {
            let spline = volume(6, &values);
            let level = spline.level_set(c);
            let active = level.active_cells(ActiveSearch::Exact, &NoProgress);
            let mut expected = Vec::new();
            let g = spline.grid().dims;
            for k in 0..g[2] {
                for j in 0..g[1] {
                    for i in 0..g[0] {
                        // Straddling c: the shifted field's control values, directly...
                        let shifted = level.cell_bernstein([i, j, k]).unwrap();
                        if shifted.may_contain_zero() {
                            expected.push([i, j, k]);
                        }
                        // ...which agree with the unshifted field's range about c but
                        // within f32 rounding of the shift.
                        let (lo, hi) = spline.cell_bernstein([i, j, k]).unwrap().range();
                        let (lo, hi) = (f64::from(lo), f64::from(hi));
                        if lo < c - 1e-5 && hi > c + 1e-5 {
                            prop_assert!(shifted.may_contain_zero(), "{:?}", [i, j, k]);
                        }
                        if lo > c + 1e-5 || hi < c - 1e-5 {
                            prop_assert!(!shifted.may_contain_zero(), "{:?}", [i, j, k]);
                        }
                    }
                }
            }
            let mut found: Vec<[u32; 3]> = (0..active.len()).map(|n| active.cell_index(n)).collect();
            found.sort_unstable();
            expected.sort_unstable();
            prop_assert_eq!(found, expected);
            // And the field is f - c everywhere.
            let x = DVec3::new(2.3, 3.1, 4.7);
            prop_assert!((level.eval(x).unwrap() - (spline.eval(x).unwrap() - c)).abs() < 1e-5);
        }
    }

    #[test]
    fn a_level_outside_the_values_has_no_active_cell() {
        let spline = volume(5, &[0.1, 0.5, -0.3]);
        assert!(
            spline
                .level_set(10.0)
                .active_cells(ActiveSearch::Exact, &NoProgress)
                .is_empty()
        );
        assert!(
            spline
                .level_set(-10.0)
                .active_cells(ActiveSearch::Exact, &NoProgress)
                .is_empty()
        );
    }
}
