//! The `points` fit of an oriented point cloud: least squares on the spline's
//! coefficients in a band around the points, in the manner of Smooth Signed
//! Distance (Calakos & Taubin 2011), solved matrix-free by conjugate gradients.
//!
//! In cell units (x = grid coordinates, f in cells) it minimizes
//!
//! E(c) = sum_i w_i (a f(p_i)^2 + b |grad f(p_i) + n_i|^2) + s sum_cells int_cell |Hess f|_F^2,
//!
//! where n_i is the outward unit normal (f is positive inside, so its gradient
//! points inward), w_i = 1 / (points in p_i's cell) so that each occupied cell
//! weighs the same whatever the sampling density, and the Hessian energy is
//! integrated exactly over every band cell. a, b and s are
//! [`PointsFitOptions::point_weight`], `normal_weight` and `smoothness_weight`.
//! The unknowns are the coefficients that act on band cells: the cells within
//! `band_cells` (Chebyshev distance) of a cell holding a point. The result is
//! scaled to world units (f = signed distance near the points).

use std::collections::HashMap;

use glam::DVec3;
use rayon::prelude::*;
use rstar::RTree;
use rstar::primitives::GeomWithData;

use crate::basis::{segment_weight_derivatives, segment_weights};
use crate::{BRICK_EDGE_COEFFICIENTS, CoefficientBricks, FieldError, Grid, Progress, Spline};

/// The weights and the solver's limits of the points fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointsFitOptions {
    /// Weight of f = 0 at the points.
    pub point_weight: f64,
    /// Weight of grad f = -normal at the points.
    pub normal_weight: f64,
    /// Weight of the Hessian energy per cell.
    pub smoothness_weight: f64,
    /// Band half-width in cells around the cells that hold points.
    pub band_cells: u32,
    /// Conjugate-gradient iterations at most.
    pub max_iterations: u32,
    /// Stop when the preconditioned residual falls below this fraction of the first.
    pub tolerance: f64,
}

impl Default for PointsFitOptions {
    fn default() -> Self {
        Self {
            point_weight: 1.0,
            normal_weight: 0.25,
            smoothness_weight: 0.05,
            band_cells: 3,
            max_iterations: 400,
            tolerance: 1e-5,
        }
    }
}

/// How the solve went.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Convergence {
    /// Coefficients solved for.
    pub unknowns: usize,
    /// Points used (inside the domain, with a non-zero normal).
    pub points_used: usize,
    /// Iterations run.
    pub iterations: u32,
    /// Final residual norm relative to the first.
    pub relative_residual: f64,
    /// Whether the tolerance was reached.
    pub converged: bool,
}

/// One point's row of the least-squares system.
struct PointRow {
    cell: u32,
    weight: f64,
    value: [f64; 27],
    gradient: [[f64; 27]; 3],
    normal: DVec3,
}

/// The unknowns and the rows that act on them.
struct System {
    /// Storage index keys of the unknowns, sorted.
    keys: Vec<u64>,
    /// The 27 unknowns of each band cell.
    cells: Vec<[u32; 27]>,
    points: Vec<PointRow>,
    options: PointsFitOptions,
    hessian: [[f64; 27]; 27],
}

/// Fits an oriented point cloud on `grid` (see the module docs for the energy).
pub fn fit_points(
    positions: &[DVec3],
    normals: &[DVec3],
    grid: Grid,
    options: &PointsFitOptions,
    progress: &dyn Progress,
) -> Result<(Spline, Convergence), FieldError> {
    check_options(options)?;
    if positions.len() != normals.len() {
        return Err(FieldError::bad_parameter(
            "normals",
            format!(
                "{} normals for {} points; expected one each",
                normals.len(),
                positions.len()
            ),
        ));
    }
    progress.start("building the points fit's band", 1);
    let system = System::new(positions, normals, &grid, options)?;
    progress.finish();
    let initial = initial_guess(&system, positions, normals, &grid);
    let (solution, mut convergence) = system.solve(initial, progress);
    convergence.points_used = system.points.len();
    let spline = to_spline(&system.keys, &solution, grid)?;
    Ok((spline, convergence))
}

fn check_options(o: &PointsFitOptions) -> Result<(), FieldError> {
    let weights = [o.point_weight, o.normal_weight, o.smoothness_weight];
    if weights.iter().any(|w| !(w.is_finite() && *w >= 0.0)) || o.point_weight == 0.0 {
        return Err(FieldError::bad_parameter(
            "weights",
            format!("{weights:?}; expected finite, non-negative weights and a positive point weight"),
        ));
    }
    if o.band_cells == 0 || o.band_cells > 16 {
        return Err(FieldError::bad_parameter(
            "band",
            format!("{} cells; expected 1 to 16", o.band_cells),
        ));
    }
    if !(o.tolerance > 0.0 && o.tolerance < 1.0) {
        return Err(FieldError::bad_parameter(
            "tolerance",
            format!("{}; expected a number between 0 and 1", o.tolerance),
        ));
    }
    Ok(())
}

