//! Interpolating splines of cell-centred volumes.
//!
//! Boundary condition: a zero second difference of the coefficients at each end
//! of every grid line (c_{-1} - 2 c_0 + c_1 = 0, likewise at the far end). With
//! it the end samples give their coefficients directly (c_0 = v_0), the interior
//! is one diagonally dominant tridiagonal solve per line, and the spline
//! extrapolates linearly past the first and last cell centres.

use rayon::prelude::*;

use crate::{BRICK_EDGE_COEFFICIENTS, CoefficientBricks, FieldError, Grid, Spline};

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

/// Host bytes per coefficient while a volume is fitted: the padded samples
/// become the coefficients and then the coefficient bricks, all in place.
const FIT_BYTES_PER_COEFFICIENT: u64 = 4;

/// A volume's samples inside a margin one coefficient wide on every side: an
/// array of extent (nx + 2, ny + 2, nz + 2) in C order, sample (i, j, k) at
/// (i + 1, j + 1, k + 1), zero in the margin. [`fit_volume_in_place`] turns it
/// into the spline's coefficients and then into coefficient bricks without a
/// second array, and readers fill it row by row ([`PaddedVolume::row_mut`]),
/// so that a volume is held once. Its rows, planes and slabs are stored with
/// their lengths rounded up to whole bricks ([`BRICK_EDGE_COEFFICIENTS`]), so
/// that each slab of 8 planes has the bytes of a slab of bricks.
#[derive(Debug, Clone, PartialEq)]
pub struct PaddedVolume {
    dims: [u32; 3],
    data: Vec<f32>,
}

/// `n` rounded up to a whole number of bricks.
fn brick_aligned(n: usize) -> usize {
    n.div_ceil(BRICK_EDGE_COEFFICIENTS) * BRICK_EDGE_COEFFICIENTS
}

impl PaddedVolume {
    /// Zero samples for a volume of `dims`, refused where the fit would not fit
    /// in the host's available memory.
    pub fn zeroed(dims: [u32; 3]) -> Result<Self, FieldError> {
        if dims.contains(&0) {
            return Err(FieldError::bad_parameter(
                "volume",
                format!("shape {dims:?} has an empty axis; expected 1 or more samples each"),
            ));
        }
        let stored = dims
            .iter()
            .try_fold(1u64, |n, &d| n.checked_mul(brick_aligned(d as usize + 2) as u64));
        let too_large = || FieldError::TooLarge {
            what: format!("fitting a {dims:?} volume"),
            needed: u64::MAX,
            limit: usize::MAX as u64,
        };
        let stored = stored.ok_or_else(too_large)?;
        crate::memory::check_available(
            || format!("fitting a {dims:?} volume on this machine's available memory"),
            stored.saturating_mul(FIT_BYTES_PER_COEFFICIENT),
        )?;
        let len = usize::try_from(stored).map_err(|_| too_large())?;
        Ok(Self {
            dims,
            data: vec![0.0; len],
        })
    }

    /// The samples of `volume`, copied inside the margin.
    pub fn from_volume(volume: &Volume) -> Result<Self, FieldError> {
        let samples: u64 = volume.dims.iter().map(|&d| u64::from(d)).product();
        if samples != volume.data.len() as u64 {
            return Err(FieldError::bad_parameter(
                "volume",
                format!(
                    "shape {:?} needs {samples} samples, got {}",
                    volume.dims,
                    volume.data.len()
                ),
            ));
        }
        let mut padded = Self::zeroed(volume.dims)?;
        padded.copy_rows(volume);
        Ok(padded)
    }

    /// [`PaddedVolume::from_volume`] of a small volume whose memory the
    /// caller has already counted (a band fit's window): no check of the host's
    /// memory, which costs more than the copy.
    pub(crate) fn from_counted_volume(volume: &Volume) -> Self {
        let len = volume.dims.iter().map(|&d| brick_aligned(d as usize + 2)).product();
        let mut padded = Self {
            dims: volume.dims,
            data: vec![0.0; len],
        };
        padded.copy_rows(volume);
        padded
    }

