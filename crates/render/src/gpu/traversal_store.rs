//! The traversal's store on the device (built here on the host, read by
//! `shaders/traversal.wgsl`): the active cells in bricks of
//! [`BRICK_EDGE`]^3 cells, their polynomials as the B-spline coefficients that
//! neighbouring cells share.
//!
//! One array of 32-bit words, in three parts and an optional fourth:
//! - the **brick table**, one word per brick of the grid (z, y, x order): the
//!   index of the brick's record, or for an empty brick `EMPTY + d`, d its
//!   Chebyshev distance in bricks to the nearest occupied one (as
//!   [`crate::SparseCells`]' table);
//! - the **brick records**, [`RECORD_WORDS`] words per occupied brick: a 512-bit
//!   mask of its active cells (bit x + 8 y + 64 z), the index of its first
//!   stored sub-brick, which of its eight sub-bricks of [`SUB_EDGE_CELLS`]^3
//!   cells are stored (bit sx + 2 sy + 4 sz), and the box around its active
//!   cells;
//! - the **coefficients** of each sub-brick holding an active cell: the
//!   [`SUB_EDGE_COEFFICIENTS`]^3 B-spline coefficients its cells read (index
//!   (x * 6 + y) * 6 + z), f32 or f16 pairs;
//! - where the store holds a second field to colour by, **its coefficients**
//!   over the same sub-bricks in the same order and layout, always f32, a
//!   coefficient the field does not store as [`VALUE_MISSING`].
//!
//! A cell's 27 Bernstein values are a fixed linear map of the 27 coefficients
//! around it ([`cellmarch_field::BernsteinCell::from_bspline`]); the shader
//! applies it per cell. The coefficients are recovered here from the active
//! cells' Bernstein values by the inverse map (exact up to rounding), so that
//! the store needs only [`ActiveCells`], whatever level they were found at.

use cellmarch_field::{ActiveCells, Spline};
use rayon::prelude::*;

use crate::sparse::{EMPTY, mark_distances};
use crate::{Precision, RenderError, SPARSE_BRICK_EDGE_CELLS};

/// Cells along one edge of a brick (the CPU traversal's brick).
pub const BRICK_EDGE: u32 = SPARSE_BRICK_EDGE_CELLS;
/// Cells along one edge of a sub-brick, the unit of stored coefficients.
pub const SUB_EDGE_CELLS: u32 = 4;
/// Coefficients along one edge of a sub-brick: its cells read two more.
pub const SUB_EDGE_COEFFICIENTS: u32 = SUB_EDGE_CELLS + 2;
/// Coefficients of one sub-brick.
pub const SUB_COEFFICIENTS: u32 = SUB_EDGE_COEFFICIENTS.pow(3);
/// Words of a brick record: the mask, then the fields below.
pub const RECORD_WORDS: u32 = 20;
/// The record's word of the index of its first stored sub-brick.
pub const RECORD_FIRST_SUB: u32 = 16;
/// The record's word of its stored sub-bricks (8 bits).
pub const RECORD_OCCUPANCY: u32 = 17;
/// The record's words of the box around its active cells, lo and hi, in cells
/// from the brick's min corner (one byte per axis).
pub const RECORD_LO: u32 = 18;
/// See [`RECORD_LO`].
pub const RECORD_HI: u32 = 19;
/// Table entries from here up are empty bricks.
pub const EMPTY_BRICK: u32 = EMPTY;
/// The bits of a second field's coefficient that the field does not store
/// (a quiet NaN, compared as bits).
pub const VALUE_MISSING: u32 = 0x7fc0_0000;

/// Where the parts of the traversal's store lie and how large they are.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct StoreLayout {
    /// Bricks per axis.
    pub brick_dims: [u32; 3],
    /// Word address of the records (after the table's one word per brick).
    pub records_base: u64,
    /// Occupied bricks.
    pub records: u64,
    /// Word address of the coefficients.
    pub coef_base: u64,
    /// Stored sub-bricks.
    pub sub_bricks: u64,
    /// Words per sub-brick.
    pub sub_words: u32,
    /// Word address of the second field's coefficients
    /// (`SUB_COEFFICIENTS` f32 per sub-brick), where the store holds one.
    pub values_base: Option<u64>,
    /// The coefficients' precision.
    pub precision: Precision,
    /// The box of the active cells, in cells from the grid's min corner (lo, hi).
    pub bounds: ([u32; 3], [u32; 3]),
    /// Active cells.
    pub active_cells: u64,
}