fn cell_key(c: [i64; 3]) -> u64 {
    // 21 bits per axis, offset by one so that index -1 (never used here) cannot alias.
    ((c[0] as u64) << 42) | ((c[1] as u64) << 21) | c[2] as u64
}

fn key_cell(k: u64) -> [i64; 3] {
    let m = (1u64 << 21) - 1;
    [(k >> 42) as i64, ((k >> 21) & m) as i64, (k & m) as i64]
}

impl System {
    fn new(
        positions: &[DVec3],
        normals: &[DVec3],
        grid: &Grid,
        options: &PointsFitOptions,
    ) -> Result<Self, FieldError> {
        let located: Vec<([u32; 3], DVec3, DVec3)> = positions
            .iter()
            .zip(normals)
            .filter(|(_, n)| n.is_finite() && n.length_squared() > 0.0)
            .filter_map(|(&p, &n)| grid.locate(p).map(|(c, u)| (c, u, n.normalize())))
            .collect();
        if located.is_empty() {
            return Err(FieldError::bad_parameter(
                "points",
                "no point with a normal lies in the domain; expected at least one",
            ));
        }
        let mut occupied: HashMap<u64, u32> = HashMap::new();
        for (c, _, _) in &located {
            *occupied.entry(cell_key(c.map(i64::from))).or_default() += 1;
        }
        let band = band_cells(&occupied, grid, options.band_cells);
        let mut keys: Vec<u64> = band
            .iter()
            .flat_map(|&k| {
                let c = key_cell(k);
                (0..27).map(move |n| cell_key([c[0] + n / 9, c[1] + n / 3 % 3, c[2] + n % 3]))
            })
            .collect();
        keys.par_sort_unstable();
        keys.dedup();
        let index = |k: u64| {
            keys.binary_search(&k)
                .expect("every corner of a band cell is an unknown") as u32
        };
        let cells: Vec<[u32; 27]> = band
            .par_iter()
            .map(|&k| {
                let c = key_cell(k);
                std::array::from_fn(|n| {
                    let n = n as i64;
                    index(cell_key([c[0] + n / 9, c[1] + n / 3 % 3, c[2] + n % 3]))
                })
            })
            .collect();
        let cell_of: HashMap<u64, u32> = band.iter().enumerate().map(|(i, &k)| (k, i as u32)).collect();
        let points = located
            .iter()
            .map(|&(c, u, n)| {
                let key = cell_key(c.map(i64::from));
                point_row(cell_of[&key], 1.0 / f64::from(occupied[&key]), u, n)
            })
            .collect();
        Ok(Self {
            keys,
            cells,
            points,
            options: *options,
            hessian: hessian_element(),
        })
    }

    /// y = A x.
    fn apply(&self, x: &[f64]) -> Vec<f64> {
        let threads = rayon::current_num_threads().max(1);
        let o = &self.options;
        let cell_chunk = self.cells.len().div_ceil(threads).max(1);
        let point_chunk = self.points.len().div_ceil(threads).max(1);
        let smooth = self
            .cells
            .par_chunks(cell_chunk)
            .map(|chunk| {
                let mut y = vec![0.0; x.len()];
                for idx in chunk {
                    let local: [f64; 27] = std::array::from_fn(|n| x[idx[n] as usize]);
                    for (row, &i) in self.hessian.iter().zip(idx) {
                        let dot: f64 = row.iter().zip(&local).map(|(a, b)| a * b).sum();
                        y[i as usize] += o.smoothness_weight * dot;
                    }
                }
                y
            })
            .reduce(|| vec![0.0; x.len()], add);
        let data = self
            .points
            .par_chunks(point_chunk)
            .map(|chunk| {
                let mut y = vec![0.0; x.len()];
                for p in chunk {
                    let idx = &self.cells[p.cell as usize];
                    let local: [f64; 27] = std::array::from_fn(|n| x[idx[n] as usize]);
                    let f = dot27(&p.value, &local) * p.weight * o.point_weight;
                    let g = p.gradient.map(|g| dot27(&g, &local) * p.weight * o.normal_weight);
                    for n in 0..27 {
                        y[idx[n] as usize] += f * p.value[n]
                            + g[0] * p.gradient[0][n]
                            + g[1] * p.gradient[1][n]
                            + g[2] * p.gradient[2][n];
                    }
                }
                y
            })
            .reduce(|| vec![0.0; x.len()], add);
        add(smooth, data)
    }

