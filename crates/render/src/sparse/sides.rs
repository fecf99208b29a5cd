//! The side of f = 0 at every point the sparse traversal's active cells leave
//! out, so that a ray's cap is settled where it enters the kept region
//! ([`SparseCells::keep_sides`]).
//!
//! Where the cells are every cell the surface may cross
//! ([`cellmarch_field::ActiveCells::is_complete`]), f has no zero in an
//! inactive cell, faces included. So an inactive cell lies wholly on one side,
//! found from f at its centre; and a connected run of empty bricks lies on one
//! side too, found once per run by a flood fill over the brick table.

use cellmarch_field::Spline;
use glam::DVec3;
use rayon::prelude::*;

use super::{Brick, EMPTY, SPARSE_BRICK_EDGE_CELLS, SparseCells};

/// Cells along a brick's edge, as a `usize`.
const EDGE: usize = SPARSE_BRICK_EDGE_CELLS as usize;
/// Coefficients along the edge of the block a brick's cells read.
const BLOCK: usize = EDGE + 2;

/// Which side of f = 0 each point outside the active cells lies on.
#[derive(Debug, Clone)]
pub(super) struct OutsideSides {
    /// Per brick record: bit x + 8 y + 64 z is set where that inactive cell
    /// lies inside (f >= 0).
    cells: Vec<[u64; 8]>,
    /// Per brick table entry, one bit: set where the empty brick lies inside.
    empty: Vec<u64>,
}

impl OutsideSides {
    /// The sides of `cells`' inactive cells and empty bricks, from `spline`;
    /// `None` where the field cannot tell a side somewhere (beyond its band,
    /// where its table of sides did not fit in memory).
    pub(super) fn new(cells: &SparseCells, spline: &Spline) -> Option<Self> {
        let bricks = record_bricks(cells);
        let dims = cells.grid.dims;
        let sides: Option<Vec<[u64; 8]>> = (bricks.par_iter().zip(&cells.bricks))
            .map(|(&b, record)| inactive_sides(spline, dims, b, record))
            .collect();
        Some(Self {
            cells: sides?,
            empty: empty_sides(cells, spline)?,
        })
    }

    /// Whether the point `p` (in cells from the grid's min corner, inside the
    /// grid) lies inside, from the active cell there (its polynomial) or the
    /// side kept for where it lies.
    #[inline(always)]
    pub(super) fn is_inside(&self, cells: &SparseCells, p: DVec3) -> bool {
        let dims = cells.grid.dims;
        let cell: [u32; 3] = std::array::from_fn(|a| (p[a].floor().max(0.0) as u32).min(dims[a] - 1));
        let brick = cell.map(|v| v / SPARSE_BRICK_EDGE_CELLS);
        let index = super::brick_index(cells.brick_dims, brick);
        let slot = cells.table[index as usize];
        if slot >= EMPTY {
            return self.empty[(index / 64) as usize] >> (index % 64) & 1 == 1;
        }
        let n = SPARSE_BRICK_EDGE_CELLS;
        let bit = cell[0] % n + n * (cell[1] % n) + n * n * (cell[2] % n);
        match cells.bricks[slot as usize].cell(bit) {
            Some(at) => {
                let corner = DVec3::from_array(cell.map(f64::from));
                cells.cells[at].poly.eval(p - corner) >= 0.0
            }
            None => self.cells[slot as usize][(bit / 64) as usize] >> (bit % 64) & 1 == 1,
        }
    }

    /// Bytes held.
    pub(super) fn bytes(&self) -> u64 {
        (self.cells.len() * size_of::<[u64; 8]>() + self.empty.len() * size_of::<u64>()) as u64
    }
}

/// Bytes [`OutsideSides::new`] takes for `cells` at most: the sides, the
/// records' bricks, and the flood fill's marks and queue.
pub(super) fn sides_bytes(cells: &SparseCells) -> u64 {
    let (records, entries) = (cells.bricks.len() as u64, cells.table.len() as u64);
    records * (size_of::<[u64; 8]>() + size_of::<[u32; 3]>()) as u64 + entries.div_ceil(64) * 16 + entries * 8
}

/// The brick (grid indices) of each brick record, in the records' order.
pub(super) fn record_bricks(cells: &SparseCells) -> Vec<[u32; 3]> {
    let mut out = vec![[0; 3]; cells.bricks.len()];
    let [nx, ny, _] = cells.brick_dims.map(u64::from);
    for (i, &slot) in cells.table.iter().enumerate() {
        if let Some(b) = out.get_mut(slot as usize) {
            let i = i as u64;
            *b = [i % nx, i / nx % ny, i / (nx * ny)].map(|v| v as u32);
        }
    }
    out
}

/// The inside bits of the inactive cells of brick `b`, from f at each one's
/// centre: from the block of coefficients its cells read, or where the
/// field stores not all of a cell's, from `spline`'s sides.
fn inactive_sides(spline: &Spline, dims: [u32; 3], b: [u32; 3], record: &Brick) -> Option<[u64; 8]> {
    let origin = b.map(|v| v * SPARSE_BRICK_EDGE_CELLS);
    let mut block = vec![0.0f32; BLOCK * BLOCK * BLOCK];
    spline.coefficients().gather(origin.map(i64::from), BLOCK, &mut block);
    let mut bits = [0u64; 8];
    for bit in 0..(EDGE * EDGE * EDGE) as u32 {
        let at = [
            bit as usize % EDGE,
            bit as usize / EDGE % EDGE,
            bit as usize / (EDGE * EDGE),
        ];
        let cell: [u32; 3] = std::array::from_fn(|a| origin[a] + at[a] as u32);
        if (0..3).any(|a| cell[a] >= dims[a]) || record.cell(bit).is_some() {
            continue;
        }
        // The cell's 27 coefficients (index 9 x + 3 y + z) from the block.
        let c: [f64; 27] = std::array::from_fn(|n| {
            let (i, j, k) = (n / 9, n / 3 % 3, n % 3);
            f64::from(block[((at[0] + i) * BLOCK + at[1] + j) * BLOCK + at[2] + k])
        });
        let f = Spline::local_value(&c, DVec3::splat(0.5));
        let inside = match f.is_nan() {
            false => f >= 0.0,
            true => spline.is_inside(spline.grid().cell_centre(cell.map(i64::from)))?,
        };
        bits[(bit / 64) as usize] |= u64::from(inside) << (bit % 64);
    }
    Some(bits)
}

