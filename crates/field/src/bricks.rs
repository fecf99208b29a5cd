//! Sparse storage of spline coefficients in bricks of 8^3.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};

use rayon::prelude::*;

/// Coefficients along one edge of a brick of [`CoefficientBricks`].
pub const BRICK_EDGE_COEFFICIENTS: usize = 8;
const BRICK_LEN: usize = BRICK_EDGE_COEFFICIENTS.pow(3);

/// The coefficients c_{i,j,k} of a spline, i = -1..nx (stored at a = i + 1),
/// kept in bricks of 8^3 so that a band-limited field stores only the bricks
/// near its surface. A coefficient that is not stored reads as NaN.
///
/// Inside a brick, coefficient (a, b, c) sits at `((a % 8) * 8 + b % 8) * 8 + c % 8`.
/// Equality compares the stored bits, so NaN (not stored) equals NaN.
#[derive(Debug, Clone)]
pub struct CoefficientBricks {
    extent: [u32; 3],
    slots: HashMap<[u32; 3], u32, BuildHasherDefault<BrickHasher>>,
    coords: Vec<[u32; 3]>,
    values: Vec<f32>,
}

impl PartialEq for CoefficientBricks {
    fn eq(&self, other: &Self) -> bool {
        self.extent == other.extent
            && self.slots == other.slots
            && self.coords == other.coords
            && self.values.len() == other.values.len()
            && self
                .values
                .iter()
                .zip(&other.values)
                .all(|(a, b)| a.to_bits() == b.to_bits())
    }
}

impl CoefficientBricks {
    /// An empty store for `extent` = (nx + 2, ny + 2, nz + 2) coefficients.
    pub fn new(extent: [u32; 3]) -> Self {
        Self {
            extent,
            slots: HashMap::default(),
            coords: Vec::new(),
            values: Vec::new(),
        }
    }

    /// The same store with `c` subtracted from every stored value (the
    /// coefficients of f - c: the basis sums to one), NaN left as it is.
    pub fn shifted(&self, c: f64) -> Self {
        let mut store = self.clone();
        store.shift(c);
        store
    }

    /// [`CoefficientBricks::shifted`] in place, in parallel.
    pub fn shift(&mut self, c: f64) {
        self.values.par_iter_mut().for_each(|v| *v = shifted_value(*v, c));
    }

