//! Interpolating splines of cell-centred volumes.
//!
//! Boundary condition: a zero second difference of the coefficients at each end
//! of every grid line (c_{-1} - 2 c_0 + c_1 = 0, likewise at the far end). With
//! it the end samples give their coefficients directly (c_0 = v_0), the interior
//! is one diagonally dominant tridiagonal solve per line, and the spline
//! extrapolates linearly past the first and last cell centres.

use rayon::prelude::*;

use crate::{CoefficientBricks, FieldError, Grid, Spline};

/// Samples of f at the cell centres of a grid: `data[(i * ny + j) * nz + k]` is
/// f at the centre of cell (i, j, k) (C order, shape (nx, ny, nz)).
#[derive(Debug, Clone, PartialEq)]
pub struct Volume {
    /// Samples along x, y, z.
    pub dims: [u32; 3],
    /// The samples.
    pub data: Vec<f32>,
}

impl Volume {
    /// A volume, checking that `data` has `dims` samples and no NaN or infinity.
    pub fn new(dims: [u32; 3], data: Vec<f32>) -> Result<Self, FieldError> {
        let n: u64 = dims.iter().map(|&d| u64::from(d)).product();
        if n == 0 || n != data.len() as u64 {
            return Err(FieldError::bad_parameter(
                "volume",
                format!("shape {dims:?} needs {n} samples, got {}", data.len()),
            ));
        }
        if let Some(bad) = data.iter().position(|v| !v.is_finite()) {
            let (ny, nz) = (dims[1] as usize, dims[2] as usize);
            return Err(FieldError::bad_parameter(
                "volume",
                format!(
                    "sample [{}, {}, {}] is {}; expected finite values",
                    bad / (ny * nz),
                    bad / nz % ny,
                    bad % nz,
                    data[bad]
                ),
            ));
        }
        Ok(Self { dims, data })
    }

    /// The sample at (i, j, k).
    pub fn get(&self, i: u32, j: u32, k: u32) -> f32 {
        let [_, ny, nz] = self.dims.map(|d| d as usize);
        self.data[(i as usize * ny + j as usize) * nz + k as usize]
    }
}

/// Host bytes per (padded) cell while a volume is fitted: the samples and the
/// three passes in f64, the coefficients in f32 twice.
const FIT_BYTES_PER_CELL: u64 = 4 * 8 + 2 * 4;

/// The spline on `grid` (whose dims must equal the volume's) that interpolates
/// every sample at its cell centre.
pub fn fit_volume(volume: &Volume, grid: Grid) -> Result<Spline, FieldError> {
    if volume.dims != grid.dims {
        return Err(FieldError::bad_parameter(
            "volume",
            format!("shape {:?} does not match the grid's {:?}", volume.dims, grid.dims),
        ));
    }
    let padded: u64 = grid.dims.iter().map(|&n| u64::from(n) + 2).product();
    crate::memory::check_available(
        || format!("fitting a {:?} volume on this machine's available memory", volume.dims),
        padded.saturating_mul(FIT_BYTES_PER_CELL),
    )?;
    let [nx, ny, nz] = volume.dims.map(|d| d as usize);
    let samples: Vec<f64> = volume.data.par_iter().map(|&v| f64::from(v)).collect();
    let along_z = solve_middle_axis(&samples, nx * ny, nz, 1);
    let along_y = solve_middle_axis(&along_z, nx, ny, nz + 2);
    let along_x = solve_middle_axis(&along_y, 1, nx, (ny + 2) * (nz + 2));
    let dense: Vec<f32> = along_x.par_iter().map(|&v| v as f32).collect();
    let extent = grid.dims.map(|n| n + 2);
    Spline::new(grid, CoefficientBricks::from_dense(extent, &dense))
}

/// Solves the interpolation along the middle axis of an array of shape
/// (outer, n, inner), giving shape (outer, n + 2, inner).
fn solve_middle_axis(src: &[f64], outer: usize, n: usize, inner: usize) -> Vec<f64> {
    let mut dst = vec![0.0; outer * (n + 2) * inner];
    let factors = thomas_factors(n);
    let solve = |(s, d): (&[f64], &mut [f64])| solve_slab(s, d, n, inner, &factors);
    if outer > 1 {
        src.par_chunks(n * inner)
            .zip(dst.par_chunks_mut((n + 2) * inner))
            .for_each(solve);
    } else {
        // One slab: split it by columns of the inner axis instead.
        let cols = inner.div_ceil(rayon::current_num_threads().max(1) * 4).max(1);
        let parts: Vec<(usize, Vec<f64>)> = (0..inner.div_ceil(cols))
            .into_par_iter()
            .map(|p| {
                let (lo, hi) = (p * cols, ((p + 1) * cols).min(inner));
                let w = hi - lo;
                let mut s = vec![0.0; n * w];
                for m in 0..n {
                    s[m * w..(m + 1) * w].copy_from_slice(&src[m * inner + lo..m * inner + hi]);
                }
                let mut d = vec![0.0; (n + 2) * w];
                solve_slab(&s, &mut d, n, w, &factors);
                (lo, d)
            })
            .collect();
        for (lo, d) in parts {
            let w = d.len() / (n + 2);
            for m in 0..n + 2 {
                dst[m * inner + lo..m * inner + lo + w].copy_from_slice(&d[m * w..(m + 1) * w]);
            }
        }
    }
    dst
}

