//! The fast CPU renderer: each ray walks the active cells front to back through
//! a two-level sparse grid, and the first cell with a root ends it.
//!
//! The grid is cut into bricks of [`SPARSE_BRICK_EDGE_CELLS`]^3 cells. A dense
//! table holds, per brick, the index of its record or, for an empty brick, how
//! far the nearest occupied one is; a record holds a 512-bit mask of its active
//! cells and the position of its first cell in one array where the cells of a brick lie
//! together, in mask order (so a cell's position is the record's plus the set
//! bits below its own), each cell's surface box and coefficients in one record
//! (the box clipped when a ray first reaches the cell: most active cells lie
//! behind others, and clipping every one cost more than the frame).
//! Only the pixels whose rays can meet the box around the active cells are
//! traced. A ray is clipped to that box, then a 3D DDA in cell units steps from
//! brick to brick and, inside an occupied one, from cell to cell (an empty cell
//! costs one bit test), as NanoVDB's hierarchical DDA does. An empty brick d
//! bricks (Chebyshev distance) from the nearest occupied one lies in a cube of
//! empty bricks 2 d - 1 wide, which the ray leaves in one jump (proximity
//! clouds, Cohen & Sheffer 1994): at 512^3 most rays would otherwise step
//! through dozens of empty bricks. In each active cell the segment is solved as
//! by [`crate::trace_active`], the simple per-cell oracle: `exact` inside the
//! cell's surface box, or the `proposed` march over the whole cell. Tiles of
//! pixels run in parallel (rayon, [`crate::cpu`]'s `render_pixels`).

mod sides;

use cellmarch_field::{ActiveCells, BernsteinCell, Grid, LanedCell, Spline, SurfaceBox};
use std::sync::atomic::{AtomicU64, Ordering};

use glam::{DVec3, Vec3A};
use rayon::prelude::*;

use crate::camera::{Camera, PixelRect};
use crate::coloring::curvature_of_f32;
use crate::cpu::{
    Asked, PixelHit, RaySpan, SegmentSolver, Settles, Traced, exact_segment, outward, render_traced, within,
};
use crate::error::RenderError;
use crate::march::march_cell;
use crate::output::{CapState, RenderOutput};
use crate::settings::{ColorBy, RenderSettings};

/// Cells along one edge of a brick of the sparse traversal ([`SparseCells`]).
pub const SPARSE_BRICK_EDGE_CELLS: u32 = 8;

/// Table entries from here up are empty bricks: `EMPTY + d` for one whose
/// nearest occupied brick is d >= 1 bricks away (Chebyshev distance, counted up
/// to [`MAX_SKIP`]); entries below are indices of brick records.
pub(crate) const EMPTY: u32 = u32::MAX - MAX_SKIP;

/// The largest distance an empty brick's table entry holds.
pub(crate) const MAX_SKIP: u32 = 255;

/// Bricks along each axis of a grid of `cell_dims` cells.
pub(crate) fn brick_dims(cell_dims: [u32; 3]) -> [u32; 3] {
    cell_dims.map(|n| n.div_ceil(SPARSE_BRICK_EDGE_CELLS))
}

/// The table entry of brick `b` of `brick_dims`, x fastest, in 64 bits: a grid
/// of 2^20 cells per axis has 2^51 bricks.
#[inline(always)]
pub(crate) fn brick_index(brick_dims: [u32; 3], b: [u32; 3]) -> u64 {
    crate::dense::linear_index(brick_dims, b)
}

/// The entries of the dense brick table of `brick_dims` bricks (one u32
/// each), counted in 64 bits; refused with [`RenderError::HostMemory`] before
/// anything is allocated where the table would not fit in the host's
/// available memory (`cellmarch_field::available_memory`).
pub(crate) fn brick_table_entries(brick_dims: [u32; 3]) -> Result<usize, RenderError> {
    let entries = brick_dims.iter().try_fold(1u64, |n, &d| n.checked_mul(u64::from(d)));
    let needed = entries
        .and_then(|n| n.checked_mul(size_of::<u32>() as u64))
        .unwrap_or(u64::MAX);
    // Past the address space (a 32-bit host), nothing can be allocated.
    let addressable = entries
        .and_then(|n| usize::try_from(n).ok())
        .filter(|n| n.checked_mul(size_of::<u32>()).is_some());
    let available = cellmarch_field::available_memory();
    match addressable {
        Some(n) if needed <= available => Ok(n),
        _ => {
            let [x, y, z] = brick_dims;
            Err(RenderError::HostMemory {
                what: format!(
                    "a brick table of {x}x{y}x{z} bricks ({SPARSE_BRICK_EDGE_CELLS}^3 cells each, a u32 per brick)"
                ),
                needed,
                available,
            })
        }
    }
}

/// Refuses the field `spline` that `what` gives where its grid's cells are
/// not those of `grid`, the cells' grid.
pub(crate) fn same_grid(what: &'static str, spline: &Spline, grid: &Grid) -> Result<(), RenderError> {
    let (a, b) = (spline.grid().dims, grid.dims);
    if a != b {
        return Err(RenderError::BadSetting {
            what,
            message: format!("its grid is {a:?} cells; the rendered field's is {b:?} (expected the same grid)"),
        });
    }
    Ok(())
}

/// Refuses `what` where `needed` bytes exceed the host's available memory.
fn check_host_memory(needed: u64, what: impl FnOnce() -> String) -> Result<(), RenderError> {
    let available = cellmarch_field::available_memory();
    if needed > available {
        return Err(RenderError::HostMemory {
            what: what(),
            needed,
            available,
        });
    }
    Ok(())
}

/// Host bytes [`SparseCells::new`] takes per active cell, at most: its sort
/// key, its [`Cell`] and a brick record.
const BYTES_PER_ACTIVE_CELL: u64 = (size_of::<(u64, u32, u32)>() + size_of::<Cell>() + size_of::<Brick>()) as u64;

/// One brick with active cells.
#[derive(Debug, Clone, Copy)]
struct Brick {
    /// Bit x + 8 y + 64 z is set when that cell of the brick is active.
    mask: [u64; 8],
    /// Position in [`SparseCells::cells`] of the first cell of each mask word.
    first: [u32; 8],
    /// The box around its active cells, in cells from the brick's min corner.
    lo: [u8; 3],
    hi: [u8; 3],
}

impl Brick {
    /// The position in [`SparseCells::cells`] of the brick's cell `bit`, if active.
    fn cell(&self, bit: u32) -> Option<usize> {
        let (word, within) = ((bit / 64) as usize, bit % 64);
        let mask = self.mask[word];
        if mask >> within & 1 == 0 {
            return None;
        }
        Some((self.first[word] + (mask & ((1u64 << within) - 1)).count_ones()) as usize)
    }
}