    /// Every stored (not NaN) value.
    pub fn stored_values(&self) -> impl Iterator<Item = f32> + '_ {
        self.values.iter().copied().filter(|v| !v.is_nan())
    }

    /// [`CoefficientBricks::stored_values`] in parallel, in no fixed order.
    pub fn par_stored_values(&self) -> impl ParallelIterator<Item = f32> + '_ {
        self.values.par_iter().copied().filter(|v| !v.is_nan())
    }

    /// About `at_most` of the stored values, evenly strided (NaN left out), in
    /// parallel; every one where fewer are stored.
    pub fn par_sampled_values(&self, at_most: usize) -> impl ParallelIterator<Item = f32> + '_ {
        let stride = self.values.len().div_ceil(at_most.max(1)).max(1);
        self.values.par_iter().step_by(stride).copied().filter(|v| !v.is_nan())
    }

    /// The smallest and largest stored value, NaN left out; (inf, -inf) when none is stored.
    pub fn stored_range(&self) -> (f32, f32) {
        self.values.par_chunks(BRICK_LEN).map(value_range).reduce(
            || (f32::INFINITY, f32::NEG_INFINITY),
            |a, b| (a.0.min(b.0), a.1.max(b.1)),
        )
    }

    /// The number of coefficients along each axis.
    pub fn extent(&self) -> [u32; 3] {
        self.extent
    }

    /// Bricks along each axis.
    pub fn brick_extent(&self) -> [u32; 3] {
        self.extent.map(|n| n.div_ceil(BRICK_EDGE_COEFFICIENTS as u32))
    }

    /// The number of stored bricks.
    pub fn brick_count(&self) -> usize {
        self.coords.len()
    }

    /// Bytes used by the stored values and the brick map.
    pub fn bytes(&self) -> u64 {
        let values = self.values.len() * 4;
        let map = self.coords.len() * (12 + 16 + 12);
        (values + map) as u64
    }

    /// The brick coordinates, in the order the bricks were inserted.
    pub fn brick_coords(&self) -> &[[u32; 3]] {
        &self.coords
    }

    /// The smallest and largest stored (not NaN) value of each brick, in the
    /// order of [`CoefficientBricks::brick_coords`]; (inf, -inf) for a brick
    /// that holds none.
    pub(crate) fn brick_ranges(&self) -> Vec<(f32, f32)> {
        self.values.par_chunks(BRICK_LEN).map(value_range).collect()
    }

    /// Where brick `coord` is in the order of [`CoefficientBricks::brick_coords`], if stored.
    pub(crate) fn slot(&self, coord: [u32; 3]) -> Option<usize> {
        self.slots.get(&coord).map(|&slot| slot as usize)
    }

    /// The 512 values of the brick in `slot` (the order of
    /// [`CoefficientBricks::brick_coords`]).
    pub(crate) fn slot_values(&self, slot: usize) -> &[f32] {
        &self.values[slot * BRICK_LEN..(slot + 1) * BRICK_LEN]
    }

    /// The 512 values of brick `coord`, if stored.
    pub fn brick(&self, coord: [u32; 3]) -> Option<&[f32]> {
        let slot = *self.slots.get(&coord)? as usize;
        Some(&self.values[slot * BRICK_LEN..(slot + 1) * BRICK_LEN])
    }

    /// Stores (or replaces) brick `coord`; values beyond the extent are stored as NaN
    /// (not stored), as are NaN values.
    pub fn insert_brick(&mut self, coord: [u32; 3], values: &[f32]) {
        assert_eq!(values.len(), BRICK_LEN, "a brick holds 8^3 values");
        let slot = match self.slots.get(&coord) {
            Some(&slot) => slot as usize,
            None => {
                self.slots.insert(coord, self.coords.len() as u32);
                self.coords.push(coord);
                self.values.resize(self.values.len() + BRICK_LEN, f32::NAN);
                self.coords.len() - 1
            }
        };
        let out = &mut self.values[slot * BRICK_LEN..(slot + 1) * BRICK_LEN];
        for (m, (o, v)) in out.iter_mut().zip(values).enumerate() {
            let a = [0, 1, 2].map(|d| coord[d] as usize * BRICK_EDGE_COEFFICIENTS + [m / 64, m / 8 % 8, m % 8][d]);
            let inside = (0..3).all(|d| a[d] < self.extent[d] as usize);
            *o = if inside { *v } else { f32::NAN };
        }
    }

    /// The coefficient at storage index `a` (a = i + 1), or NaN where none is stored.
    pub fn get(&self, a: [i64; 3]) -> f32 {
        if (0..3).any(|d| a[d] < 0 || a[d] >= i64::from(self.extent[d])) {
            return f32::NAN;
        }
        let b = BRICK_EDGE_COEFFICIENTS as i64;
        let coord = [(a[0] / b) as u32, (a[1] / b) as u32, (a[2] / b) as u32];
        match self.brick(coord) {
            Some(v) => v[(((a[0] % b) * b + a[1] % b) * b + a[2] % b) as usize],
            None => f32::NAN,
        }
    }

    /// Copies the `size`^3 coefficients starting at storage index `origin` into
    /// `out` (index `(x * size + y) * size + z`), NaN where none is stored.
    pub fn gather(&self, origin: [i64; 3], size: usize, out: &mut [f32]) {
        out.fill(f32::NAN);
        let b = BRICK_EDGE_COEFFICIENTS as i64;
        let lo = origin.map(|o| o.max(0).div_euclid(b));
        let hi = [0, 1, 2].map(|d| (origin[d] + size as i64 - 1).min(i64::from(self.extent[d]) - 1));
        if (0..3).any(|d| hi[d] < origin[d].max(0)) {
            return;
        }
        for bx in lo[0]..=hi[0] / b {
            for by in lo[1]..=hi[1] / b {
                for bz in lo[2]..=hi[2] / b {
                    let Some(values) = self.brick([bx as u32, by as u32, bz as u32]) else {
                        continue;
                    };
                    self.copy_overlap(values, [bx, by, bz], origin, size, hi, out);
                }
            }
        }
    }

    fn copy_overlap(
        &self,
        values: &[f32],
        brick: [i64; 3],
        origin: [i64; 3],
        size: usize,
        hi: [i64; 3],
        out: &mut [f32],
    ) {
        let b = BRICK_EDGE_COEFFICIENTS as i64;
        let from = [0, 1, 2].map(|d| (brick[d] * b).max(origin[d]));
        let to = [0, 1, 2].map(|d| (brick[d] * b + b - 1).min(hi[d]));
        for x in from[0]..=to[0] {
            for y in from[1]..=to[1] {
                let src = ((x - brick[0] * b) * b + (y - brick[1] * b)) * b - brick[2] * b;
                let dst = ((x - origin[0]) * size as i64 + (y - origin[1])) * size as i64 - origin[2];
                for z in from[2]..=to[2] {
                    out[(dst + z) as usize] = values[(src + z) as usize];
                }
            }
        }
    }

    /// Builds bricks from a dense array of shape `extent` in C order.
    pub fn from_dense(extent: [u32; 3], dense: &[f32]) -> Self {
        let [ex, ey, ez] = extent.map(|n| n as usize);
        assert_eq!(dense.len(), ex * ey * ez, "dense array does not match the extent");
        let layout = BrickRows::new(extent);
        let mut rows = vec![0.0f32; layout.len()];
        for (row, values) in dense.chunks_exact(ez).enumerate() {
            let start = layout.row(row / ey, row % ey);
            rows[start..start + ez].copy_from_slice(values);
        }
        Self::from_brick_rows(extent, rows)
    }

    /// Every brick of an array of `extent` in the [`BrickRows`] layout (as
    /// `PaddedVolume` stores its samples): the array becomes the bricks'
    /// values in place, in x-major brick order, one unit of 8 x 8 rows at a
    /// time (a unit holds the bricks of one row of bricks along z), in
    /// parallel. Values beyond the extent become NaN (not stored).
    pub(crate) fn from_brick_rows(extent: [u32; 3], mut values: Vec<f32>) -> Self {
        let layout = BrickRows::new(extent);
        assert_eq!(
            values.len(),
            layout.len(),
            "array is not in the brick-row layout of the extent"
        );
        let be = extent.map(|n| n.div_ceil(BRICK_EDGE_COEFFICIENTS as u32));
        let coords: Vec<[u32; 3]> = (0..be[0])
            .flat_map(|bx| (0..be[1]).flat_map(move |by| (0..be[2]).map(move |bz| [bx, by, bz])))
            .collect();
        let slots = coords.iter().enumerate().map(|(n, &c)| (c, n as u32)).collect();
        let unit = layout.unit_len();
        if unit > 0 {
            values
                .par_chunks_mut(unit)
                .enumerate()
                .for_each_init(Vec::new, |rows, (n, values)| {
                    rows.clear();
                    rows.extend_from_slice(values);
                    layout.unit_to_bricks(n, rows, values);
                });
        }
        Self {
            extent,
            slots,
            coords,
            values,
        }
    }

    /// The number of coefficients inside the extent that are stored.
    pub fn stored_coefficients(&self) -> u64 {
        let mut n = 0u64;
        for &c in &self.coords {
            let along = [0, 1, 2].map(|d| {
                let start = c[d] as usize * BRICK_EDGE_COEFFICIENTS;
                (self.extent[d] as usize)
                    .saturating_sub(start)
                    .min(BRICK_EDGE_COEFFICIENTS) as u64
            });
            n += along[0] * along[1] * along[2];
        }
        n
    }
}