/// The inside bits of the empty bricks: one side per face-connected run of
/// them, from f at the centre of the first cell of its first brick.
fn empty_sides(cells: &SparseCells, spline: &Spline) -> Option<Vec<u64>> {
    let words = cells.table.len().div_ceil(64);
    let (mut inside, mut seen) = (vec![0u64; words], vec![0u64; words]);
    let dims = cells.brick_dims.map(u64::from);
    let strides = [1, dims[0], dims[0] * dims[1]];
    let is_empty = |i: u64| cells.table[i as usize] >= EMPTY;
    let mut queue = Vec::new();
    for start in 0..cells.table.len() as u64 {
        if !is_empty(start) || seen[(start / 64) as usize] >> (start % 64) & 1 == 1 {
            continue;
        }
        let b = [start % dims[0], start / dims[0] % dims[1], start / strides[2]];
        let first = b.map(|v| (v * u64::from(SPARSE_BRICK_EDGE_CELLS)) as i64);
        let side = spline.is_inside(spline.grid().cell_centre(first))?;
        seen[(start / 64) as usize] |= 1 << (start % 64);
        queue.push(start);
        while let Some(i) = queue.pop() {
            inside[(i / 64) as usize] |= u64::from(side) << (i % 64);
            let at = [i % dims[0], i / dims[0] % dims[1], i / strides[2]];
            for axis in 0..3 {
                for next in [at[axis].checked_sub(1), Some(at[axis] + 1).filter(|&v| v < dims[axis])] {
                    let Some(v) = next else { continue };
                    let j = i - at[axis] * strides[axis] + v * strides[axis];
                    if is_empty(j) && seen[(j / 64) as usize] >> (j % 64) & 1 == 0 {
                        seen[(j / 64) as usize] |= 1 << (j % 64);
                        queue.push(j);
                    }
                }
            }
        }
    }
    Some(inside)
}

#[cfg(test)]
mod tests {
    use super::*;
    use cellmarch_field::{ActiveSearch, NoProgress, Scene, fit_scene};

    /// At points spread over the domain, the kept sides give the side of f
    /// that the field gives, wherever f is clear of 0 (by 1e-6 of its range:
    /// next to the surface the cell's f32 polynomial may round either way):
    /// in active cells, inactive cells of occupied bricks and empty bricks,
    /// over the band-limited fits of a torus and the holey sphere.
    #[test]
    fn the_kept_sides_are_the_fields() {
        for (scene, res) in [(Scene::Torus, 40), (Scene::HoleySphere, 72)] {
            let spline = fit_scene(scene, res, &NoProgress).unwrap();
            let active = spline.active_cells(ActiveSearch::Exact, &NoProgress);
            let mut cells = SparseCells::new(&active).unwrap();
            assert!(cells.keep_sides(&spline).unwrap());
            let sides = cells.sides.as_ref().expect("kept");
            let g = *spline.grid();
            let scale = spline
                .coefficients()
                .par_stored_values()
                .map(f32::abs)
                .reduce(|| 0.0, f32::max);
            let mut state = 0x2545_f491_4f6c_dd1du64;
            let mut next = || {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                (state >> 11) as f64 / (1u64 << 53) as f64
            };
            let (mut compared, mut inside) = (0, 0);
            // Points in empty bricks, inactive cells of occupied ones, active cells.
            let mut kinds = [0; 3];
            for _ in 0..20_000 {
                let p = DVec3::new(next(), next(), next()) * DVec3::from_array(g.dims.map(f64::from));
                let cell = p.floor().as_uvec3().to_array();
                let slot = cells.table[super::super::brick_index(cells.brick_dims, cell.map(|v| v / 8)) as usize];
                let n = SPARSE_BRICK_EDGE_CELLS;
                kinds[match cells.bricks.get(slot as usize) {
                    None => 0,
                    Some(b) => {
                        1 + usize::from(
                            b.cell(cell[0] % n + n * (cell[1] % n) + n * n * (cell[2] % n))
                                .is_some(),
                        )
                    }
                }] += 1;
                let Some(f) = spline.eval(g.min + p * g.h) else {
                    // Beyond the band: the field's own side.
                    let want = spline.is_inside(g.min + p * g.h).unwrap();
                    assert_eq!(sides.is_inside(&cells, p), want, "{scene:?} at {p}");
                    continue;
                };
                if f.abs() < 1e-6 * f64::from(scale) {
                    continue;
                }
                compared += 1;
                inside += usize::from(f >= 0.0);
                assert_eq!(sides.is_inside(&cells, p), f >= 0.0, "{scene:?} at {p}: f = {f}");
            }
            assert!(
                compared > 1000 && inside > 100 && compared - inside > 100,
                "{scene:?}: {inside} of {compared}"
            );
            assert!(kinds.iter().all(|&k| k > 100), "{scene:?}: {kinds:?}");
        }
    }
}