    /// Copies `volume`'s samples (of this array's dims) inside the margin.
    fn copy_rows(&mut self, volume: &Volume) {
        let [_, ny, nz] = volume.dims;
        for (row, samples) in volume.data.chunks_exact(nz as usize).enumerate() {
            let (i, j) = (row as u64 / u64::from(ny), row as u64 % u64::from(ny));
            self.row_mut(i as u32, j as u32).copy_from_slice(samples);
        }
    }

    /// Samples along x, y, z.
    pub fn dims(&self) -> [u32; 3] {
        self.dims
    }

    /// The nz samples of row (i, j), along z.
    pub fn row_mut(&mut self, i: u32, j: u32) -> &mut [f32] {
        let start = self.index(i, j, 0);
        &mut self.data[start..start + self.dims[2] as usize]
    }

    /// The sample at (i, j, k).
    pub fn get(&self, i: u32, j: u32, k: u32) -> f32 {
        self.data[self.index(i, j, k)]
    }

    /// Every sample negated (f -> -f), for volumes whose inside is negative.
    pub fn negate(&mut self) {
        self.data.par_iter_mut().for_each(|v| *v = -*v);
    }

    /// Bytes of the array.
    pub fn bytes(&self) -> u64 {
        self.data.len() as u64 * 4
    }

    /// The samples without the margin.
    pub fn to_volume(&self) -> Volume {
        let [nx, ny, nz] = self.dims.map(|d| d as usize);
        let [_, sy, sz] = self.strides();
        let mut data = Vec::with_capacity(nx * ny * nz);
        for plane in self.data.chunks_exact(sy * sz).skip(1).take(nx) {
            for row in plane.chunks_exact(sz).skip(1).take(ny) {
                data.extend_from_slice(&row[1..=nz]);
            }
        }
        Volume { dims: self.dims, data }
    }

    /// The planes i = 0..nx, in order, for filling in parallel.
    pub(crate) fn par_planes_mut(&mut self) -> impl IndexedParallelIterator<Item = PlaneMut<'_>> {
        let [nx, _, nz] = self.dims.map(|d| d as usize);
        let [_, sy, sz] = self.strides();
        self.data
            .par_chunks_mut(sy * sz)
            .skip(1)
            .take(nx)
            .map(move |data| PlaneMut { data, sz, nz })
    }

    /// The planes i = 0..nx in runs of `planes` (the last may be shorter), in
    /// order, for filling in parallel a few planes at a time.
    pub(crate) fn par_plane_runs_mut(
        &mut self,
        planes: usize,
    ) -> impl IndexedParallelIterator<Item = Vec<PlaneMut<'_>>> {
        let [nx, _, nz] = self.dims.map(|d| d as usize);
        let [_, sy, sz] = self.strides();
        let plane = sy * sz;
        self.data[plane..(nx + 1) * plane]
            .par_chunks_mut(planes.max(1) * plane)
            .map(move |run| run.chunks_mut(plane).map(|data| PlaneMut { data, sz, nz }).collect())
    }

    /// Values along x, y and z with the margin: (nx + 2, ny + 2, nz + 2).
    fn extent(&self) -> [usize; 3] {
        self.dims.map(|d| d as usize + 2)
    }

    /// The stored lengths along x, y and z: the extent rounded up to whole bricks.
    fn strides(&self) -> [usize; 3] {
        self.extent().map(brick_aligned)
    }

    fn index(&self, i: u32, j: u32, k: u32) -> usize {
        let [_, sy, sz] = self.strides();
        ((i as usize + 1) * sy + j as usize + 1) * sz + k as usize + 1
    }

    /// The nz + 2 values of row (a, b), margin included (a and b count from
    /// the margin): after [`solve_in_place`], the coefficients c_{a-1, b-1, -1..=nz}.
    pub(crate) fn stored_row(&self, a: usize, b: usize) -> &[f32] {
        let [_, sy, sz] = self.strides();
        let start = (a * sy + b) * sz;
        &self.data[start..start + self.extent()[2]]
    }
}

/// One plane of a [`PaddedVolume`], margin included.
pub(crate) struct PlaneMut<'a> {
    data: &'a mut [f32],
    sz: usize,
    nz: usize,
}