/// Hashes brick coordinates for the brick map: a multiply-rotate mix of their
/// words, several times faster than the standard library's SipHash on the
/// lookups of the active-cell search (the keys are not chosen by an adversary).
#[derive(Default)]
struct BrickHasher(u64);

impl Hasher for BrickHasher {
    fn write(&mut self, bytes: &[u8]) {
        for word in bytes.chunks(4) {
            let mut w = [0u8; 4];
            w[..word.len()].copy_from_slice(word);
            self.write_u32(u32::from_le_bytes(w));
        }
    }

    fn write_u32(&mut self, v: u32) {
        self.0 = (self.0.rotate_left(21) ^ u64::from(v)).wrapping_mul(0x9e37_79b9_7f4a_7c15);
    }

    fn write_usize(&mut self, v: usize) {
        self.write_u32(v as u32);
    }

    fn finish(&self) -> u64 {
        self.0 ^ (self.0 >> 29)
    }
}

/// A coefficient of f less `c`, rounded to f32 as [`CoefficientBricks::shifted`]
/// rounds it (NaN stays NaN): non-decreasing in `v`, so that the shifted range
/// of a set of values is the shift of its range.
pub(crate) fn shifted_value(v: f32, c: f64) -> f32 {
    (f64::from(v) - c) as f32
}