/// One active cell as the traversal reads it: its surface box and its
/// polynomial in one record of two cache lines (aligned), so that the box's
/// test and the solve that follows read adjacent lines.
#[derive(Debug)]
#[repr(C, align(64))]
struct Cell {
    /// The surface box, clipped the first time a ray reaches the cell (most
    /// active cells lie behind others and are never reached): a [`LazyBox`] code.
    surface: AtomicU64,
    poly: BernsteinCell,
}

impl Clone for Cell {
    fn clone(&self) -> Self {
        Self {
            surface: AtomicU64::new(self.surface.load(Ordering::Relaxed)),
            poly: self.poly,
        }
    }
}

impl Cell {
    fn new(poly: BernsteinCell) -> Self {
        Self {
            surface: AtomicU64::new(LazyBox::NOT_CLIPPED),
            poly,
        }
    }

    /// The surface box, lo x, y, z then hi x, y, z, in 1/255 of the cell edge
    /// ([`SurfaceBox`]); `None` when clipping shows the cell holds no zero.
    /// Clipped on the first call and kept: rays that race to a cell compute
    /// the same box, and one word holds it, so relaxed ordering is enough.
    #[inline(always)]
    fn surface(&self) -> Option<[u8; 6]> {
        let code = self.surface.load(Ordering::Relaxed);
        if code != LazyBox::NOT_CLIPPED {
            return LazyBox::decode(code);
        }
        let clipped = self.poly.surface_box().map(|b: SurfaceBox| {
            let (lo, hi) = (b.lo, b.hi);
            [lo[0], lo[1], lo[2], hi[0], hi[1], hi[2]]
        });
        self.surface.store(LazyBox::encode(clipped), Ordering::Relaxed);
        clipped
    }
}

/// A second field's form in one active cell, laid out to be evaluated three
/// lines at a time, in two cache lines of their own.
#[derive(Debug, Clone)]
#[repr(C, align(128))]
struct ValueForm(LanedCell);

/// The one-word code of a cell's surface box: 0 before clipping, else a flag
/// bit with the six bytes below it, or the flag of a cell without a zero.
struct LazyBox;

impl LazyBox {
    const NOT_CLIPPED: u64 = 0;
    const BOX: u64 = 1 << 63;
    const NO_ZERO: u64 = 1 << 62;

    fn encode(surface: Option<[u8; 6]>) -> u64 {
        match surface {
            None => Self::NO_ZERO,
            Some(b) => b
                .iter()
                .enumerate()
                .fold(Self::BOX, |code, (n, &v)| code | u64::from(v) << (8 * n)),
        }
    }

    fn decode(code: u64) -> Option<[u8; 6]> {
        (code & Self::BOX != 0).then(|| std::array::from_fn(|n| (code >> (8 * n)) as u8))
    }
}

/// `v / 255` for each byte, as [`SurfaceBox::lo`] computes it.
static STEPS_255: [f64; 256] = {
    let mut t = [0.0; 256];
    let mut v = 0;
    while v < 256 {
        t[v] = v as f64 / 255.0;
        v += 1;
    }
    t
};

/// The active cells of a grid in bricks, ready for ray traversal.
#[derive(Debug, Clone)]
pub struct SparseCells {
    grid: Grid,
    /// The reciprocal of the grid's cell size, for the derivatives at a hit.
    inv_h: Vec3A,
    brick_dims: [u32; 3],
    table: Vec<u32>,
    bricks: Vec<Brick>,
    /// The active cells' polynomials and surface boxes, in brick and mask order.
    cells: Vec<Cell>,
    /// A second field's Bernstein form in each active cell, in the cells'
    /// order ([`SparseCells::keep_values`]), NaN where it stores none.
    values: Option<Vec<ValueForm>>,
    /// The box around the active cells, in cells from the grid's min corner.
    bounds: (DVec3, DVec3),
    /// The cells are every cell the surface may cross
    /// ([`ActiveCells::is_complete`]): the traversal may settle caps.
    complete: bool,
    /// The side of every point outside the active cells
    /// ([`SparseCells::keep_sides`]).
    sides: Option<sides::OutsideSides>,
    /// Whether [`SparseCells::keep_sides`] was tried (it is not retried).
    sides_tried: bool,
}

impl SparseCells {
    /// Sorts `active` into bricks; each cell's surface box is clipped when a
    /// ray first reaches it.
    ///
    /// Refused with [`RenderError::HostMemory`], before anything is allocated,
    /// where the dense brick table (a u32 per brick of the whole grid: a grid
    /// of 2^20 cells per axis would need 8 PiB) and the cells would not fit in
    /// the host's available memory; with [`RenderError::BadSetting`] where
    /// there are more active cells than the records' u32 positions hold.
    pub fn new(active: &ActiveCells) -> Result<Self, RenderError> {
        let grid = *active.grid();
        let brick_dims = brick_dims(grid.dims);
        if active.len() as u64 >= u64::from(EMPTY) {
            return Err(RenderError::BadSetting {
                what: "active cells",
                message: format!(
                    "{} for the sparse traversal, which holds fewer than {EMPTY} (a coarser grid has fewer)",
                    active.len()
                ),
            });
        }
        let [x, y, z] = grid.dims;
        let entries = brick_table_entries(brick_dims).map_err(|e| match e {
            RenderError::HostMemory {
                what,
                needed,
                available,
            } => RenderError::HostMemory {
                what: format!("the sparse traversal of the {x}x{y}x{z} grid: {what}"),
                needed,
                available,
            },
            e => e,
        })?;
        let needed = (entries * size_of::<u32>()) as u64 + active.len() as u64 * BYTES_PER_ACTIVE_CELL;
        check_host_memory(needed, || {
            format!(
                "the sparse traversal of the {x}x{y}x{z} grid (its brick table and {} active cells)",
                active.len()
            )
        })?;
        // (brick, bit, active index), in brick and mask order.
        let mut order: Vec<(u64, u32, u32)> = (0..active.len())
            .map(|n| {
                let c = active.cell_index(n);
                let brick = brick_index(brick_dims, c.map(|v| v / SPARSE_BRICK_EDGE_CELLS));
                let bit = c[0] % SPARSE_BRICK_EDGE_CELLS
                    + SPARSE_BRICK_EDGE_CELLS * (c[1] % SPARSE_BRICK_EDGE_CELLS)
                    + SPARSE_BRICK_EDGE_CELLS * SPARSE_BRICK_EDGE_CELLS * (c[2] % SPARSE_BRICK_EDGE_CELLS);
                (brick, bit, n as u32)
            })
            .collect();
        order.par_sort_unstable();
        let cells: Vec<Cell> = order
            .par_iter()
            .map(|&(_, _, n)| Cell::new(active.cells()[n as usize]))
            .collect();
        let mut table = vec![EMPTY; entries];
        let mut bricks: Vec<Brick> = Vec::new();
        for (position, &(brick, bit, _)) in order.iter().enumerate() {
            let entry = &mut table[brick as usize];
            if *entry >= EMPTY {
                *entry = bricks.len() as u32;
                bricks.push(Brick {
                    mask: [0; 8],
                    first: [position as u32; 8],
                    lo: [SPARSE_BRICK_EDGE_CELLS as u8; 3],
                    hi: [0; 3],
                });
            }
            let record = bricks.last_mut().expect("pushed above");
            record.mask[(bit / 64) as usize] |= 1 << (bit % 64);
            // Later words start after this cell.
            for first in &mut record.first[(bit / 64) as usize + 1..] {
                *first = position as u32 + 1;
            }
            let at = [
                bit % SPARSE_BRICK_EDGE_CELLS,
                bit / SPARSE_BRICK_EDGE_CELLS % SPARSE_BRICK_EDGE_CELLS,
                bit / (SPARSE_BRICK_EDGE_CELLS * SPARSE_BRICK_EDGE_CELLS),
            ]
            .map(|v| v as u8);
            for (a, &v) in at.iter().enumerate() {
                record.lo[a] = record.lo[a].min(v);
                record.hi[a] = record.hi[a].max(v + 1);
            }
        }
        mark_distances(&mut table, brick_dims);
        let (lo, hi) = (0..active.len())
            .into_par_iter()
            .map(|n| {
                let c = DVec3::from_array(active.cell_index(n).map(f64::from));
                (c, c + 1.0)
            })
            .reduce(
                || (DVec3::INFINITY, DVec3::NEG_INFINITY),
                |a, b| (a.0.min(b.0), a.1.max(b.1)),
            );
        Ok(Self {
            inv_h: grid.h.recip().as_vec3a(),
            grid,
            brick_dims,
            table,
            bricks,
            cells,
            bounds: (lo, hi),
            complete: active.is_complete(),
            values: None,
            sides: None,
            sides_tried: false,
        })
    }