    /// The right-hand side: the normal term's target grad f = -n.
    fn rhs(&self) -> Vec<f64> {
        let mut b = vec![0.0; self.keys.len()];
        for p in &self.points {
            let idx = &self.cells[p.cell as usize];
            let w = p.weight * self.options.normal_weight;
            for n in 0..27 {
                let g = DVec3::new(p.gradient[0][n], p.gradient[1][n], p.gradient[2][n]);
                b[idx[n] as usize] -= w * g.dot(p.normal);
            }
        }
        b
    }

    fn diagonal(&self) -> Vec<f64> {
        let o = &self.options;
        let mut d = vec![0.0; self.keys.len()];
        for idx in &self.cells {
            for n in 0..27 {
                d[idx[n] as usize] += o.smoothness_weight * self.hessian[n][n];
            }
        }
        for p in &self.points {
            let idx = &self.cells[p.cell as usize];
            for n in 0..27 {
                let g2 = p.gradient[0][n].powi(2) + p.gradient[1][n].powi(2) + p.gradient[2][n].powi(2);
                d[idx[n] as usize] += p.weight * (o.point_weight * p.value[n].powi(2) + o.normal_weight * g2);
            }
        }
        // An unknown that nothing constrains keeps its initial value.
        d.iter_mut().for_each(|v| {
            if *v <= 0.0 {
                *v = 1.0
            }
        });
        d
    }

    /// Jacobi-preconditioned conjugate gradients from `x`.
    fn solve(&self, mut x: Vec<f64>, progress: &dyn Progress) -> (Vec<f64>, Convergence) {
        let o = &self.options;
        let inv: Vec<f64> = self.diagonal().iter().map(|d| 1.0 / d).collect();
        let ax = self.apply(&x);
        let mut r: Vec<f64> = self.rhs().iter().zip(&ax).map(|(b, a)| b - a).collect();
        let mut z: Vec<f64> = r.iter().zip(&inv).map(|(r, m)| r * m).collect();
        let mut p = z.clone();
        let mut rz = dot(&r, &z);
        let first = rz.abs().sqrt().max(f64::MIN_POSITIVE);
        let mut relative = 1.0;
        let mut iterations = 0;
        progress.start(
            "solving the points fit (conjugate gradients)",
            u64::from(o.max_iterations),
        );
        while iterations < o.max_iterations && relative > o.tolerance && !progress.cancelled() {
            let ap = self.apply(&p);
            let pap = dot(&p, &ap);
            if pap <= 0.0 || !pap.is_finite() {
                break;
            }
            let alpha = rz / pap;
            x.par_iter_mut().zip(&p).for_each(|(x, p)| *x += alpha * p);
            r.par_iter_mut().zip(&ap).for_each(|(r, a)| *r -= alpha * a);
            z.par_iter_mut().zip(&r).zip(&inv).for_each(|((z, r), m)| *z = r * m);
            let rz_next = dot(&r, &z);
            let beta = rz_next / rz;
            rz = rz_next;
            p.par_iter_mut().zip(&z).for_each(|(p, z)| *p = z + beta * *p);
            iterations += 1;
            relative = rz.abs().sqrt() / first;
            progress.advance(1);
        }
        progress.finish();
        let convergence = Convergence {
            unknowns: x.len(),
            points_used: 0,
            iterations,
            relative_residual: relative,
            converged: relative <= o.tolerance,
        };
        (x, convergence)
    }
}

fn add(mut a: Vec<f64>, b: Vec<f64>) -> Vec<f64> {
    a.iter_mut().zip(&b).for_each(|(a, b)| *a += b);
    a
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.par_iter().zip(b).map(|(a, b)| a * b).sum()
}

fn dot27(a: &[f64; 27], b: &[f64; 27]) -> f64 {
    a.iter().zip(b).map(|(a, b)| a * b).sum()
}

/// The cells within `radius` (Chebyshev) of an occupied cell, clipped to the grid, sorted.
fn band_cells(occupied: &HashMap<u64, u32>, grid: &Grid, radius: u32) -> Vec<u64> {
    let r = i64::from(radius);
    let dims = grid.dims.map(i64::from);
    let mut band: Vec<u64> = occupied
        .par_iter()
        .flat_map_iter(|(&k, _)| {
            let c = key_cell(k);
            (-r..=r).flat_map(move |dx| {
                (-r..=r).flat_map(move |dy| {
                    (-r..=r).filter_map(move |dz| {
                        let n = [c[0] + dx, c[1] + dy, c[2] + dz];
                        (0..3).all(|d| n[d] >= 0 && n[d] < dims[d]).then(|| cell_key(n))
                    })
                })
            })
        })
        .collect();
    band.par_sort_unstable();
    band.dedup();
    band
}