/// The reciprocal pivots 1 / (6 - c'_{i-1}) and the super-diagonal factors c'_i of
/// the Thomas algorithm for the interior unknowns c_1..c_{n-2}.
fn thomas_factors(n: usize) -> (Vec<f64>, Vec<f64>) {
    let m = n.saturating_sub(2);
    let mut inv_pivot = vec![0.0; m];
    let mut upper = vec![0.0; m];
    let mut prev = 0.0;
    for i in 0..m {
        inv_pivot[i] = 1.0 / (6.0 - prev);
        upper[i] = inv_pivot[i];
        prev = upper[i];
    }
    (inv_pivot, upper)
}

/// Solves every line of one slab (n rows of `inner` values) into n + 2 rows.
fn solve_slab(src: &[f64], dst: &mut [f64], n: usize, inner: usize, factors: &(Vec<f64>, Vec<f64>)) {
    let row = |m: usize| m * inner..(m + 1) * inner;
    // Storage row a holds c_{a-1}; c_0 = v_0 and c_{n-1} = v_{n-1}.
    dst[row(1)].copy_from_slice(&src[row(0)]);
    dst[row(n)].copy_from_slice(&src[row(n - 1)]);
    let (inv_pivot, upper) = factors;
    // Forward sweep over interior unknowns c_1..c_{n-2} (storage rows 2..n-1).
    for i in 1..n.saturating_sub(1) {
        for x in 0..inner {
            let mut rhs = 8.0 * src[(i) * inner + x];
            if i == 1 {
                rhs -= src[x];
            } else {
                rhs -= dst[i * inner + x];
            }
            if i == n - 2 {
                rhs -= src[(n - 1) * inner + x];
            }
            dst[(i + 1) * inner + x] = rhs * inv_pivot[i - 1];
        }
    }
    // Back substitution.
    for i in (1..n.saturating_sub(2)).rev() {
        for x in 0..inner {
            let next = dst[(i + 2) * inner + x];
            dst[(i + 1) * inner + x] -= upper[i - 1] * next;
        }
    }
    // Ghost coefficients from the zero second difference; a single cell is constant.
    for x in 0..inner {
        if n == 1 {
            dst[x] = dst[inner + x];
            dst[2 * inner + x] = dst[inner + x];
        } else {
            dst[x] = 2.0 * dst[inner + x] - dst[2 * inner + x];
            dst[(n + 1) * inner + x] = 2.0 * dst[n * inner + x] - dst[(n - 1) * inner + x];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    fn volume_of(dims: [u32; 3], f: impl Fn(usize, usize, usize) -> f32) -> Volume {
        let mut data = Vec::new();
        for i in 0..dims[0] as usize {
            for j in 0..dims[1] as usize {
                for k in 0..dims[2] as usize {
                    data.push(f(i, j, k));
                }
            }
        }
        Volume::new(dims, data).unwrap()
    }

    fn check_interpolates(dims: [u32; 3]) {
        let v = volume_of(dims, |i, j, k| {
            ((i * 7 + j * 3 + k * 5) % 11) as f32 - 5.0 + (i as f32 * 0.3).sin()
        });
        let grid = Grid::new(dims, DVec3::new(-1.0, -2.0, 0.5), DVec3::new(1.0, 0.0, 1.0)).unwrap();
        let s = fit_volume(&v, grid).unwrap();
        for i in 0..dims[0] {
            for j in 0..dims[1] {
                for k in 0..dims[2] {
                    let x = grid.cell_centre([i64::from(i), i64::from(j), i64::from(k)]);
                    let got = s.eval(x).unwrap();
                    let want = f64::from(v.get(i, j, k));
                    assert!((got - want).abs() < 1e-5, "{dims:?} at {i},{j},{k}: {got} vs {want}");
                }
            }
        }
    }

    #[test]
    fn interpolates_every_sample() {
        check_interpolates([9, 7, 12]);
        check_interpolates([1, 2, 3]);
        check_interpolates([4, 1, 1]);
        check_interpolates([3, 3, 40]);
    }

    #[test]
    fn reproduces_linear_fields_exactly() {
        let dims = [6, 5, 7];
        let grid = Grid::new(dims, DVec3::ZERO, DVec3::new(1.2, 1.0, 1.4)).unwrap();
        let f = |p: DVec3| 0.3 * p.x - 0.7 * p.y + 0.2 * p.z + 0.1;
        let v = volume_of(dims, |i, j, k| {
            f(grid.cell_centre([i as i64, j as i64, k as i64])) as f32
        });
        let s = fit_volume(&v, grid).unwrap();
        for p in [
            DVec3::new(0.01, 0.5, 1.39),
            DVec3::new(1.19, 0.99, 0.0),
            DVec3::new(0.6, 0.3, 0.7),
        ] {
            assert!((s.eval(p).unwrap() - f(p)).abs() < 1e-6, "{p}");
        }
    }

    #[test]
    fn rejects_non_finite_samples_naming_the_sample() {
        let mut data = vec![0.0; 24];
        data[13] = f32::NAN;
        let err = Volume::new([2, 3, 4], data).unwrap_err().to_string();
        assert!(err.contains("[1, 0, 1]"), "{err}");
    }
}