    /// Keeps the side of f = 0 of every inactive cell and empty brick, from
    /// the field `spline` these cells are of, so that the traversal settles
    /// each clipped ray's cap where it enters the kept region, at once (not
    /// only where it first meets an active cell): f at the entry, from the
    /// active cell there or the side kept. Only where the cells are every
    /// cell the surface may cross ([`ActiveCells::is_complete`]): there an
    /// inactive cell, and a face-connected run of empty bricks, lie wholly on
    /// one side. Made once: later calls return the first one's answer.
    /// Returns whether the sides are kept: not for incomplete cells, nor where
    /// the field cannot tell a side somewhere (beyond its band, where its table
    /// of sides did not fit). Refused with [`RenderError::BadSetting`] where
    /// the grids' dimensions differ and with [`RenderError::HostMemory`] where
    /// the sides would not fit.
    pub fn keep_sides(&mut self, spline: &Spline) -> Result<bool, RenderError> {
        same_grid("--clip", spline, &self.grid)?;
        if !self.complete || self.sides_tried {
            return Ok(self.sides.is_some());
        }
        self.sides_tried = true;
        check_host_memory(sides::sides_bytes(self), || {
            format!("the sides of f outside {} active cells", self.cells.len())
        })?;
        self.sides = sides::OutsideSides::new(self, spline);
        Ok(self.sides.is_some())
    }

    /// Keeps the second field `values` (on this grid) in each active cell, so
    /// that the traversal finds its value at its hits ([`ColorBy::Field`])
    /// from the hit cell's polynomial, with no host pass; NaN where `values`
    /// stores no coefficients (outside a band-limited field's band). Refused
    /// with [`RenderError::BadSetting`] where the grids' dimensions differ and
    /// with [`RenderError::HostMemory`] where the forms would not fit.
    pub fn keep_values(&mut self, values: &Spline) -> Result<(), RenderError> {
        same_grid("--color-by field", values, &self.grid)?;
        let needed = (self.cells.len() * (size_of::<ValueForm>() + size_of::<[u32; 3]>())) as u64;
        check_host_memory(needed, || {
            format!("the second field's polynomials in {} active cells", self.cells.len())
        })?;
        let missing = BernsteinCell([f32::NAN; 27]);
        let forms = (self.cell_indices().par_iter())
            .map(|&c| ValueForm(values.cell_bernstein(c).unwrap_or(missing).laned()))
            .collect();
        self.values = Some(forms);
        Ok(())
    }

    /// The grid index of each active cell, in the cells' order.
    fn cell_indices(&self) -> Vec<[u32; 3]> {
        let mut out = vec![[0; 3]; self.cells.len()];
        let n = SPARSE_BRICK_EDGE_CELLS;
        for (b, record) in sides::record_bricks(self).into_iter().zip(&self.bricks) {
            let origin = b.map(|v| v * n);
            for bit in 0..n * n * n {
                if let Some(at) = record.cell(bit) {
                    out[at] = [origin[0] + bit % n, origin[1] + bit / n % n, origin[2] + bit / (n * n)];
                }
            }
        }
        out
    }

    /// The second field's form in the active cell at `at`, where one is kept.
    #[inline(always)]
    fn value_form(&self, at: usize) -> Option<&LanedCell> {
        self.values.as_ref().map(|v| &v[at].0)
    }

    /// The grid.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// Bytes held: the brick table, the brick records, the cells, and any
    /// second field's forms and sides kept with them.
    pub fn bytes(&self) -> u64 {
        (self.table.len() * size_of::<u32>()
            + self.bricks.len() * size_of::<Brick>()
            + self.cells.len() * size_of::<Cell>()
            + self.values.as_ref().map_or(0, |v| v.len() * size_of::<ValueForm>())) as u64
            + self.sides.as_ref().map_or(0, sides::OutsideSides::bytes)
    }

    /// Bricks with at least one active cell.
    pub fn occupied_bricks(&self) -> usize {
        self.bricks.len()
    }

    /// The active cell `cell` (grid indices), if any.
    #[cfg(test)]
    fn find(&self, cell: [u32; 3]) -> Option<&BernsteinCell> {
        let slot = self.table[brick_index(self.brick_dims, cell.map(|v| v / SPARSE_BRICK_EDGE_CELLS)) as usize];
        let brick = self.bricks.get(slot as usize)?;
        let bit = cell[0] % SPARSE_BRICK_EDGE_CELLS
            + SPARSE_BRICK_EDGE_CELLS * (cell[1] % SPARSE_BRICK_EDGE_CELLS)
            + SPARSE_BRICK_EDGE_CELLS * SPARSE_BRICK_EDGE_CELLS * (cell[2] % SPARSE_BRICK_EDGE_CELLS);
        brick.cell(bit).map(|n| &self.cells[n].poly)
    }

