//! The search for active cells and the sparse store of their polynomials.

use rayon::prelude::*;

use crate::bricks::{BRICK_EDGE_COEFFICIENTS, shifted_value};
use crate::{BernsteinCell, Grid, Progress, Spline, morton_decode, morton_encode};

/// How active cells are found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ActiveSearch {
    /// Beyond the paper: a cell is dropped only when all 27 Bernstein control
    /// values have the same strict sign, which proves that f has no zero there.
    Exact,
    /// The paper's Sect. 3.1: `samples`^3 samples per cell at u = m / (samples - 1)
    /// (corners and faces included); active where both signs or a zero occur.
    /// Only cells the exact test keeps are sampled: the others cannot show a sign
    /// change, so the result is the same as sampling every cell.
    Sampled {
        /// Samples along each axis of a cell, at least 2.
        samples: u32,
    },
}

impl ActiveSearch {
    /// The name used on the command line.
    pub fn name(&self) -> &'static str {
        match self {
            ActiveSearch::Exact => "exact",
            ActiveSearch::Sampled { .. } => "sampled",
        }
    }
}

/// Bytes used by each part of an [`ActiveCells`] store.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MemoryReport {
    /// The sorted Morton keys (the map from cell index to array index).
    pub keys: u64,
    /// The 27 f32 Bernstein values per active cell.
    pub coefficients: u64,
}

impl MemoryReport {
    /// All parts together.
    pub fn total(&self) -> u64 {
        self.keys + self.coefficients
    }
}

/// The active cells of a spline: one contiguous array of 27 coefficients per
/// cell, and the sorted Morton keys of the cells, so that cell index -> array
/// index is a binary search.
#[derive(Debug, Clone, PartialEq)]
pub struct ActiveCells {
    grid: Grid,
    keys: Vec<u64>,
    cells: Vec<BernsteinCell>,
    complete: bool,
}

impl ActiveCells {
    /// Cells from (Morton key, Bernstein form) chunks whose keys ascend across and within chunks.
    pub(crate) fn from_chunks(grid: Grid, chunks: Vec<Vec<(u64, BernsteinCell)>>, complete: bool) -> Self {
        let total = chunks.iter().map(Vec::len).sum();
        let mut keys = Vec::with_capacity(total);
        let mut cells = Vec::with_capacity(total);
        for (k, c) in chunks.into_iter().flatten() {
            keys.push(k);
            cells.push(c);
        }
        debug_assert!(keys.windows(2).all(|w| w[0] < w[1]));
        Self {
            grid,
            keys,
            cells,
            complete,
        }
    }

    /// Whether these are every cell the surface may cross: found by the exact
    /// search over a field whose stored bricks are whole
    /// ([`Spline::stores_whole_bricks`]; a band-limited field's band holds its
    /// surface). Only then does f keep one sign along a segment that meets
    /// none of them (the sparse traversals' caps rest on it).
    pub fn is_complete(&self) -> bool {
        self.complete
    }

    /// The grid the cells belong to.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// The number of active cells.
    pub fn len(&self) -> usize {
        self.keys.len()
    }

    /// Whether no cell is active.
    pub fn is_empty(&self) -> bool {
        self.keys.is_empty()
    }

    /// The Morton keys, ascending.
    pub fn keys(&self) -> &[u64] {
        &self.keys
    }

    /// The cells' Bernstein forms, in key order.
    pub fn cells(&self) -> &[BernsteinCell] {
        &self.cells
    }

    /// Cell indices (i, j, k) of active cell number `n`.
    pub fn cell_index(&self, n: usize) -> [u32; 3] {
        morton_decode(self.keys[n])
    }

    /// The array index of cell `cell`, if active.
    pub fn find(&self, cell: [u32; 3]) -> Option<usize> {
        self.keys.binary_search(&morton_encode(cell)).ok()
    }

    /// Bytes per part.
    pub fn memory(&self) -> MemoryReport {
        MemoryReport {
            keys: (self.keys.len() * size_of::<u64>()) as u64,
            coefficients: (self.cells.len() * size_of::<BernsteinCell>()) as u64,
        }
    }
}

impl Spline {
    /// The active cells by `search`, over every cell whose 27 coefficients are stored.
    pub fn active_cells(&self, search: ActiveSearch, progress: &dyn Progress) -> ActiveCells {
        search_blocks(self, &block_ranges(self), 0.0, search, progress)
    }
}