impl StoreLayout {
    /// Words of the whole store.
    pub fn words(&self) -> u64 {
        let values = self
            .values_base
            .map_or(0, |_| self.sub_bricks * u64::from(SUB_COEFFICIENTS));
        self.coef_base + self.sub_bricks * u64::from(self.sub_words) + values
    }

    /// Bytes of the brick table, the records and the coefficients (the
    /// field's, and any second field's).
    pub fn part_bytes(&self) -> [u64; 3] {
        [
            self.records_base * 4,
            (self.coef_base - self.records_base) * 4,
            (self.words() - self.coef_base) * 4,
        ]
    }
}

/// The store's words and layout.
pub struct TraversalStore {
    /// Every word, table first.
    pub words: Vec<u32>,
    /// The layout.
    pub layout: StoreLayout,
}

/// One active cell's place: its brick, its sub-brick and cell within it.
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
struct Place {
    brick: u64,
    sub: u8,
    cell_in_sub: u8,
    bit: u16,
    n: u32,
}

impl TraversalStore {
    /// The store of `active` in `precision`, with the coefficients of the
    /// second field `values` (on the same grid) where given; refused where its
    /// words would not be addressable in 32 bits or would not fit the host's
    /// memory, or where the grids' dimensions differ.
    pub fn new(active: &ActiveCells, precision: Precision, values: Option<&Spline>) -> Result<Self, RenderError> {
        let grid = active.grid();
        if let Some(v) = values {
            crate::sparse::same_grid("--color-by field", v, grid)?;
        }
        let brick_dims = grid.dims.map(|n| n.div_ceil(BRICK_EDGE));
        let table_len = crate::sparse::brick_table_entries(brick_dims)?;
        let places = places(active, brick_dims);
        let records = count_runs(&places, |p| p.brick);
        let sub_bricks = count_runs(&places, |p| (p.brick, p.sub));
        let sub_words = match precision {
            Precision::F32 => SUB_COEFFICIENTS,
            Precision::F16 => SUB_COEFFICIENTS.div_ceil(2),
        };
        let records_base = table_len as u64;
        let coef_base = records_base + records as u64 * u64::from(RECORD_WORDS);
        let values_base = values.map(|_| coef_base + sub_bricks as u64 * u64::from(sub_words));
        let layout = StoreLayout {
            brick_dims,
            records_base,
            records: records as u64,
            coef_base,
            sub_bricks: sub_bricks as u64,
            sub_words,
            values_base,
            precision,
            bounds: bounds(active),
            active_cells: active.len() as u64,
        };
        let words = layout.words();
        if words > u64::from(u32::MAX) {
            return Err(RenderError::TooLarge {
                what: format!(
                    "the traversal's store of {} active cells on a grid of {:?} cells (word addresses are 32-bit)",
                    active.len(),
                    grid.dims
                ),
                needed: words * 4,
                available: u64::from(u32::MAX) * 4,
            });
        }
        let available = cellmarch_field::available_memory();
        if words * 4 > available {
            return Err(RenderError::HostMemory {
                what: format!("the traversal's store of {} active cells", active.len()),
                needed: words * 4,
                available,
            });
        }
        let mut all = vec![0u32; words as usize];
        let (table, rest) = all.split_at_mut(table_len);
        let (record_words, coefficients) = rest.split_at_mut(records * RECORD_WORDS as usize);
        let (coefficients, second) = coefficients.split_at_mut(sub_bricks * sub_words as usize);
        fill_records(&places, table, record_words);
        mark_distances(table, brick_dims);
        fill_coefficients(active, &places, coefficients, precision);
        if let Some(values) = values {
            fill_values(active, &places, values, second);
        }
        Ok(Self { words: all, layout })
    }
}