impl PlaneMut<'_> {
    /// The nz samples of row j.
    pub(crate) fn row_mut(&mut self, j: usize) -> &mut [f32] {
        let start = (j + 1) * self.sz + 1;
        &mut self.data[start..start + self.nz]
    }

    /// The rows `rows` (each as [`PlaneMut::row_mut`] gives it), with their j, at once.
    pub(crate) fn rows_mut(&mut self, rows: std::ops::Range<usize>) -> impl Iterator<Item = (usize, &mut [f32])> {
        let (sz, nz) = (self.sz, self.nz);
        let first = rows.start;
        self.data[(first + 1) * sz..(rows.end + 1) * sz]
            .chunks_mut(sz)
            .enumerate()
            .map(move |(n, row)| (first + n, &mut row[1..=nz]))
    }
}

/// The spline on `grid` (whose dims must equal the volume's) that interpolates
/// every sample at its cell centre.
pub fn fit_volume(volume: &Volume, grid: Grid) -> Result<Spline, FieldError> {
    fit_volume_in_place(PaddedVolume::from_volume(volume)?, grid)
}

/// [`fit_volume`] of padded samples, solved in place in f32: one tridiagonal
/// solve per grid line, along z and y plane by plane (a plane stays in cache
/// for both), then along x over whole planes, in parallel; then rearranged
/// into coefficient bricks in the same array, a slab at a time.
pub fn fit_volume_in_place(volume: PaddedVolume, grid: Grid) -> Result<Spline, FieldError> {
    if volume.dims != grid.dims {
        return Err(FieldError::bad_parameter(
            "volume",
            format!("shape {:?} does not match the grid's {:?}", volume.dims, grid.dims),
        ));
    }
    let extent = grid.dims.map(|n| n + 2);
    let solved = solve_in_place(volume);
    Spline::new(grid, CoefficientBricks::from_brick_aligned(extent, solved.data))
}

/// The coefficients of the spline that interpolates `volume`'s samples, solved
/// in the samples' own array: coefficient c_{i,j,k} ends where sample (i, j, k)
/// was, the ghosts c_{-1} and c_{n} in the margin.
pub(crate) fn solve_in_place(volume: PaddedVolume) -> PaddedVolume {
    let [ex, ey, ez] = volume.extent();
    let [_, sy, sz] = volume.strides();
    let [nx, ny, nz] = volume.dims.map(|d| d as usize);
    let dims = volume.dims;
    let mut data = volume.data;
    let plane = sy * sz;
    let (along_z, along_y) = (ThomasFactors::new(nz), ThomasFactors::new(ny));
    data.par_chunks_mut(plane)
        .skip(1)
        .take(nx)
        .for_each(|plane| solve_plane(plane, [ny, nz], [ey, ez], sz, &along_z, &along_y));
    solve_along_x(&mut data[..ex * plane], nx, plane, &ThomasFactors::new(nx));
    PaddedVolume { dims, data }
}

/// Lines along z solved together: their values are transposed into rows of this
/// many lanes, so that one solve runs across all of them.
const LINES_PER_GROUP: usize = 16;

/// Values per row of the solve along x: each parallel task takes this many of
/// every plane's values.
const X_LANES: usize = 4096;

/// Solves the lines along z of plane `plane` (rows 1..=ny of `ez` values, `sz`
/// apart), then its lines along y (every column, the ghosts along z included).
fn solve_plane(
    plane: &mut [f32],
    [ny, nz]: [usize; 2],
    [ey, ez]: [usize; 2],
    sz: usize,
    along_z: &ThomasFactors,
    along_y: &ThomasFactors,
) {
    let mut block = vec![0.0f32; ez * LINES_PER_GROUP];
    for first in (1..=ny).step_by(LINES_PER_GROUP) {
        let lines = LINES_PER_GROUP.min(ny + 1 - first);
        let line = |l: usize| (first + l) * sz..(first + l) * sz + ez;
        for l in 0..lines {
            for (m, &v) in plane[line(l)].iter().enumerate() {
                block[m * LINES_PER_GROUP + l] = v;
            }
        }
        solve_rows(&mut block.chunks_mut(LINES_PER_GROUP).collect::<Vec<_>>(), nz, along_z);
        for l in 0..lines {
            for (m, v) in plane[line(l)].iter_mut().enumerate() {
                *v = block[m * LINES_PER_GROUP + l];
            }
        }
    }
    let mut rows: Vec<&mut [f32]> = plane.chunks_mut(sz).take(ey).map(|row| &mut row[..ez]).collect();
    solve_rows(&mut rows, ny, along_y);
}