fn point_row(cell: u32, weight: f64, u: DVec3, normal: DVec3) -> PointRow {
    let w = [segment_weights(u.x), segment_weights(u.y), segment_weights(u.z)];
    let d = [
        segment_weight_derivatives(u.x),
        segment_weight_derivatives(u.y),
        segment_weight_derivatives(u.z),
    ];
    let value = std::array::from_fn(|n| w[0][n / 9] * w[1][n / 3 % 3] * w[2][n % 3]);
    let gradient = [
        std::array::from_fn(|n| d[0][n / 9] * w[1][n / 3 % 3] * w[2][n % 3]),
        std::array::from_fn(|n| w[0][n / 9] * d[1][n / 3 % 3] * w[2][n % 3]),
        std::array::from_fn(|n| w[0][n / 9] * w[1][n / 3 % 3] * d[2][n % 3]),
    ];
    PointRow {
        cell,
        weight,
        value,
        gradient,
        normal,
    }
}

/// The 27 x 27 matrix of int_cell |Hess f|_F^2 over one unit cell: a sum of
/// Kronecker products of the 1D matrices int b_a^(k) b_b^(k) for k = 0, 1, 2.
pub(crate) fn hessian_element() -> [[f64; 27]; 27] {
    let m = [0, 1, 2].map(segment_gram);
    let terms: [([usize; 3], f64); 6] = [
        ([2, 0, 0], 1.0),
        ([0, 2, 0], 1.0),
        ([0, 0, 2], 1.0),
        ([1, 1, 0], 2.0),
        ([1, 0, 1], 2.0),
        ([0, 1, 1], 2.0),
    ];
    let mut k = [[0.0; 27]; 27];
    for (i, row) in k.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            let (a, b) = ([i / 9, i / 3 % 3, i % 3], [j / 9, j / 3 % 3, j % 3]);
            *v = terms
                .iter()
                .map(|(o, w)| w * (0..3).map(|d| m[o[d]][a[d]][b[d]]).product::<f64>())
                .sum();
        }
    }
    k
}

/// int_0^1 w_a^(k)(u) w_b^(k)(u) du for the segment weights, by 3-point Gauss (exact to degree 5).
fn segment_gram(k: usize) -> [[f64; 3]; 3] {
    let s = (0.6f64).sqrt();
    let nodes = [
        (0.5 * (1.0 - s), 5.0 / 18.0),
        (0.5, 8.0 / 18.0),
        (0.5 * (1.0 + s), 5.0 / 18.0),
    ];
    let weights = |u: f64| match k {
        0 => segment_weights(u),
        1 => segment_weight_derivatives(u),
        _ => [1.0, -2.0, 1.0],
    };
    let mut g = [[0.0; 3]; 3];
    for (u, w) in nodes {
        let b = weights(u);
        for a in 0..3 {
            for c in 0..3 {
                g[a][c] += w * b[a] * b[c];
            }
        }
    }
    g
}

/// The signed distance (cells) of each unknown's node to the tangent plane of
/// its nearest point: a start close to the answer.
fn initial_guess(system: &System, positions: &[DVec3], normals: &[DVec3], grid: &Grid) -> Vec<f64> {
    let items: Vec<GeomWithData<[f64; 3], usize>> = positions
        .iter()
        .enumerate()
        .filter(|(i, _)| normals[*i].length_squared() > 0.0 && normals[*i].is_finite())
        .map(|(i, p)| GeomWithData::new(p.to_array(), i))
        .collect();
    let tree = RTree::bulk_load(items);
    let h = grid.h.min_element();
    system
        .keys
        .par_iter()
        .map(|&k| {
            let a = key_cell(k);
            let x = grid.cell_centre([a[0] - 1, a[1] - 1, a[2] - 1]);
            tree.nearest_neighbor(x.to_array()).map_or(0.0, |near| {
                let i = near.data;
                (positions[i] - x).dot(normals[i].normalize()) / h
            })
        })
        .collect()
}