/// A brick of coefficients and the range of every coefficient that the cells
/// of its block (the 8^3 cells whose first coefficient lies in it) read: its
/// own and those of its next bricks along each axis. A cell with a missing
/// coefficient is never active, so every active cell's values lie in it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct BlockRange {
    pub(crate) brick: [u32; 3],
    lo: f32,
    hi: f32,
}

impl BlockRange {
    /// Whether a cell of the block may hold the level f = `iso`: the range of
    /// its coefficients shifted by `iso` (as [`Spline::level_set`] shifts
    /// them, so rounded alike) holds 0. False for a NaN `iso`.
    /// The smallest and largest coefficient its cells read.
    pub(crate) fn range(&self) -> (f32, f32) {
        (self.lo, self.hi)
    }

    pub(crate) fn may_hold(&self, iso: f64) -> bool {
        shifted_value(self.lo, iso) <= 0.0 && shifted_value(self.hi, iso) >= 0.0
    }
}

/// Every stored brick's [`BlockRange`], in Morton order of the bricks: one
/// pass over the coefficients (each brick's range) and eight lookups a brick.
pub(crate) fn block_ranges(spline: &Spline) -> Vec<BlockRange> {
    let coefficients = spline.coefficients();
    let mut bricks = coefficients.brick_coords().to_vec();
    bricks.par_sort_unstable_by_key(|&c| morton_encode(c));
    let ranges = coefficients.brick_ranges();
    bricks
        .par_iter()
        .map(|&b| {
            let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
            for corner in 0..8u32 {
                let c = [b[0] + (corner >> 2 & 1), b[1] + (corner >> 1 & 1), b[2] + (corner & 1)];
                if let Some(slot) = coefficients.slot(c) {
                    lo = lo.min(ranges[slot].0);
                    hi = hi.max(ranges[slot].1);
                }
            }
            BlockRange { brick: b, lo, hi }
        })
        .collect()
}

/// The active cells by `search` of the level f = `iso`, from the blocks of
/// `blocks` whose range holds it: the same cells and values, bit for bit, as
/// `spline.level_set(iso).active_cells(search)` (each block's coefficients are
/// shifted as the level set shifts them, then searched alike).
pub(crate) fn search_blocks(
    spline: &Spline,
    blocks: &[BlockRange],
    iso: f64,
    search: ActiveSearch,
    progress: &dyn Progress,
) -> ActiveCells {
    let selected: Vec<[u32; 3]> = blocks.iter().filter(|b| b.may_hold(iso)).map(|b| b.brick).collect();
    progress.start(&format!("{} active-cell search", search.name()), selected.len() as u64);
    let sampler = match search {
        ActiveSearch::Exact => None,
        ActiveSearch::Sampled { samples } => Some(Sampler::new(samples)),
    };
    let chunks: Vec<Vec<(u64, BernsteinCell)>> = selected
        .par_iter()
        .map(|&b| {
            if progress.cancelled() {
                return Vec::new();
            }
            let found = active_in_block(spline, b, iso, sampler.as_ref());
            progress.advance(1);
            found
        })
        .collect();
    progress.finish();
    let complete = sampler.is_none() && spline.stores_whole_bricks();
    ActiveCells::from_chunks(*spline.grid(), chunks, complete)
}

/// Active cells of the level f = `iso` in the 8^3 block of cells whose first
/// coefficients sit in brick `b`.
fn active_in_block(spline: &Spline, b: [u32; 3], iso: f64, sampler: Option<&Sampler>) -> Vec<(u64, BernsteinCell)> {
    let mut block = gather_block(spline, b);
    if iso != 0.0 {
        block.iter_mut().for_each(|v| *v = shifted_value(*v, iso));
    }
    // The Bernstein values are averages of the B-spline coefficients: when those
    // share one strict sign, so do the Bernstein values, and the cell is inactive.
    // The block's 3x3x3 ranges find the other cells in three separable passes.
    let ranges = CellRanges::of_block(&block);
    let mut found = Vec::with_capacity(64);
    for (cell, local) in block_cells(spline.grid().dims, b) {
        if !ranges.may_contain_zero(local) {
            continue;
        }
        let Some(c) = gather_cell(&block, local) else {
            continue;
        };
        let bern = BernsteinCell::from_bspline(&c);
        let active = bern.may_contain_zero() && sampler.is_none_or(|s| s.sign_change(&bern));
        if active {
            found.push((morton_encode(cell), bern));
        }
    }
    found
}