/// Every active cell's place, sorted by brick, sub-brick and cell.
fn places(active: &ActiveCells, brick_dims: [u32; 3]) -> Vec<Place> {
    let mut places: Vec<Place> = (0..active.len())
        .into_par_iter()
        .map(|n| {
            let c = active.cell_index(n);
            let b = c.map(|v| u64::from(v / BRICK_EDGE));
            let l = c.map(|v| v % BRICK_EDGE);
            let s = l.map(|v| v / SUB_EDGE_CELLS);
            let w = l.map(|v| v % SUB_EDGE_CELLS);
            Place {
                brick: (b[2] * u64::from(brick_dims[1]) + b[1]) * u64::from(brick_dims[0]) + b[0],
                sub: (s[0] + 2 * s[1] + 4 * s[2]) as u8,
                cell_in_sub: (w[0] + SUB_EDGE_CELLS * (w[1] + SUB_EDGE_CELLS * w[2])) as u8,
                bit: (l[0] + BRICK_EDGE * (l[1] + BRICK_EDGE * l[2])) as u16,
                n: n as u32,
            }
        })
        .collect();
    places.par_sort_unstable();
    places
}

/// How many runs of equal `key` the sorted `places` hold.
fn count_runs<K: PartialEq>(places: &[Place], key: impl Fn(&Place) -> K) -> usize {
    places
        .iter()
        .enumerate()
        .filter(|(i, p)| *i == 0 || key(&places[i - 1]) != key(p))
        .count()
}

/// The box of the active cells, in cells (hi exclusive); empty at the origin when none.
fn bounds(active: &ActiveCells) -> ([u32; 3], [u32; 3]) {
    if active.is_empty() {
        return ([0; 3], [0; 3]);
    }
    (0..active.len())
        .into_par_iter()
        .map(|n| {
            let c = active.cell_index(n);
            (c, c.map(|v| v + 1))
        })
        .reduce(
            || ([u32::MAX; 3], [0; 3]),
            |a, b| {
                (
                    std::array::from_fn(|i| a.0[i].min(b.0[i])),
                    std::array::from_fn(|i| a.1[i].max(b.1[i])),
                )
            },
        )
}

/// The table's record indices and the records of the occupied bricks.
fn fill_records(places: &[Place], table: &mut [u32], records: &mut [u32]) {
    table.fill(EMPTY);
    let mut record = usize::MAX;
    let mut sub_bricks = 0u32;
    for (i, p) in places.iter().enumerate() {
        let new_brick = i == 0 || places[i - 1].brick != p.brick;
        if new_brick {
            record = record.wrapping_add(1);
            table[p.brick as usize] = record as u32;
            let r = &mut records[record * RECORD_WORDS as usize..(record + 1) * RECORD_WORDS as usize];
            r[RECORD_FIRST_SUB as usize] = sub_bricks;
            r[RECORD_LO as usize] = pack_bytes([BRICK_EDGE; 3]);
            r[RECORD_HI as usize] = 0;
        }
        let r = &mut records[record * RECORD_WORDS as usize..(record + 1) * RECORD_WORDS as usize];
        if new_brick || places[i - 1].sub != p.sub {
            sub_bricks += 1;
            r[RECORD_OCCUPANCY as usize] |= 1 << p.sub;
        }
        let bit = u32::from(p.bit);
        r[(bit / 32) as usize] |= 1 << (bit % 32);
        let at = [
            bit % BRICK_EDGE,
            bit / BRICK_EDGE % BRICK_EDGE,
            bit / (BRICK_EDGE * BRICK_EDGE),
        ];
        let (lo, hi) = (unpack_bytes(r[RECORD_LO as usize]), unpack_bytes(r[RECORD_HI as usize]));
        r[RECORD_LO as usize] = pack_bytes(std::array::from_fn(|a| lo[a].min(at[a])));
        r[RECORD_HI as usize] = pack_bytes(std::array::from_fn(|a| hi[a].max(at[a] + 1)));
    }
}

fn pack_bytes(v: [u32; 3]) -> u32 {
    v[0] | v[1] << 8 | v[2] << 16
}

fn unpack_bytes(w: u32) -> [u32; 3] {
    [w & 255, w >> 8 & 255, w >> 16 & 255]
}