    /// The first hit of the ray o + t d (o relative to the grid's min corner)
    /// with t in `keep`.
    #[inline(always)]
    pub fn trace(&self, o: DVec3, d: DVec3, keep: RaySpan, solver: SegmentSolver) -> Option<PixelHit> {
        self.trace_asked(o, d, keep, solver, Asked::HIT).hit
    }

    /// [`SparseCells::trace`], settling what `asked` asks: the cap, from f's
    /// side at the ray's entry where the sides are kept
    /// ([`SparseCells::keep_sides`]), else at the start of the first active
    /// cell the ray meets; and the colouring's quantity at the hit, from the
    /// hit cell's polynomials.
    pub(crate) fn trace_asked(&self, o: DVec3, d: DVec3, keep: RaySpan, solver: SegmentSolver, asked: Asked) -> Traced {
        let mut traced = Traced::from(None);
        if self.cells.is_empty() {
            return traced;
        }
        let ray = Ray::new(o, d, self.grid.h);
        let field_asked = asked.quantity == Some(ColorBy::Field);
        let mut asked = asked;
        if asked.cap
            && let Some(sides) = &self.sides
        {
            // f's side where the ray enters the kept region, from the store.
            let inside = sides.is_inside(self, ray.o + ray.d * keep.0);
            traced.cap = if inside { CapState::Cap } else { CapState::NoCap };
            if inside {
                return traced;
            }
            asked.cap = false;
        }
        let (t0, t1) = ray.box_range(self.bounds.0, self.bounds.1);
        let (t0, t1) = within(keep, t0, t1);
        if !meets(t0, t1) || t0 == t1 || !t1.is_finite() {
            return traced;
        }
        let [nx, ny, nz] = self.brick_dims;
        let brick_dims = [nx as i32, ny as i32, nz as i32];
        // In 64 bits: past 2^31 bricks (a grid beyond 10^4 cells per axis) an
        // i32 index would wrap.
        let strides = [1, i64::from(nx), i64::from(nx) * i64::from(ny)];
        let brick = f64::from(SPARSE_BRICK_EDGE_CELLS);
        let mut bricks = Dda::new(&ray, t0, t1, DVec3::ZERO, brick, brick_dims, strides);
        // A bound on the loop: the DDA visits at most nx + ny + nz bricks, and
        // each jump starts it further on than the brick it leaves.
        let mut budget = 2 * (nx + ny + nz) + 2;
        while let Some(b) = bricks.next() {
            let Some(left) = budget.checked_sub(1) else {
                return traced;
            };
            budget = left;
            let slot = self.table[b.index as usize];
            if slot >= EMPTY {
                // Leave the cube of empty bricks around this one.
                let reach = f64::from(slot - EMPTY - 1) * brick;
                if reach > 0.0 {
                    let corner = b.corner() * brick;
                    let (_, exit) = ray.box_range(corner - reach, corner + brick + reach);
                    if exit > b.t1 {
                        bricks = Dda::new(&ray, exit, t1, DVec3::ZERO, brick, brick_dims, strides);
                    }
                }
                continue;
            }
            let record = &self.bricks[slot as usize];
            let origin = b.corner() * brick;
            // Only the part of the brick around its active cells.
            let corner = |c: [u8; 3]| origin + DVec3::new(f64::from(c[0]), f64::from(c[1]), f64::from(c[2]));
            let (c0, c1) = ray.box_range(corner(record.lo), corner(record.hi));
            let (c0, c1) = (c0.max(b.t0), c1.min(b.t1));
            if !meets(c0, c1) {
                continue;
            }
            let n = SPARSE_BRICK_EDGE_CELLS as i32;
            let m = i64::from(n);
            let mut cells = Dda::new(&ray, c0, c1, origin, 1.0, [n; 3], [1, m, m * m]);
            while let Some(c) = cells.next() {
                let Some(at) = record.cell(c.index as u32) else {
                    continue;
                };
                let lo = origin + c.corner();
                if asked.cap && traced.cap == CapState::Open {
                    // The first active cell: f has kept its sign since the entry.
                    let inside = self.cells[at].poly.eval(ray.o + ray.d * c.t0 - lo) >= 0.0;
                    traced.cap = if inside { CapState::Cap } else { CapState::NoCap };
                    if inside {
                        return traced;
                    }
                }
                if let Some(t) = self.cell_root(at, lo, &ray, (c.t0, c.t1), solver, field_asked) {
                    let (hit, quantity) = self.hit_at(at, ray.o + ray.d * t - lo, &ray, t, asked.quantity);
                    traced.hit = Some(hit);
                    traced.quantity = quantity;
                    return traced;
                }
            }
        }
        traced
    }

    /// The hit at distance `t`, local point `u` of active cell `at`, with the
    /// colouring's `quantity` there (NaN where none is asked or it has none):
    /// the normal from the single-precision gradient
    /// ([`BernsteinCell::gradient_hessian_f32`]), the same whatever is asked.
    #[inline(always)]
    fn hit_at(&self, at: usize, u: DVec3, ray: &Ray, t: f64, quantity: Option<ColorBy>) -> (PixelHit, f32) {
        let poly = &self.cells[at].poly;
        let (local, inv_h) = (u.as_vec3a(), self.inv_h);
        let (gradient, value) = match (quantity, self.value_form(at)) {
            (Some(ColorBy::Curvature(kind)), _) => {
                let (gradient, hessian) = poly.gradient_hessian_f32(local, inv_h);
                (gradient, curvature_of_f32(gradient, hessian, kind).unwrap_or(f32::NAN))
            }
            (Some(ColorBy::Field), Some(values)) => {
                let v = values.eval_f32(local.to_array());
                (
                    poly.gradient_hessian_f32(local, inv_h).0,
                    if v.is_finite() { v } else { f32::NAN },
                )
            }
            // The Hessian, unused, is not computed once inlined.
            _ => (poly.gradient_hessian_f32(local, inv_h).0, f32::NAN),
        };
        let hit = PixelHit {
            t,
            normal: outward(gradient.as_dvec3(), ray.world_d),
        };
        (hit, value)
    }