/// Side of the block of coefficients that the cells of one brick read.
const BLOCK: usize = BRICK_EDGE_COEFFICIENTS + 2;

/// The (BRICK_EDGE_COEFFICIENTS + 2)^3 coefficients that the cells of brick `b`
/// read, NaN where none is stored.
pub(crate) fn gather_block(spline: &Spline, b: [u32; 3]) -> Vec<f32> {
    let origin = b.map(|c| i64::from(c) * BRICK_EDGE_COEFFICIENTS as i64);
    let mut block = vec![0.0f32; BLOCK * BLOCK * BLOCK];
    spline.coefficients().gather(origin, BLOCK, &mut block);
    block
}

/// The block-local position of each Morton index within a brick: bits 0, 3,
/// 6 give x, bits 1, 4, 7 give y, bits 2, 5, 8 give z (as [`morton_decode`]).
const BRICK_MORTON: [[u8; 3]; BRICK_EDGE_COEFFICIENTS.pow(3)] = {
    let mut table = [[0u8; 3]; BRICK_EDGE_COEFFICIENTS.pow(3)];
    let mut local = 0;
    while local < table.len() {
        let mut axis = 0;
        while axis < 3 {
            let mut bit = 0;
            while 3 * bit + axis < 9 {
                table[local][axis] |= (((local >> (3 * bit + axis)) & 1) << bit) as u8;
                bit += 1;
            }
            axis += 1;
        }
        local += 1;
    }
    table
};

/// The cells of brick `b` inside a grid of `dims` cells, in Morton order: each
/// cell's index and its block-local position.
pub(crate) fn block_cells(dims: [u32; 3], b: [u32; 3]) -> impl Iterator<Item = ([u32; 3], [usize; 3])> {
    BRICK_MORTON.iter().filter_map(move |p| {
        let cell = [0, 1, 2].map(|d| b[d] * BRICK_EDGE_COEFFICIENTS as u32 + u32::from(p[d]));
        (0..3).all(|d| cell[d] < dims[d]).then_some((cell, p.map(usize::from)))
    })
}

/// Where each of a cell's 27 coefficients lies in its block, from the first.
const CELL_OFFSETS: [usize; 27] = {
    let mut offsets = [0; 27];
    let mut n = 0;
    while n < 27 {
        offsets[n] = ((n / 9) * BLOCK + n / 3 % 3) * BLOCK + n % 3;
        n += 1;
    }
    offsets
};

/// The 27 coefficients of the cell at block-local position `p`, unless one is missing.
pub(crate) fn gather_cell(block: &[f32], p: [usize; 3]) -> Option<[f64; 27]> {
    let first = (p[0] * BLOCK + p[1]) * BLOCK + p[2];
    let window = &block[first..=first + CELL_OFFSETS[26]];
    let values: [f32; 27] = std::array::from_fn(|n| window[CELL_OFFSETS[n]]);
    if values.iter().any(|v| v.is_nan()) {
        return None;
    }
    let mut c = [0.0f64; 27];
    for (d, &v) in c.iter_mut().zip(&values) {
        *d = f64::from(v);
    }
    Some(c)
}

/// Cells along each axis of a brick.
const CELLS: usize = BRICK_EDGE_COEFFICIENTS;

/// The range of the 27 B-spline coefficients of each cell of a brick, from its
/// block of coefficients: a running minimum and maximum of width 3 along z,
/// then y, then x. A missing (NaN) coefficient widens its cells' ranges to
/// everything, so that those cells are left to [`gather_cell`] to drop.
struct CellRanges {
    lo: [f32; CELLS * CELLS * CELLS],
    hi: [f32; CELLS * CELLS * CELLS],
}