/// Each stored sub-brick's coefficients, from the Bernstein values of its
/// active cells (a coefficient read by several cells takes the last one's).
fn fill_coefficients(active: &ActiveCells, places: &[Place], out: &mut [u32], precision: Precision) {
    let starts = sub_brick_starts(places);
    let sub_words = out.len() / (starts.len() - 1).max(1);
    out.par_chunks_mut(sub_words.max(1))
        .zip(starts.par_windows(2))
        .for_each(|(words, run)| {
            let mut values = [0.0f32; SUB_COEFFICIENTS as usize];
            for p in &places[run[0]..run[1]] {
                let c = u32::from(p.cell_in_sub);
                let at = [
                    c % SUB_EDGE_CELLS,
                    c / SUB_EDGE_CELLS % SUB_EDGE_CELLS,
                    c / (SUB_EDGE_CELLS * SUB_EDGE_CELLS),
                ];
                let bspline = bernstein_to_bspline(&active.cells()[p.n as usize].0);
                for (k, &v) in bspline.iter().enumerate() {
                    let (i, j, l) = (k as u32 / 9, k as u32 / 3 % 3, k as u32 % 3);
                    let e = SUB_EDGE_COEFFICIENTS;
                    values[(((at[0] + i) * e + at[1] + j) * e + at[2] + l) as usize] = v as f32;
                }
            }
            encode(&values, precision, words);
        });
}

/// The first place of each stored sub-brick, and the end.
fn sub_brick_starts(places: &[Place]) -> Vec<usize> {
    (0..places.len())
        .filter(|&i| i == 0 || (places[i - 1].brick, places[i - 1].sub) != (places[i].brick, places[i].sub))
        .chain(std::iter::once(places.len()))
        .collect()
}

/// Each stored sub-brick's coefficients of the second field `values`, f32
/// ([`VALUE_MISSING`] where it stores none).
fn fill_values(active: &ActiveCells, places: &[Place], values: &Spline, out: &mut [u32]) {
    let starts = sub_brick_starts(places);
    let e = SUB_EDGE_COEFFICIENTS as usize;
    out.par_chunks_mut(SUB_COEFFICIENTS as usize)
        .zip(starts.par_windows(2))
        .for_each(|(words, run)| {
            // The sub-brick's min corner cell, whose first coefficient has its index.
            let cell = active.cell_index(places[run[0]].n as usize);
            let origin = cell.map(|v| i64::from(v - v % SUB_EDGE_CELLS));
            let mut block = [0.0f32; SUB_COEFFICIENTS as usize];
            values.coefficients().gather(origin, e, &mut block);
            for (w, v) in words.iter_mut().zip(block) {
                *w = if v.is_nan() { VALUE_MISSING } else { v.to_bits() };
            }
        });
}

/// Writes `values` into `words` as f32 bits or f16 pairs (low half first),
/// f16 values clamped to its finite range.
fn encode(values: &[f32], precision: Precision, words: &mut [u32]) {
    match precision {
        Precision::F32 => words.iter_mut().zip(values).for_each(|(w, v)| *w = v.to_bits()),
        Precision::F16 => {
            let half = |v: f32| u32::from(half::f16::from_f32(v.clamp(-65504.0, 65504.0)).to_bits());
            for (w, pair) in words.iter_mut().zip(values.chunks(2)) {
                *w = half(pair[0]) | pair.get(1).map_or(0, |&v| half(v)) << 16;
            }
        }
    }
}