/// The spline with the solved coefficients (cells scaled to world units) and nothing elsewhere.
fn to_spline(keys: &[u64], x: &[f64], grid: Grid) -> Result<Spline, FieldError> {
    let h = grid.h.min_element();
    let mut store = CoefficientBricks::new(grid.dims.map(|n| n + 2));
    let extent = store.extent().map(i64::from);
    let b = BRICK_EDGE_COEFFICIENTS as i64;
    let mut bricks: HashMap<[u32; 3], Vec<f32>> = HashMap::new();
    for (&k, &v) in keys.iter().zip(x) {
        let a = key_cell(k);
        if (0..3).any(|d| a[d] >= extent[d]) {
            continue;
        }
        let coord = a.map(|c| (c / b) as u32);
        let brick = bricks
            .entry(coord)
            .or_insert_with(|| vec![f32::NAN; BRICK_EDGE_COEFFICIENTS.pow(3)]);
        let m = a.map(|c| (c % b) as usize);
        brick[(m[0] * BRICK_EDGE_COEFFICIENTS + m[1]) * BRICK_EDGE_COEFFICIENTS + m[2]] = (v * h) as f32;
    }
    let mut coords: Vec<_> = bricks.keys().copied().collect();
    coords.sort_unstable_by_key(|&c| crate::morton_encode(c));
    for c in coords {
        store.insert_brick(c, &bricks[&c]);
    }
    Spline::new(grid, store)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::NoProgress;

    #[test]
    fn hessian_energy_vanishes_on_linear_fields_and_is_exact_on_a_quadratic() {
        let k = hessian_element();
        // f = x^2 (cell units, x = 0 at the cell's centre) has B-spline coefficients
        // c_j = j^2 - 1/4 at the nodes j = -1, 0, 1, and |Hess f|^2 = 4 over the cell.
        let quad: [f64; 27] = std::array::from_fn(|n| {
            let a = (n / 9) as f64 - 1.0;
            a * a - 0.25
        });
        let lin: [f64; 27] = std::array::from_fn(|n| (n / 9) as f64 - 2.0 * (n % 3) as f64 + 0.5);
        let energy = |c: &[f64; 27]| -> f64 { (0..27).map(|i| c[i] * dot27(&k[i], c)).sum() };
        assert!(energy(&lin).abs() < 1e-12);
        assert!((energy(&quad) - 4.0).abs() < 1e-12, "{}", energy(&quad));
    }

    #[test]
    fn the_operator_is_symmetric() {
        let pts: Vec<DVec3> = (0..200)
            .map(|i| {
                let t = f64::from(i) * 0.7;
                DVec3::new(t.sin() * t.cos(), t.cos(), t.sin() * t.sin()) * 0.5
            })
            .collect();
        let normals: Vec<DVec3> = pts.iter().map(|p| p.normalize()).collect();
        let grid = Grid::cubic(12, DVec3::splat(-1.0), DVec3::splat(1.0)).unwrap();
        let sys = System::new(&pts, &normals, &grid, &PointsFitOptions::default()).unwrap();
        let n = sys.keys.len();
        let e = |i: usize| {
            let mut v = vec![0.0; n];
            v[i] = 1.0;
            v
        };
        for (i, j) in [(0, 5), (17, 100), (n / 2, n / 2 + 3)] {
            let (ai, aj) = (sys.apply(&e(i)), sys.apply(&e(j)));
            assert!((ai[j] - aj[i]).abs() < 1e-12, "{i} {j}");
        }
    }

    #[test]
    fn a_sampled_sphere_is_recovered() {
        // Points on a sphere of radius 0.6 with outward normals.
        let pts: Vec<DVec3> = (0..6000)
            .map(|i| {
                let z = 1.0 - 2.0 * (f64::from(i) + 0.5) / 6000.0;
                let phi = f64::from(i) * 2.399_963;
                let r = (1.0 - z * z).sqrt();
                DVec3::new(r * phi.cos(), r * phi.sin(), z) * 0.6
            })
            .collect();
        let normals: Vec<DVec3> = pts.iter().map(|p| p.normalize()).collect();
        let grid = Grid::cubic(32, DVec3::splat(-1.0), DVec3::splat(1.0)).unwrap();
        let (s, conv) = fit_points(&pts, &normals, grid, &PointsFitOptions::default(), &NoProgress).unwrap();
        assert!(conv.iterations > 0);
        let h = grid.h.x;
        for dir in [DVec3::X, DVec3::new(1.0, 1.0, -1.0).normalize()] {
            let inside = s.eval(dir * (0.6 - h)).unwrap();
            let outside = s.eval(dir * (0.6 + h)).unwrap();
            assert!(inside > 0.5 * h && outside < -0.5 * h, "{inside} {outside}");
        }
    }
}