impl CellRanges {
    fn of_block(block: &[f32]) -> Self {
        let mut lo = [0.0f32; BLOCK * BLOCK * BLOCK];
        let mut hi = [0.0f32; BLOCK * BLOCK * BLOCK];
        for ((l, h), &v) in lo.iter_mut().zip(&mut hi).zip(block) {
            (*l, *h) = if v.is_nan() {
                (f32::NEG_INFINITY, f32::INFINITY)
            } else {
                (v, v)
            };
        }
        // Filled in place, not returned and moved: each array is 2 KB.
        let mut ranges = Self {
            lo: [0.0; CELLS * CELLS * CELLS],
            hi: [0.0; CELLS * CELLS * CELLS],
        };
        running_3d(&lo, |a, b| if b < a { b } else { a }, &mut ranges.lo);
        running_3d(&hi, |a, b| if b > a { b } else { a }, &mut ranges.hi);
        ranges
    }

    /// Whether the cell at brick-local position `p` may hold the zero level:
    /// no strict sign shared by its coefficients.
    fn may_contain_zero(&self, p: [usize; 3]) -> bool {
        let n = (p[0] * CELLS + p[1]) * CELLS + p[2];
        self.lo[n] <= 0.0 && self.hi[n] >= 0.0
    }
}

/// `pick` (the smaller or the larger of two) over each 3x3x3 window of a
/// `BLOCK`^3 array (C order), giving a `CELLS`^3 array: window (x, y, z)
/// covers x..x + 3, y..y + 3, z..z + 3.
fn running_3d(
    block: &[f32; BLOCK * BLOCK * BLOCK],
    pick: impl Fn(f32, f32) -> f32 + Copy,
    out: &mut [f32; CELLS * CELLS * CELLS],
) {
    let window = |v: &[f32], at: usize, stride: usize| pick(pick(v[at], v[at + stride]), v[at + 2 * stride]);
    let mut along_z = [0.0f32; BLOCK * BLOCK * CELLS];
    for (row, out) in along_z.chunks_exact_mut(CELLS).enumerate() {
        for (z, o) in out.iter_mut().enumerate() {
            *o = window(block, row * BLOCK + z, 1);
        }
    }
    let mut along_y = [0.0f32; BLOCK * CELLS * CELLS];
    for x in 0..BLOCK {
        for y in 0..CELLS {
            for z in 0..CELLS {
                along_y[(x * CELLS + y) * CELLS + z] = window(&along_z, (x * BLOCK + y) * CELLS + z, CELLS);
            }
        }
    }
    let plane = CELLS * CELLS;
    for (n, o) in out.iter_mut().enumerate() {
        *o = window(&along_y, n, plane);
    }
}

/// Evaluates a Bernstein cell on a uniform s^3 lattice, one axis at a time.
pub(crate) struct Sampler {
    basis: Vec<[f32; 3]>,
}

impl Sampler {
    pub(crate) fn new(samples: u32) -> Self {
        let s = samples.max(2) as usize;
        let basis = (0..s)
            .map(|m| {
                let u = m as f32 / (s - 1) as f32;
                let v = 1.0 - u;
                [v * v, 2.0 * u * v, u * u]
            })
            .collect();
        Self { basis }
    }