/// The 27 B-spline coefficients of a cell from its 27 Bernstein values (both
/// index 9 x + 3 y + z): per axis the inverse of b = ((c0 + c1) / 2, c1,
/// (c1 + c2) / 2), c = (2 b0 - b1, b1, 2 b2 - b1).
pub fn bernstein_to_bspline(b: &[f32; 27]) -> [f64; 27] {
    let mut c: [f64; 27] = std::array::from_fn(|k| f64::from(b[k]));
    for stride in [1, 3, 9] {
        for k in 0..27 {
            if k / stride % 3 == 0 {
                let (b0, b1, b2) = (c[k], c[k + stride], c[k + 2 * stride]);
                c[k] = 2.0 * b0 - b1;
                c[k + 2 * stride] = 2.0 * b2 - b1;
            }
        }
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;
    use cellmarch_field::{ActiveSearch, BernsteinCell, NoProgress, Scene, fit_scene};

    #[test]
    fn the_inverse_map_recovers_a_cells_bspline_coefficients() {
        let c: [f64; 27] = std::array::from_fn(|k| ((k * 7919) % 23) as f64 * 0.25 - 2.0);
        let b = BernsteinCell::from_bspline(&c);
        let back = bernstein_to_bspline(&b.0);
        for k in 0..27 {
            assert!((back[k] - c[k]).abs() < 1e-5, "{k}: {} against {}", back[k], c[k]);
        }
    }

    /// The store read as the shader reads it: the Bernstein values of cell `c`.
    fn read_cell(store: &TraversalStore, c: [u32; 3]) -> Option<[f32; 27]> {
        let l = &store.layout;
        let b = c.map(|v| v / BRICK_EDGE);
        let index = (b[2] * l.brick_dims[1] + b[1]) * l.brick_dims[0] + b[0];
        let entry = store.words[index as usize];
        if entry >= EMPTY_BRICK {
            return None;
        }
        let record = (l.records_base + u64::from(entry) * u64::from(RECORD_WORDS)) as usize;
        let at = c.map(|v| v % BRICK_EDGE);
        let bit = at[0] + BRICK_EDGE * (at[1] + BRICK_EDGE * at[2]);
        if store.words[record + (bit / 32) as usize] >> (bit % 32) & 1 == 0 {
            return None;
        }
        let s = at.map(|v| v / SUB_EDGE_CELLS);
        let sub = s[0] + 2 * s[1] + 4 * s[2];
        let occupied = store.words[record + RECORD_OCCUPANCY as usize];
        let slot = store.words[record + RECORD_FIRST_SUB as usize] + (occupied & ((1 << sub) - 1)).count_ones();
        let base = l.coef_base as usize + slot as usize * l.sub_words as usize;
        let coefficient = |i: u32| match l.precision {
            Precision::F32 => f32::from_bits(store.words[base + i as usize]),
            Precision::F16 => {
                let w = store.words[base + (i / 2) as usize];
                half::f16::from_bits((w >> (16 * (i % 2))) as u16).to_f32()
            }
        };
        let w = at.map(|v| v % SUB_EDGE_CELLS);
        let e = SUB_EDGE_COEFFICIENTS;
        let c: [f64; 27] = std::array::from_fn(|k| {
            let (i, j, m) = (k as u32 / 9, k as u32 / 3 % 3, k as u32 % 3);
            f64::from(coefficient(((w[0] + i) * e + w[1] + j) * e + w[2] + m))
        });
        Some(BernsteinCell::from_bspline(&c).0)
    }

    #[test]
    fn every_active_cell_reads_back_its_polynomial_and_no_other_cell_is_found() {
        let spline = fit_scene(Scene::Torus, 21, &NoProgress).unwrap();
        let active = spline.active_cells(ActiveSearch::Exact, &NoProgress);
        for (precision, tolerance) in [(Precision::F32, 1e-6), (Precision::F16, 2e-3)] {
            let store = TraversalStore::new(&active, precision, None).unwrap();
            let scale = active
                .cells()
                .iter()
                .flat_map(|c| c.0)
                .fold(0.0f32, |m, v| m.max(v.abs()));
            for n in 0..active.len() {
                let got = read_cell(&store, active.cell_index(n)).expect("active");
                for (k, (g, w)) in got.iter().zip(active.cells()[n].0).enumerate() {
                    assert!(
                        (g - w).abs() <= tolerance * scale,
                        "{precision:?} cell {n} value {k}: {g} against {w}"
                    );
                }
            }
            let g = active.grid();
            let mut inactive = 0;
            for k in 0..g.dims[2] {
                for j in 0..g.dims[1] {
                    for i in 0..g.dims[0] {
                        if active.find([i, j, k]).is_none() {
                            assert!(read_cell(&store, [i, j, k]).is_none(), "{:?}", [i, j, k]);
                            inactive += 1;
                        }
                    }
                }
            }
            assert!(inactive > 0);
            let (lo, hi) = store.layout.bounds;
            for n in 0..active.len() {
                let c = active.cell_index(n);
                assert!((0..3).all(|a| lo[a] <= c[a] && c[a] < hi[a]));
            }
        }
    }

    #[test]
    fn an_empty_set_of_cells_makes_a_store_of_empty_bricks() {
        let spline = fit_scene(Scene::Sphere, 12, &NoProgress).unwrap();
        let active = spline.level_set(100.0).active_cells(ActiveSearch::Exact, &NoProgress);
        assert!(active.is_empty());
        let store = TraversalStore::new(&active, Precision::F32, None).unwrap();
        assert_eq!((store.layout.records, store.layout.sub_bricks), (0, 0));
        assert!(store.words.iter().all(|&w| w >= EMPTY_BRICK));
    }
}