    /// The distance of the first crossing in active cell `at`, whose min
    /// corner is `lo` (in cells), on [t0, t1]; where `field_asked`, the load
    /// of the cell's second field's form is started on the way.
    #[inline(always)]
    fn cell_root(
        &self,
        at: usize,
        lo: DVec3,
        ray: &Ray,
        (t0, t1): RaySpan,
        solver: SegmentSolver,
        field_asked: bool,
    ) -> Option<f64> {
        let local = |t: f64| ray.o + ray.d * t - lo;
        let overlap = crate::exact::FACE_OVERLAP_CELLS * ray.h.min_element();
        let t = match solver {
            SegmentSolver::March { step, bisection } => {
                let poly = &self.cells[at].poly;
                march_cell(|t| poly.eval(local(t)), t0, t1, step, bisection, overlap)?
            }
            SegmentSolver::Exact { tolerance } => {
                let b = self.cells[at].surface()?;
                let corner = |v: [u8; 3]| {
                    let step = |v: u8| STEPS_255[usize::from(v)];
                    lo + DVec3::new(step(v[0]), step(v[1]), step(v[2]))
                };
                let (b0, b1) = ray.box_range(corner([b[0], b[1], b[2]]), corner([b[3], b[4], b[5]]));
                let (b0, b1) = (b0.max(t0), b1.min(t1));
                if !meets(b0, b1) {
                    return None;
                }
                if field_asked && let Some(form) = self.value_form(at) {
                    // The second field's form is read at a hit: its load
                    // starts here, while the root is sought.
                    prefetch(form);
                }
                let (start, end) = (b0 - overlap, b1 + overlap);
                let s = exact_segment(&self.cells[at].poly, local(start), local(end), tolerance)?;
                start + s * (end - start)
            }
        };
        Some(t)
    }
}

/// Starts loading `form` into the cache without waiting for it (on x86-64;
/// elsewhere a load whose value is discarded): a hit's second-field form is
/// mostly not in the cache, and its load would otherwise stall the hit.
#[inline(always)]
fn prefetch(form: &LanedCell) {
    #[cfg(target_arch = "x86_64")]
    #[expect(unsafe_code, reason = "a prefetch reads nothing and cannot fault, at any address")]
    // SAFETY: `_mm_prefetch` is unsafe only for its target feature, SSE,
    // which every x86-64 processor has.
    unsafe {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        let first = std::ptr::from_ref(form).cast::<i8>();
        // The form's two cache lines (`ValueForm` aligns it to 128 bytes).
        _mm_prefetch::<_MM_HINT_T0>(first);
        _mm_prefetch::<_MM_HINT_T0>(first.wrapping_add(64));
    }
    #[cfg(not(target_arch = "x86_64"))]
    std::hint::black_box(form.0[0] + form.0[26]);
}

/// Writes into each empty brick's entry of `table` its Chebyshev distance to
/// the nearest occupied brick (capped at [`MAX_SKIP`]): a breadth-first search
/// from the occupied bricks over the 26 neighbours, whose layers are exactly
/// the distances. An entry of `EMPTY + 0` (no distance) marks a brick not yet
/// reached, so that no memory beside the table and the search's layers is taken.
pub(crate) fn mark_distances(table: &mut [u32], dims: [u32; 3]) {
    let [nx, ny, nz] = dims.map(|n| n as usize);
    let mut frontier = Vec::new();
    for (i, entry) in table.iter_mut().enumerate() {
        match *entry < EMPTY {
            true => frontier.push(i),
            false => *entry = EMPTY,
        }
    }
    for distance in 1..=MAX_SKIP {
        let mut next = Vec::new();
        for &i in &frontier {
            let (x, y, z) = (i % nx, i / nx % ny, i / (nx * ny));
            for z2 in z.saturating_sub(1)..(z + 2).min(nz) {
                for y2 in y.saturating_sub(1)..(y + 2).min(ny) {
                    for x2 in x.saturating_sub(1)..(x + 2).min(nx) {
                        let j = (z2 * ny + y2) * nx + x2;
                        if table[j] == EMPTY {
                            table[j] = EMPTY + distance;
                            next.push(j);
                        }
                    }
                }
            }
        }
        if next.is_empty() {
            break;
        }
        frontier = next;
    }
    // Beyond the cap (or with no occupied brick at all): the largest distance
    // counted, which still holds.
    for entry in table.iter_mut().filter(|e| **e == EMPTY) {
        *entry = EMPTY + MAX_SKIP;
    }
}

/// A ray o + t d in cell units (o and d divided by the cell size, so that t is
/// the world ray's parameter), with its reciprocal directions and step signs.
struct Ray {
    o: DVec3,
    d: DVec3,
    inv: DVec3,
    step: [i32; 3],
    /// Some direction is zero (parallel to a pair of faces).
    parallel: bool,
    /// The cell size and the world direction (for normals).
    h: DVec3,
    world_d: DVec3,
}

impl Ray {
    #[inline(always)]
    fn new(o: DVec3, d: DVec3, h: DVec3) -> Self {
        let d_cells = d / h;
        Self {
            o: o / h,
            d: d_cells,
            inv: d_cells.recip(),
            step: [sign(d.x), sign(d.y), sign(d.z)],
            parallel: d.cmpeq(DVec3::ZERO).any(),
            h,
            world_d: d,
        }
    }

    /// The range of t inside the box lo..hi (as `march::ray_box` gives it).
    #[inline(always)]
    fn box_range(&self, lo: DVec3, hi: DVec3) -> (f64, f64) {
        if self.parallel {
            return crate::march::ray_box_inv(self.o, self.d, self.inv, lo, hi);
        }
        // No NaN can arise here (inv is finite), so plain comparisons do.
        let a = (lo - self.o) * self.inv;
        let b = (hi - self.o) * self.inv;
        let near = max(max(min(a.x, b.x), min(a.y, b.y)), min(a.z, b.z));
        let far = min(min(max(a.x, b.x), max(a.y, b.y)), max(a.z, b.z));
        (near, far)
    }
}

/// Whether the range [t0, t1] holds a point (false where either is NaN).
#[inline(always)]
fn meets(t0: f64, t1: f64) -> bool {
    t0 <= t1
}

/// The DDA's step along an axis: +1 for a positive direction, else -1.
#[inline(always)]
fn sign(v: f64) -> i32 {
    if v > 0.0 { 1 } else { -1 }
}

#[inline(always)]
fn min(x: f64, y: f64) -> f64 {
    if x < y { x } else { y }
}

#[inline(always)]
fn max(x: f64, y: f64) -> f64 {
    if x > y { x } else { y }
}