    /// Whether the samples show both signs or a zero.
    pub(crate) fn sign_change(&self, cell: &BernsteinCell) -> bool {
        let s = self.basis.len();
        let c = &cell.0;
        let (mut pos, mut neg) = (false, false);
        let mut yz = [0.0f32; 9];
        for bx in &self.basis {
            for (n, v) in yz.iter_mut().enumerate() {
                *v = bx[0] * c[n] + bx[1] * c[9 + n] + bx[2] * c[18 + n];
            }
            for by in &self.basis {
                let z: [f32; 3] = std::array::from_fn(|r| by[0] * yz[r] + by[1] * yz[3 + r] + by[2] * yz[6 + r]);
                for bz in &self.basis[..s] {
                    let v = bz[0] * z[0] + bz[1] * z[1] + bz[2] * z[2];
                    if v == 0.0 {
                        return true;
                    }
                    pos |= v > 0.0;
                    neg |= v < 0.0;
                }
                if pos && neg {
                    return true;
                }
            }
        }
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{NoProgress, Scene, fit_scene};
    use glam::DVec3;
    use proptest::prelude::*;

    fn dense_sign_change(cell: &BernsteinCell, s: usize) -> bool {
        let (mut pos, mut neg) = (false, false);
        for a in 0..s {
            for b in 0..s {
                for c in 0..s {
                    let u = DVec3::new(a as f64, b as f64, c as f64) / (s - 1) as f64;
                    let v = cell.eval(u);
                    pos |= v >= 0.0;
                    neg |= v <= 0.0;
                }
            }
        }
        pos && neg
    }

    fn random_spline(dims: [u32; 3], offset: f32, seed: u64) -> Spline {
        crate::test_util::random_spline(dims, DVec3::ZERO, DVec3::ONE, offset, seed)
    }

    fn check_properties(spline: &Spline, max_ratio: Option<f64>) {
        let exact = spline.active_cells(ActiveSearch::Exact, &NoProgress);
        let sampled = spline.active_cells(ActiveSearch::Sampled { samples: 4 }, &NoProgress);
        // sampled is a subset of exact.
        for n in 0..sampled.len() {
            assert!(exact.find(sampled.cell_index(n)).is_some());
        }
        // Every cell where dense sampling sees a sign change is in exact.
        let dims = spline.grid().dims;
        let mut dense_count = 0usize;
        for i in 0..dims[0] {
            for j in 0..dims[1] {
                for k in 0..dims[2] {
                    let Some(cell) = spline.cell_bernstein([i, j, k]) else {
                        continue;
                    };
                    if dense_sign_change(&cell, 16) {
                        dense_count += 1;
                        assert!(exact.find([i, j, k]).is_some(), "cell {i},{j},{k} missing");
                    }
                }
            }
        }
        if let Some(ratio) = max_ratio {
            assert!(
                exact.len() as f64 <= ratio * dense_count as f64,
                "exact {} vs dense {dense_count}",
                exact.len()
            );
        }
        assert!(exact.keys().windows(2).all(|w| w[0] < w[1]), "keys sorted and unique");
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(12))]
        #[test]
        fn properties_hold_on_random_fields(seed in 0u64..1000, offset in -1.0f32..1.0) {
            check_properties(&random_spline([9, 10, 11], offset, seed), None);
        }
    }

    #[test]
    fn properties_hold_on_the_built_in_scenes() {
        for scene in Scene::ALL {
            let s = fit_scene(scene, 40, &NoProgress).unwrap();
            check_properties(&s, Some(2.0));
        }
    }

    /// The search as it was before the block ranges: every cell's 27
    /// coefficients gathered and tested one by one, in Morton order.
    fn cell_by_cell(spline: &Spline, search: ActiveSearch) -> Vec<(u64, BernsteinCell)> {
        let sampler = match search {
            ActiveSearch::Exact => None,
            ActiveSearch::Sampled { samples } => Some(Sampler::new(samples)),
        };
        let dims = spline.grid().dims;
        let mut found = Vec::new();
        for i in 0..dims[0] {
            for j in 0..dims[1] {
                for k in 0..dims[2] {
                    let Some(c) = spline.cell_bspline([i, j, k]) else {
                        continue;
                    };
                    let lo = c.iter().copied().fold(f64::INFINITY, f64::min);
                    let hi = c.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                    if lo > 0.0 || hi < 0.0 {
                        continue;
                    }
                    let bern = BernsteinCell::from_bspline(&c);
                    if bern.may_contain_zero() && sampler.as_ref().is_none_or(|s| s.sign_change(&bern)) {
                        found.push((morton_encode([i, j, k]), bern));
                    }
                }
            }
        }
        found.sort_unstable_by_key(|&(key, _)| key);
        found
    }

    fn check_same_as_cell_by_cell(spline: &Spline) {
        for search in [ActiveSearch::Exact, ActiveSearch::Sampled { samples: 4 }] {
            let found = spline.active_cells(search, &NoProgress);
            let want = cell_by_cell(spline, search);
            assert_eq!(found.keys(), want.iter().map(|w| w.0).collect::<Vec<_>>(), "{search:?}");
            assert!(found.cells().iter().zip(&want).all(|(a, b)| *a == b.1), "{search:?}");
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(10))]
        #[test]
        fn the_block_ranges_keep_exactly_the_cells_tested_one_by_one_on_random_volumes(
            seed in 0u64..1000,
            offset in -0.6f32..0.6,
            dims in prop::array::uniform3(1u32..21),
        ) {
            // Smooth random volumes (sums of a few waves), so that some cells hold the level.
            let mut rng = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            let mut next = || {
                rng = rng.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                (rng >> 40) as f32 / (1u64 << 24) as f32
            };
            let waves: Vec<[f32; 4]> = (0..3).map(|_| [next() * 2.0, next() * 2.0, next() * 2.0, next() * 6.0]).collect();
            let mut data = Vec::new();
            for i in 0..dims[0] {
                for j in 0..dims[1] {
                    for k in 0..dims[2] {
                        let p = [i, j, k].map(|v| v as f32);
                        let v: f32 = waves.iter().map(|w| (w[0] * p[0] + w[1] * p[1] + w[2] * p[2] + w[3]).sin()).sum();
                        data.push(v / 3.0 + offset);
                    }
                }
            }
            let grid = Grid::new(dims, DVec3::ZERO, DVec3::from_array(dims.map(f64::from))).unwrap();
            let spline = crate::fit_volume(&crate::Volume::new(dims, data).unwrap(), grid).unwrap();
            check_same_as_cell_by_cell(&spline);
        }
    }

    #[test]
    fn the_block_ranges_keep_exactly_the_cells_tested_one_by_one_on_the_built_in_scenes() {
        for scene in Scene::ALL {
            check_same_as_cell_by_cell(&fit_scene(scene, 40, &NoProgress).unwrap());
        }
        check_same_as_cell_by_cell(&random_spline([17, 9, 24], 0.2, 5));
    }

    #[test]
    fn the_brick_tables_give_morton_positions_and_coefficient_offsets() {
        for (local, p) in BRICK_MORTON.iter().enumerate() {
            assert_eq!(p.map(u32::from), morton_decode(local as u64), "Morton index {local}");
        }
        let mut block = vec![0.0f32; BLOCK * BLOCK * BLOCK];
        for (n, v) in block.iter_mut().enumerate() {
            *v = n as f32;
        }
        let c = gather_cell(&block, [1, 2, 3]).expect("no NaN");
        for (n, &v) in c.iter().enumerate() {
            let at = ((1 + n / 9) * BLOCK + 2 + n / 3 % 3) * BLOCK + 3 + n % 3;
            assert_eq!(v, at as f64, "coefficient {n}");
        }
        block[((1 + 2) * BLOCK + 2 + 1) * BLOCK + 3] = f32::NAN;
        assert_eq!(gather_cell(&block, [1, 2, 3]), None);
    }

    #[test]
    fn stored_cells_match_their_spline_and_memory_is_counted() {
        let s = fit_scene(Scene::Torus, 24, &NoProgress).unwrap();
        let a = s.active_cells(ActiveSearch::Exact, &NoProgress);
        assert!(!a.is_empty());
        for n in (0..a.len()).step_by(7) {
            assert_eq!(Some(a.cells()[n]), s.cell_bernstein(a.cell_index(n)));
            assert_eq!(a.find(a.cell_index(n)), Some(n));
        }
        let m = a.memory();
        assert_eq!(m.keys, 8 * a.len() as u64);
        assert_eq!(m.coefficients, 108 * a.len() as u64);
    }

    /// The exact search over whole bricks finds every cell that may hold the
    /// surface; the sampled one may miss some, and a brick with a missing
    /// coefficient may hide a crossing in the cells it drops.
    #[test]
    fn only_the_exact_search_over_whole_bricks_is_complete() {
        let whole = random_spline([12, 12, 12], 0.0, 3);
        assert!(whole.stores_whole_bricks());
        assert!(whole.active_cells(ActiveSearch::Exact, &NoProgress).is_complete());
        assert!(
            whole
                .level_set(0.1)
                .active_cells(ActiveSearch::Exact, &NoProgress)
                .is_complete()
        );
        let sampled = whole.active_cells(ActiveSearch::Sampled { samples: 4 }, &NoProgress);
        assert!(!sampled.is_complete());
        let mut holed = whole.coefficients().clone();
        let mut brick = holed.brick([0, 0, 0]).unwrap().to_vec();
        brick[9] = f32::NAN;
        holed.insert_brick([0, 0, 0], &brick);
        let holed = Spline::new(*whole.grid(), holed).unwrap();
        assert!(!holed.stores_whole_bricks());
        assert!(!holed.active_cells(ActiveSearch::Exact, &NoProgress).is_complete());
    }

    #[test]
    fn constant_fields_have_no_active_cells() {
        for offset in [-5.0, 5.0] {
            let s = random_spline([4, 4, 4], offset, 1);
            assert!(s.active_cells(ActiveSearch::Exact, &NoProgress).is_empty());
        }
    }
}