/// `n` rounded up to a whole number of bricks.
fn brick_aligned(n: usize) -> usize {
    n.div_ceil(BRICK_EDGE_COEFFICIENTS) * BRICK_EDGE_COEFFICIENTS
}

/// A dense array of coefficients (a, b, c) in rows along c, laid out so that
/// it becomes coefficient bricks in place: the rows of 8 consecutive a and 8
/// consecutive b (a "unit") lie together, (a % 8, b % 8) in C order, the units
/// by a / 8 then b / 8; every length is rounded up to whole bricks (rows of
/// `sz` values, `sy` rows a plane, `sx` planes), so that a unit has the values
/// of one row of bricks along z. A unit becomes its bricks with a copy that
/// stays in cache, where a plain C-order array needs a copy of 8 whole planes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct BrickRows {
    /// Values along each axis, the extent rounded up to whole bricks.
    pub(crate) strides: [usize; 3],
    extent: [usize; 3],
}

impl BrickRows {
    pub(crate) fn new(extent: [u32; 3]) -> Self {
        let extent = extent.map(|n| n as usize);
        Self {
            strides: extent.map(brick_aligned),
            extent,
        }
    }

    /// [`BrickRows::len`] for an extent that may not fit in memory: `None`
    /// where it overflows (checked before allocating).
    pub(crate) fn checked_len(extent: [u64; 3]) -> Option<u64> {
        extent.iter().try_fold(1u64, |n, &d| {
            let aligned = brick_aligned(usize::try_from(d).ok()?);
            n.checked_mul(aligned as u64)
        })
    }

    /// Values in all.
    pub(crate) fn len(&self) -> usize {
        self.strides.iter().product()
    }

    /// Values of a unit: 8 x 8 rows.
    pub(crate) fn unit_len(&self) -> usize {
        BRICK_EDGE_COEFFICIENTS * BRICK_EDGE_COEFFICIENTS * self.strides[2]
    }

    /// Units along b (rows of bricks along y).
    pub(crate) fn units_per_slab(&self) -> usize {
        self.strides[1] / BRICK_EDGE_COEFFICIENTS
    }

    /// Where row (a, b) starts.
    pub(crate) fn row(&self, a: usize, b: usize) -> usize {
        const E: usize = BRICK_EDGE_COEFFICIENTS;
        let unit = a / E * self.units_per_slab() + b / E;
        unit * self.unit_len() + (a % E * E + b % E) * self.strides[2]
    }

    /// Writes into `bricks` the bricks of unit `n` from its rows `rows`: brick
    /// z of the unit's row of bricks at `512 z`, NaN beyond the extent.
    fn unit_to_bricks(&self, n: usize, rows: &[f32], bricks: &mut [f32]) {
        const E: usize = BRICK_EDGE_COEFFICIENTS;
        let sz = self.strides[2];
        let (first_a, first_b) = (n / self.units_per_slab() * E, n % self.units_per_slab() * E);
        for (bz, brick) in bricks.chunks_exact_mut(BRICK_LEN).enumerate() {
            let first_c = bz * E;
            let run = E.min(self.extent[2].saturating_sub(first_c));
            for (row, out) in brick.chunks_exact_mut(E).enumerate() {
                let (a, b) = (row / E, row % E);
                if first_a + a < self.extent[0] && first_b + b < self.extent[1] {
                    let start = row * sz + first_c;
                    out[..run].copy_from_slice(&rows[start..start + run]);
                    out[run..].fill(f32::NAN);
                } else {
                    out.fill(f32::NAN);
                }
            }
        }
    }
}