/// A 3D DDA (Amanatides & Woo) over voxels of edge `size` (in cells) from
/// `origin`, `dims` voxels per axis, along the ray for t in [t_start, t_end].
/// It keeps each voxel's linear index (`strides` per axis) and how many steps
/// are left before each axis leaves the grid, so that a step is an add and a
/// count. The first crossings are computed from the voxel index, later ones by
/// adding the crossing interval (within a brick or across the brick grid, a
/// few dozen steps at most, so the sum does not drift).
struct Dda {
    cell: [i32; 3],
    index: i64,
    /// Per axis: the voxel step (+-1), the index step, the steps left.
    step: [i32; 3],
    index_step: [i64; 3],
    left: [i32; 3],
    t_next: [f64; 3],
    t_delta: [f64; 3],
    t: f64,
    t_end: f64,
    done: bool,
}

/// One voxel of a [`Dda`]: its coordinates, linear index and [enter, exit] range.
struct Voxel {
    cell: [i32; 3],
    index: i64,
    t0: f64,
    t1: f64,
}

impl Voxel {
    /// The voxel's min corner, in voxels.
    #[inline(always)]
    fn corner(&self) -> DVec3 {
        DVec3::new(
            f64::from(self.cell[0]),
            f64::from(self.cell[1]),
            f64::from(self.cell[2]),
        )
    }
}

impl Dda {
    #[inline(always)]
    fn new(ray: &Ray, t_start: f64, t_end: f64, origin: DVec3, size: f64, dims: [i32; 3], strides: [i64; 3]) -> Self {
        // size is a power of two, so this is the division exactly.
        let p = (ray.o + ray.d * t_start - origin) * size.recip();
        let mut dda = Self {
            cell: [0; 3],
            index: 0,
            step: ray.step,
            index_step: [0; 3],
            left: [0; 3],
            t_next: [f64::INFINITY; 3],
            t_delta: [f64::INFINITY; 3],
            t: t_start,
            t_end,
            done: !meets(t_start, t_end),
        };
        for a in 0..3 {
            // Truncation is the floor wherever the clamp does not decide.
            let cell = (p[a] as i32).clamp(0, dims[a] - 1);
            dda.cell[a] = cell;
            dda.index += i64::from(cell) * strides[a];
            let up = ray.step[a] > 0;
            dda.index_step[a] = i64::from(ray.step[a]) * strides[a];
            dda.left[a] = if up { dims[a] - 1 - cell } else { cell };
            if ray.d[a] != 0.0 {
                let face = cell + i32::from(up);
                dda.t_next[a] = (origin[a] + f64::from(face) * size - ray.o[a]) * ray.inv[a];
                dda.t_delta[a] = size * ray.inv[a].abs();
            }
        }
        dda
    }

    /// The current voxel; then steps to the next.
    #[inline(always)]
    fn next(&mut self) -> Option<Voxel> {
        if self.done {
            return None;
        }
        let n = &self.t_next;
        // The axis of the nearest crossing, without branches.
        let y_first = n[1] < n[0];
        let nearer = if y_first { n[1] } else { n[0] };
        let a = if n[2] < nearer { 2 } else { usize::from(y_first) };
        let exit = n[a];
        let voxel = Voxel {
            cell: self.cell,
            index: self.index,
            t0: self.t,
            t1: min(exit, self.t_end),
        };
        if exit >= self.t_end || self.left[a] == 0 {
            self.done = true;
        } else {
            self.t = max(exit, self.t);
            self.cell[a] += self.step[a];
            self.index += self.index_step[a];
            self.left[a] -= 1;
            self.t_next[a] += self.t_delta[a];
        }
        Some(voxel)
    }
}