/// Solves the lines along x: the planes split into columns of [`X_LANES`]
/// values, one parallel task per column.
fn solve_along_x(data: &mut [f32], nx: usize, plane: usize, along_x: &ThomasFactors) {
    let columns = plane.div_ceil(X_LANES);
    let mut tasks: Vec<Vec<&mut [f32]>> = (0..columns).map(|_| Vec::with_capacity(nx + 2)).collect();
    for plane in data.chunks_mut(plane) {
        for (task, part) in tasks.iter_mut().zip(plane.chunks_mut(X_LANES)) {
            task.push(part);
        }
    }
    tasks
        .into_par_iter()
        .for_each(|mut rows| solve_rows(&mut rows, nx, along_x));
}

/// The reciprocal pivots 1 / (6 - c'_{i-1}) of the Thomas algorithm for the
/// interior unknowns c_1..c_{n-2} of a line of n samples; they are also its
/// super-diagonal factors c'_i.
struct ThomasFactors {
    inv_pivot: Vec<f32>,
}

impl ThomasFactors {
    fn new(n: usize) -> Self {
        let mut prev = 0.0f64;
        let inv_pivot = (0..n.saturating_sub(2))
            .map(|_| {
                prev = 1.0 / (6.0 - prev);
                prev as f32
            })
            .collect();
        Self { inv_pivot }
    }
}

/// Solves, lane by lane, the lines held in `rows`: row a holds c_{a-1} of every
/// lane, rows 1..=n hold the samples on entry. With a zero second difference at
/// both ends, c_0 = v_0 and c_{n-1} = v_{n-1}; each interior equation
/// (c_{i-1} + 6 c_i + c_{i+1}) / 8 = v_i is solved by the Thomas algorithm in
/// place; the ghost rows 0 and n + 1 extrapolate linearly.
fn solve_rows(rows: &mut [&mut [f32]], n: usize, factors: &ThomasFactors) {
    let pivots = &factors.inv_pivot;
    // Forward sweep: row i + 1 holds unknown c_i; row i holds d'_{i-1}, or v_0.
    for i in 1..n.saturating_sub(1) {
        let (done, rest) = rows.split_at_mut(i + 1);
        let (row, after) = rest.split_first_mut().expect("row i + 1 exists");
        let (prev, pivot) = (&*done[i], pivots[i - 1]);
        if i == n - 2 {
            let last = &*after[0];
            for ((v, &p), &l) in row.iter_mut().zip(prev).zip(last) {
                *v = (8.0 * *v - p - l) * pivot;
            }
        } else {
            for (v, &p) in row.iter_mut().zip(prev) {
                *v = (8.0 * *v - p) * pivot;
            }
        }
    }
    // Back substitution: c_i = d'_i - c'_i c_{i+1}, the last interior unknown as it is.
    for i in (1..n.saturating_sub(2)).rev() {
        let (head, tail) = rows.split_at_mut(i + 2);
        let (row, next, upper) = (&mut *head[i + 1], &*tail[0], pivots[i - 1]);
        for (v, &x) in row.iter_mut().zip(next) {
            *v -= upper * x;
        }
    }
    // Ghost coefficients from the zero second difference; a single sample is constant.
    let (first_inner, last_inner) = if n == 1 { (1, 1) } else { (2, n - 1) };
    extrapolate(rows, 0, 1, first_inner);
    extrapolate(rows, n + 1, n, last_inner);
}

/// Row `ghost` = 2 row `edge` - row `inner` (row `edge` where both are one row).
fn extrapolate(rows: &mut [&mut [f32]], ghost: usize, edge: usize, inner: usize) {
    for m in 0..rows[ghost].len() {
        let value = if edge == inner {
            rows[edge][m]
        } else {
            2.0 * rows[edge][m] - rows[inner][m]
        };
        rows[ghost][m] = value;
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
        // Several groups of lines along z and several columns of the solve along x.
        check_interpolates([3, 37, 130]);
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
