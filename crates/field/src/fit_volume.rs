//! Interpolating splines of cell-centred volumes.
//!
//! Boundary condition: a zero second difference of the coefficients at each end
//! of every grid line (c_{-1} - 2 c_0 + c_1 = 0, likewise at the far end). With
//! it the end samples give their coefficients directly (c_0 = v_0), the interior
//! is one diagonally dominant tridiagonal solve per line, and the spline
//! extrapolates linearly past the first and last cell centres.

use rayon::prelude::*;

use crate::bricks::BrickRows;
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
/// array of extent (nx + 2, ny + 2, nz + 2), sample (i, j, k) at (i + 1, j + 1,
/// k + 1), zero in the margin, stored in rows along z in the layout that
/// becomes coefficient bricks in place (`BrickRows`: the rows of 8 x 8
/// planes and rows together, every length rounded up to whole bricks).
/// [`fit_volume_in_place`] turns it into the spline's coefficients and then
/// into coefficient bricks without a second array, and readers fill it row by
/// row ([`PaddedVolume::row_mut`]), so that a volume is held once.
#[derive(Debug, Clone, PartialEq)]
pub struct PaddedVolume {
    dims: [u32; 3],
    data: Vec<f32>,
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
        let stored = BrickRows::checked_len(dims.map(|d| u64::from(d) + 2));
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
        usize::try_from(stored).map_err(|_| too_large())?;
        Ok(Self::zeroed_counted(dims))
    }

    /// Zero samples whose memory the caller has counted.
    fn zeroed_counted(dims: [u32; 3]) -> Self {
        Self {
            dims,
            data: vec![0.0; Self::layout_of(dims).len()],
        }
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
        let mut padded = Self::zeroed_counted(volume.dims);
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
        let mut data = Vec::with_capacity(nx * ny * nz);
        for i in 0..nx {
            for j in 0..ny {
                let start = self.index(i as u32, j as u32, 0);
                data.extend_from_slice(&self.data[start..start + nz]);
            }
        }
        Volume { dims: self.dims, data }
    }

    /// The planes i = 0..nx, in order, for filling in parallel.
    pub(crate) fn par_planes_mut(&mut self) -> impl IndexedParallelIterator<Item = PlaneMut<'_>> {
        let nx = self.dims[0] as usize;
        let planes: Vec<PlaneMut<'_>> = self.planes_mut().into_iter().skip(1).take(nx).collect();
        planes.into_par_iter()
    }

    /// The planes i = 0..nx in runs of `planes` (the last may be shorter), in
    /// order, for filling in parallel a few planes at a time.
    pub(crate) fn par_plane_runs_mut(
        &mut self,
        planes: usize,
    ) -> impl IndexedParallelIterator<Item = Vec<PlaneMut<'_>>> {
        let nx = self.dims[0] as usize;
        let mut all = self.planes_mut().into_iter().skip(1).take(nx).peekable();
        let mut runs = Vec::new();
        while all.peek().is_some() {
            runs.push(all.by_ref().take(planes.max(1)).collect::<Vec<_>>());
        }
        runs.into_par_iter()
    }

    /// Every stored plane (the margin's and the padding's too), each as its
    /// pieces of 8 rows, in order.
    fn planes_mut(&mut self) -> Vec<PlaneMut<'_>> {
        let layout = self.layout();
        let (sz, nz) = (layout.strides[2], self.dims[2] as usize);
        let per_slab = layout.units_per_slab();
        let mut planes: Vec<PlaneMut<'_>> = Vec::with_capacity(layout.strides[0]);
        for slab in self.data.chunks_mut(per_slab * layout.unit_len()) {
            let first = planes.len();
            planes.extend((0..BRICK_EDGE_COEFFICIENTS).map(|_| PlaneMut {
                pieces: Vec::with_capacity(per_slab),
                sz,
                nz,
            }));
            for unit in slab.chunks_mut(layout.unit_len()) {
                for (a, piece) in unit.chunks_mut(BRICK_EDGE_COEFFICIENTS * sz).enumerate() {
                    planes[first + a].pieces.push(piece);
                }
            }
        }
        planes
    }

    /// Values along x, y and z with the margin: (nx + 2, ny + 2, nz + 2).
    fn extent(&self) -> [usize; 3] {
        self.dims.map(|d| d as usize + 2)
    }

    fn layout(&self) -> BrickRows {
        Self::layout_of(self.dims)
    }

    fn layout_of(dims: [u32; 3]) -> BrickRows {
        BrickRows::new(dims.map(|d| d + 2))
    }

    fn index(&self, i: u32, j: u32, k: u32) -> usize {
        self.layout().row(i as usize + 1, j as usize + 1) + k as usize + 1
    }

    /// The nz + 2 values of row (a, b), margin included (a and b count from
    /// the margin): after [`solve_in_place`], the coefficients c_{a-1, b-1, -1..=nz}.
    pub(crate) fn stored_row(&self, a: usize, b: usize) -> &[f32] {
        let start = self.layout().row(a, b);
        &self.data[start..start + self.extent()[2]]
    }
}