/// The smallest and largest value of `values`, NaN left out ((inf, -inf) when
/// all are NaN), in lanes that the compiler turns into vector min and max.
pub(crate) fn value_range(values: &[f32]) -> (f32, f32) {
    const LANES: usize = 16;
    // `v < lo` is false for a NaN v: NaN never replaces a bound.
    let (mut lo, mut hi) = ([f32::INFINITY; LANES], [f32::NEG_INFINITY; LANES]);
    let mut take = |lane: usize, v: f32| {
        lo[lane] = if v < lo[lane] { v } else { lo[lane] };
        hi[lane] = if v > hi[lane] { v } else { hi[lane] };
    };
    let chunks = values.chunks_exact(LANES);
    let rest = chunks.remainder();
    for chunk in chunks {
        for (lane, &v) in chunk.iter().enumerate() {
            take(lane, v);
        }
    }
    for (lane, &v) in rest.iter().enumerate() {
        take(lane, v);
    }
    (
        lo.into_iter().fold(f32::INFINITY, f32::min),
        hi.into_iter().fold(f32::NEG_INFINITY, f32::max),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn value_ranges_leave_out_nan_as_a_filtered_fold_does() {
        // Lengths around the lane count, NaN at scattered places, and all NaN.
        for len in [0, 1, 15, 16, 17, 512, 1000] {
            let values: Vec<f32> = (0..len)
                .map(|i| match i % 7 {
                    3 => f32::NAN,
                    _ => ((i * 37 % 101) as f32 - 50.0) * 0.25,
                })
                .collect();
            let finite = values.iter().filter(|v| !v.is_nan());
            let expected = finite.fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &v| {
                (lo.min(v), hi.max(v))
            });
            assert_eq!(value_range(&values), expected, "{len} values");
            let nans = vec![f32::NAN; len];
            assert_eq!(value_range(&nans), (f32::INFINITY, f32::NEG_INFINITY), "{len} NaN");
        }
    }

    fn sample_dense(extent: [u32; 3]) -> Vec<f32> {
        let n = extent.iter().map(|&e| e as usize).product::<usize>();
        (0..n).map(|i| i as f32 * 0.5 - 7.0).collect()
    }

    #[test]
    fn dense_round_trip_through_get_and_gather() {
        let extent = [11, 9, 18];
        let dense = sample_dense(extent);
        let store = CoefficientBricks::from_dense(extent, &dense);
        assert_eq!(store.stored_coefficients(), dense.len() as u64);
        // Every value past the extent (the brick-aligned padding) is NaN, not stored.
        assert_eq!(store.stored_values().count(), dense.len());
        for a in 0..11i64 {
            for b in 0..9i64 {
                for c in 0..18i64 {
                    let want = dense[((a * 9 + b) * 18 + c) as usize];
                    assert_eq!(store.get([a, b, c]), want);
                }
            }
        }
        let mut block = vec![0.0; 10 * 10 * 10];
        store.gather([-1, 3, 7], 10, &mut block);
        for x in 0..10i64 {
            for y in 0..10i64 {
                for z in 0..10i64 {
                    let got = block[((x * 10 + y) * 10 + z) as usize];
                    let want = store.get([x - 1, y + 3, z + 7]);
                    assert!(got == want || (got.is_nan() && want.is_nan()), "{x} {y} {z}");
                }
            }
        }
    }

    #[test]
    fn brick_rows_give_every_row_its_own_place() {
        for extent in [[11, 19, 5], [8, 8, 8], [1, 2, 30]] {
            let layout = BrickRows::new(extent);
            let sz = layout.strides[2];
            let mut starts: Vec<usize> = (0..layout.strides[0])
                .flat_map(|a| (0..layout.strides[1]).map(move |b| layout.row(a, b)))
                .collect();
            assert!(
                starts.iter().all(|&s| s % sz == 0 && s + sz <= layout.len()),
                "{extent:?}"
            );
            starts.sort_unstable();
            starts.dedup();
            // Every row of the rounded-up extent has its own place, and together they fill the array.
            assert_eq!(starts.len() * sz, layout.len(), "{extent:?}");
        }
    }

    #[test]
    fn missing_bricks_read_as_nan() {
        let mut store = CoefficientBricks::new([20, 20, 20]);
        store.insert_brick([1, 0, 2], &[3.0; BRICK_LEN]);
        assert_eq!(store.get([8, 0, 16]), 3.0);
        assert!(store.get([0, 0, 0]).is_nan());
        assert!(store.get([8, 0, 24]).is_nan(), "beyond the extent");
        assert_eq!(store.stored_coefficients(), 8 * 8 * 4);
    }
}