/// Renders `cells` with `settings` (`proposed` or `exact`; `conventional` is
/// rendered as `proposed`, the same march restricted to the active cells).
/// A colouring by curvature, or by a second field the cells keep
/// ([`SparseCells::keep_values`]), is applied to the frame's hits
/// ([`crate::HitQuantities::colored`]); caps are settled where the cells are
/// complete, the rest left to [`crate::cap_cuts`].
pub fn render_sparse(cells: &SparseCells, camera: &Camera, settings: &RenderSettings) -> RenderOutput {
    let grid = *cells.grid();
    let solver = SegmentSolver::of(settings, &grid);
    let o = camera.eye - grid.min;
    // Only the pixels whose rays can meet the box around the active cells.
    let (lo, hi) = cells.bounds;
    let rect = match cells.cells.is_empty() {
        true => PixelRect { x: 0..0, y: 0..0 },
        false => camera.box_pixels(grid.min + lo * grid.h, grid.min + hi * grid.h),
    };
    // Caps rest on every crossing being among the cells.
    let settles = Settles {
        caps: cells.complete.then_some(&grid),
        curvature: true,
        field: cells.values.is_some(),
    };
    render_traced(camera, settings, rect, settles, |d, keep, asked| {
        cells.trace_asked(o, d, keep, solver, asked)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cpu::WHOLE_RAY;
    use cellmarch_field::{ActiveSearch, NoProgress, Scene, fit_scene};

    #[test]
    fn each_cell_knows_its_grid_index_and_a_second_field_must_share_the_grid() {
        let spline = fit_scene(Scene::Torus, 20, &NoProgress).unwrap();
        let active = spline.active_cells(ActiveSearch::Exact, &NoProgress);
        let mut sparse = SparseCells::new(&active).unwrap();
        let indices = sparse.cell_indices();
        assert_eq!(indices.len(), active.len());
        for (at, &c) in indices.iter().enumerate() {
            assert!(
                std::ptr::eq(sparse.find(c).expect("active"), &sparse.cells[at].poly),
                "{c:?}"
            );
        }
        let other = fit_scene(Scene::Torus, 24, &NoProgress).unwrap();
        assert!(matches!(
            sparse.keep_values(&other),
            Err(RenderError::BadSetting {
                what: "--color-by field",
                ..
            })
        ));
        let before = sparse.bytes();
        sparse.keep_values(&spline).unwrap();
        assert_eq!(sparse.bytes() - before, (active.len() * size_of::<ValueForm>()) as u64);
        // Kept again: the forms replaced, still one per cell.
        sparse.keep_values(&spline).unwrap();
        assert_eq!(sparse.bytes() - before, (active.len() * size_of::<ValueForm>()) as u64);
        for (at, &c) in indices.iter().enumerate() {
            assert_eq!(
                sparse.value_form(at),
                spline.cell_bernstein(c).map(|b| b.laned()).as_ref(),
                "{c:?}"
            );
            assert!(std::ptr::eq(sparse.find(c).expect("active"), &sparse.cells[at].poly));
        }
    }

    #[test]
    fn every_active_cell_is_found_in_its_brick() {
        let spline = fit_scene(Scene::Torus, 20, &NoProgress).unwrap();
        let active = spline.active_cells(ActiveSearch::Exact, &NoProgress);
        let sparse = SparseCells::new(&active).unwrap();
        for n in 0..active.len() {
            let poly = sparse.find(active.cell_index(n)).expect("active");
            assert_eq!(*poly, active.cells()[n]);
        }
        let g = active.grid();
        let inactive = (0..g.dims[0])
            .flat_map(|i| (0..g.dims[1]).flat_map(move |j| (0..g.dims[2]).map(move |k| [i, j, k])))
            .filter(|&c| active.find(c).is_none());
        for c in inactive {
            assert!(sparse.find(c).is_none(), "{c:?}");
        }
        assert!(sparse.occupied_bricks() > 0 && sparse.occupied_bricks() <= 27);
    }

    #[test]
    fn each_cell_clips_its_surface_box_once_as_the_field_crate_does() {
        let spline = fit_scene(Scene::Torus, 20, &NoProgress).unwrap();
        let active = spline.active_cells(ActiveSearch::Exact, &NoProgress);
        let sparse = SparseCells::new(&active).unwrap();
        let mut with_box = 0;
        for (n, cell) in sparse.cells.iter().enumerate() {
            assert_eq!(cell.surface.load(Ordering::Relaxed), LazyBox::NOT_CLIPPED, "{n}");
            let want = cell
                .poly
                .surface_box()
                .map(|b| [b.lo[0], b.lo[1], b.lo[2], b.hi[0], b.hi[1], b.hi[2]]);
            assert_eq!(cell.surface(), want, "{n}");
            // Kept: the second call reads the stored code, which decodes alike.
            assert_ne!(cell.surface.load(Ordering::Relaxed), LazyBox::NOT_CLIPPED);
            assert_eq!(cell.surface(), want, "{n}");
            assert_eq!(cell.clone().surface(), want, "{n}");
            with_box += usize::from(want.is_some());
        }
        assert!(with_box > 0);
        for b in [[0u8; 6], [255; 6], [1, 2, 3, 250, 251, 252]] {
            assert_eq!(LazyBox::decode(LazyBox::encode(Some(b))), Some(b));
        }
        assert_eq!(LazyBox::decode(LazyBox::encode(None)), None);
    }

    /// A random field on a grid of several partial bricks.
    fn random_spline(seed: u64, offset: f32) -> cellmarch_field::Spline {
        let (min, max) = (DVec3::new(-1.0, -0.5, 0.0), DVec3::new(0.3, 0.4, 1.9));
        crate::test_fields::random_spline(seed, offset, [13, 9, 19], min, max)
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(256))]
        /// From anywhere (inside the domain too), in any direction (along the
        /// axes too), the sparse traversal finds the oracle's exact hit.
        #[test]
        fn sparse_traversal_finds_the_oracles_hit_on_random_fields(
            seed in 0u64..10_000,
            offset in -0.5f32..0.5,
            from in proptest::array::uniform3(-0.3f64..1.3),
            dir in proptest::array::uniform3(-1.0f64..1.0),
            axis_aligned in proptest::array::uniform3(proptest::bool::weighted(0.3)),
        ) {
            let spline = random_spline(seed, offset);
            let active = spline.active_cells(ActiveSearch::Exact, &NoProgress);
            let sparse = SparseCells::new(&active).unwrap();
            let g = spline.grid();
            let mut d = DVec3::from_array(dir);
            for a in 0..3 {
                if axis_aligned[a] {
                    d[a] = 0.0;
                }
            }
            proptest::prop_assume!(d.length() > 0.1);
            let d = d.normalize();
            let o = DVec3::from_array(from) * g.h * g.dims_f64();
            let solver = SegmentSolver::Exact { tolerance: 1e-6 };
            let oracle = crate::trace_active(&active, o, d, WHOLE_RAY, solver);
            let fast = sparse.trace(o, d, WHOLE_RAY, solver);
            match (oracle, fast) {
                (Some(a), Some(b)) => proptest::prop_assert!(
                    (a.t - b.t).abs() < 1e-5 * g.h.min_element(),
                    "t {} against {}", a.t, b.t
                ),
                (None, None) => {}
                (a, b) => proptest::prop_assert!(false, "oracle {a:?}, sparse {b:?}"),
            }
        }
    }

    #[test]
    fn empty_bricks_hold_their_chebyshev_distance_to_the_nearest_occupied_one() {
        let dims = [9u32, 7, 11];
        let len = dims.iter().product::<u32>() as usize;
        let at = |i: usize| [i % 9, i / 9 % 7, i / 63].map(|v| v as i64);
        for (seed, occupied) in [(1u64, 1usize), (2, 3), (3, 12), (4, 0)] {
            let mut s = seed;
            let mut table = vec![EMPTY; len];
            for n in 0..occupied {
                s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                table[(s >> 33) as usize % len] = n as u32;
            }
            mark_distances(&mut table, dims);
            let full: Vec<usize> = (0..len).filter(|&i| table[i] < EMPTY).collect();
            for (i, &entry) in table.iter().enumerate() {
                let nearest = full
                    .iter()
                    .map(|&j| (0..3).map(|a| (at(i)[a] - at(j)[a]).abs()).max().unwrap() as u32)
                    .min();
                match nearest {
                    Some(0) => assert!(entry < EMPTY),
                    Some(d) => assert_eq!(entry, EMPTY + d.min(MAX_SKIP), "brick {i}"),
                    None => assert_eq!(entry, EMPTY + MAX_SKIP),
                }
            }
        }
    }

    /// Balls of a few cells scattered over a grid of many bricks.
    struct Balls(Vec<(DVec3, f64)>);

    impl cellmarch_field::Closure for Balls {
        fn eval(&self, x: DVec3) -> f64 {
            self.0
                .iter()
                .map(|&(c, r)| r - (x - c).length())
                .fold(f64::NEG_INFINITY, f64::max)
        }
        fn lipschitz(&self) -> f64 {
            1.0
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(12))]
        /// Over wide empty space (rays jump across cubes of empty bricks), from
        /// outside and inside the domain: the oracle's hits, ray for ray.
        #[test]
        fn rays_across_scattered_balls_find_the_oracles_hits(
            balls in proptest::collection::vec((proptest::array::uniform3(0.05f64..0.95), 1.0f64..3.5), 1..5),
            rays in proptest::collection::vec((proptest::array::uniform3(-0.5f64..1.5), proptest::array::uniform3(0.0f64..1.0)), 24),
        ) {
            let size = DVec3::new(90.0, 50.0, 70.0);
            let grid = Grid::new([90, 50, 70], DVec3::ZERO, size).unwrap();
            let balls = Balls(balls.iter().map(|&(c, r)| (DVec3::from_array(c) * size, r)).collect());
            let spline = cellmarch_field::fit_closure(&balls, grid, &NoProgress).unwrap();
            let active = spline.active_cells(ActiveSearch::Exact, &NoProgress);
            let sparse = SparseCells::new(&active).unwrap();
            let solver = SegmentSolver::Exact { tolerance: 1e-6 };
            for (from, towards) in rays {
                // Aimed at a ball's box, so that most rays hit.
                let o = DVec3::from_array(from) * size;
                let (c, r) = balls.0[(towards[0] * balls.0.len() as f64) as usize % balls.0.len()];
                let aim = c + (DVec3::new(towards[1], towards[2], towards[0]) - 0.5) * 2.0 * r;
                proptest::prop_assume!((aim - o).length() > 1e-3);
                let d = (aim - o).normalize();
                let oracle = crate::trace_active(&active, o, d, WHOLE_RAY, solver);
                let fast = sparse.trace(o, d, WHOLE_RAY, solver);
                match (oracle, fast) {
                    (Some(a), Some(b)) => proptest::prop_assert!((a.t - b.t).abs() < 1e-5, "t {} against {}", a.t, b.t),
                    (None, None) => {}
                    (a, b) => proptest::prop_assert!(false, "oracle {a:?}, sparse {b:?}"),
                }
            }
        }
    }

    #[test]
    fn the_dda_visits_voxels_in_order_without_gaps() {
        let d = DVec3::new(0.3, -0.5, 0.81).normalize();
        let o = DVec3::new(0.1, 7.9, 0.2);
        let ray = Ray::new(o, d, DVec3::ONE);
        let mut dda = Dda::new(&ray, 0.0, 20.0, DVec3::ZERO, 1.0, [8, 8, 8], [1, 8, 64]);
        let (mut last, mut t_last) = (None::<[i32; 3]>, 0.0);
        while let Some(Voxel { cell: c, index, t0, t1 }) = dda.next() {
            assert_eq!(index, i64::from(c[0] + 8 * c[1] + 64 * c[2]));
            assert!(t0 <= t1 && (t0 - t_last).abs() < 1e-12, "{t0} after {t_last}");
            if let Some(p) = last {
                let moved: i32 = (0..3).map(|a| (c[a] - p[a]).abs()).sum();
                assert_eq!(moved, 1, "{p:?} -> {c:?}");
            }
            let mid = (o + d * (0.5 * (t0 + t1))).floor();
            assert_eq!([mid.x as i32, mid.y as i32, mid.z as i32], c);
            (last, t_last) = (Some(c), t1);
        }
        assert!(last.is_some());
    }
    /// A sphere of radius 2.5 coefficients in the first brick of coefficients
    /// of a grid of `dims` cells (none stored elsewhere): a few active cells.
    fn corner_sphere(dims: [u32; 3]) -> ActiveCells {
        let grid = Grid::new(dims, DVec3::ZERO, dims.map(f64::from).into()).unwrap();
        let mut store = cellmarch_field::CoefficientBricks::new(dims.map(|n| n + 2));
        let values: Vec<f32> = (0..512)
            .map(|m| {
                let a = DVec3::new((m / 64) as f64, (m / 8 % 8) as f64, (m % 8) as f64);
                ((a - 4.0).length() - 2.5) as f32
            })
            .collect();
        store.insert_brick([0; 3], &values);
        let spline = cellmarch_field::Spline::new(grid, store).unwrap();
        spline.active_cells(ActiveSearch::Exact, &NoProgress)
    }

    #[test]
    fn a_grid_whose_brick_table_would_not_fit_is_refused_before_it_is_allocated() {
        let active = corner_sphere([1 << 20; 3]);
        assert!(!active.is_empty());
        // 2^51 bricks, a u32 each: 8 PiB, on any host.
        match SparseCells::new(&active) {
            Err(e @ RenderError::HostMemory { .. }) => {
                let message = e.to_string();
                let RenderError::HostMemory {
                    what,
                    needed,
                    available,
                } = e
                else {
                    unreachable!()
                };
                assert!(what.contains("1048576x1048576x1048576 grid"), "{message}");
                assert!(needed >= 4 << 51 && needed > available, "{message}");
                assert!(message.contains("PB") || message.contains("TB"), "{message}");
            }
            other => panic!("expected HostMemory, got {other:?}"),
        }
        // The same few cells on a grid whose table fits are drawn.
        let small = SparseCells::new(&corner_sphere([64; 3])).unwrap();
        assert_eq!(small.occupied_bricks(), 1);
    }

    #[test]
    fn the_table_size_is_counted_in_64_bits_and_checked_against_memory() {
        assert_eq!(brick_table_entries([100, 200, 300]).unwrap(), 6_000_000);
        for dims in [[1 << 17; 3], [u32::MAX; 3]] {
            match brick_table_entries(dims) {
                Err(RenderError::HostMemory { what, needed, .. }) => {
                    assert!(
                        what.contains(&format!("{}x{}x{} bricks", dims[0], dims[1], dims[2])),
                        "{what}"
                    );
                    // u32::MAX^3 * 4 overflows u64: the count saturates.
                    assert!(needed >= 4 << 51, "{needed}");
                }
                other => panic!("{dims:?}: expected HostMemory, got {other:?}"),
            }
        }
    }

    /// Past 2^32 bricks (which only memory now limits), the brick index and
    /// the DDA's index stay exact: an i32 or u32 index would wrap here.
    #[test]
    fn brick_indices_past_2_to_the_32_do_not_wrap() {
        let n = 1u32 << 17;
        let dims = [n; 3];
        assert_eq!(brick_index(dims, [n - 1; 3]), (1u64 << 51) - 1);
        assert_eq!(brick_index(dims, [5, 7, 1 << 16]), (1u64 << 50) + 7 * u64::from(n) + 5);
        let d = DVec3::new(-0.3, -0.5, -0.81).normalize();
        let o = DVec3::splat(f64::from(n) * 8.0 - 3.0);
        let ray = Ray::new(o, d, DVec3::ONE);
        let strides = [1, i64::from(n), i64::from(n) * i64::from(n)];
        let mut dda = Dda::new(&ray, 0.0, 400.0, DVec3::ZERO, 8.0, [n as i32; 3], strides);
        let mut visited = 0;
        while let Some(v) = dda.next() {
            let cell = v.cell.map(|c| c as u32);
            assert_eq!(v.index as u64, brick_index(dims, cell), "{cell:?}");
            assert!(v.index > 1 << 32);
            visited += 1;
        }
        assert!(visited > 40, "{visited}");
    }
}