/// One plane of a [`PaddedVolume`], margin and padding included: its rows in
/// pieces of 8, each row `sz` values.
pub(crate) struct PlaneMut<'a> {
    pieces: Vec<&'a mut [f32]>,
    sz: usize,
    nz: usize,
}

impl PlaneMut<'_> {
    /// The nz samples of row j.
    pub(crate) fn row_mut(&mut self, j: usize) -> &mut [f32] {
        let (b, e) = (j + 1, BRICK_EDGE_COEFFICIENTS);
        let start = b % e * self.sz + 1;
        &mut self.pieces[b / e][start..start + self.nz]
    }

    /// The rows `rows` (each as [`PlaneMut::row_mut`] gives it), with their j, at once.
    pub(crate) fn rows_mut(&mut self, rows: std::ops::Range<usize>) -> impl Iterator<Item = (usize, &mut [f32])> {
        let nz = self.nz;
        self.all_rows()
            .enumerate()
            .skip(rows.start + 1)
            .take(rows.len())
            .map(move |(b, row)| (b - 1, &mut row[1..=nz]))
    }

    /// Every stored row of the plane, margin and padding included, in order.
    fn all_rows(&mut self) -> impl Iterator<Item = &mut [f32]> {
        let sz = self.sz;
        self.pieces.iter_mut().flat_map(move |piece| piece.chunks_mut(sz))
    }
}

/// The spline on `grid` (whose dims must equal the volume's) that interpolates
/// every sample at its cell centre.
pub fn fit_volume(volume: &Volume, grid: Grid) -> Result<Spline, FieldError> {
    fit_volume_in_place(PaddedVolume::from_volume(volume)?, grid)
}

/// [`fit_volume`] of padded samples, solved in place in f32: one tridiagonal
/// solve per grid line, along z and y plane by plane (a plane stays in cache
/// for both), then along x, one task per row of bricks along y, in parallel;
/// then rearranged into coefficient bricks in the same array, 8 x 8 rows at a time.
pub fn fit_volume_in_place(volume: PaddedVolume, grid: Grid) -> Result<Spline, FieldError> {
    if volume.dims != grid.dims {
        return Err(FieldError::bad_parameter(
            "volume",
            format!("shape {:?} does not match the grid's {:?}", volume.dims, grid.dims),
        ));
    }
    let extent = grid.dims.map(|n| n + 2);
    let solved = solve_in_place(volume);
    Spline::new(grid, CoefficientBricks::from_brick_rows(extent, solved.data))
}

/// The coefficients of the spline that interpolates `volume`'s samples, solved
/// in the samples' own array: coefficient c_{i,j,k} ends where sample (i, j, k)
/// was, the ghosts c_{-1} and c_{n} in the margin.
pub(crate) fn solve_in_place(mut volume: PaddedVolume) -> PaddedVolume {
    let [ex, ey, ez] = volume.extent();
    let [nx, ny, nz] = volume.dims.map(|d| d as usize);
    let (along_z, along_y) = (ThomasFactors::new(nz), ThomasFactors::new(ny));
    volume.par_planes_mut().for_each(|mut plane| {
        let mut rows: Vec<&mut [f32]> = plane.all_rows().take(ey).map(|row| &mut row[..ez]).collect();
        solve_plane(&mut rows, [ny, nz], &along_z, &along_y);
    });
    solve_along_x(&mut volume, ex, nx, &ThomasFactors::new(nx));
    volume
}

/// Lines along z solved together: their values are transposed into rows of this
/// many lanes, so that one solve runs across all of them.
const LINES_PER_GROUP: usize = 16;

/// Solves the lines along z of a plane's rows 1..=ny (`rows` holds its ny + 2
/// rows of nz + 2 values), then its lines along y (every column, the ghosts
/// along z included).
fn solve_plane(rows: &mut [&mut [f32]], [ny, nz]: [usize; 2], along_z: &ThomasFactors, along_y: &ThomasFactors) {
    let ez = nz + 2;
    let mut block = vec![0.0f32; ez * LINES_PER_GROUP];
    for first in (1..=ny).step_by(LINES_PER_GROUP) {
        let lines = LINES_PER_GROUP.min(ny + 1 - first);
        for l in 0..lines {
            for (m, &v) in rows[first + l].iter().enumerate() {
                block[m * LINES_PER_GROUP + l] = v;
            }
        }
        solve_rows(&mut block.chunks_mut(LINES_PER_GROUP).collect::<Vec<_>>(), nz, along_z);
        for l in 0..lines {
            for (m, v) in rows[first + l].iter_mut().enumerate() {
                *v = block[m * LINES_PER_GROUP + l];
            }
        }
    }
    solve_rows(rows, ny, along_y);
}

/// Solves the lines along x: one parallel task per row of bricks along y,
/// whose lanes are that row's 8 x `sz` values in each of the `ex` planes.
fn solve_along_x(volume: &mut PaddedVolume, ex: usize, nx: usize, along_x: &ThomasFactors) {
    let layout = volume.layout();
    let per_slab = layout.units_per_slab();
    let mut tasks: Vec<Vec<&mut [f32]>> = (0..per_slab).map(|_| Vec::with_capacity(ex)).collect();
    for (n, unit) in volume.data.chunks_mut(layout.unit_len()).enumerate() {
        let first_plane = n / per_slab * BRICK_EDGE_COEFFICIENTS;
        for (a, piece) in unit.chunks_mut(layout.unit_len() / BRICK_EDGE_COEFFICIENTS).enumerate() {
            if first_plane + a < ex {
                tasks[n % per_slab].push(piece);
            }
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
    fn padded_rows_planes_and_runs_read_back_every_sample() {
        // Several units along x and y, one partial; rows shorter than a brick.
        for dims in [[9, 17, 3], [1, 1, 1], [20, 6, 13]] {
            let v = volume_of(dims, |i, j, k| (i * 1000 + j * 10 + k) as f32);
            let mut padded = PaddedVolume::from_volume(&v).unwrap();
            assert_eq!(padded.to_volume(), v);
            for i in 0..dims[0] {
                for j in 0..dims[1] {
                    for k in 0..dims[2] {
                        assert_eq!(padded.get(i, j, k), v.get(i, j, k));
                    }
                }
            }
            // Planes and runs of planes give the same rows as row_mut.
            let rows: Vec<Vec<f32>> = padded
                .par_planes_mut()
                .flat_map_iter(|mut plane| {
                    (0..dims[1] as usize)
                        .map(move |j| plane.row_mut(j).to_vec())
                        .collect::<Vec<_>>()
                })
                .collect();
            let by_runs: Vec<Vec<f32>> = padded
                .par_plane_runs_mut(3)
                .flat_map_iter(|mut planes| {
                    let mut out = Vec::new();
                    for plane in &mut planes {
                        out.extend(plane.rows_mut(0..dims[1] as usize).map(|(_, r)| r.to_vec()));
                    }
                    out
                })
                .collect();
            let want: Vec<Vec<f32>> = v.data.chunks(dims[2] as usize).map(<[f32]>::to_vec).collect();
            assert_eq!(rows, want, "{dims:?}");
            assert_eq!(by_runs, want, "{dims:?}");
        }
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
