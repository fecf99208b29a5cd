//! Narrow-band volumes (OpenVDB level sets and fog volumes): only the voxels
//! near the surface are known, kept in leaves of 8^3, and the spline is fitted
//! brick by brick in windows around them, so that memory follows the band and
//! not its bounding box.
//!
//! Each coefficient brick is solved from a window of samples reaching
//! [`WINDOW_MARGIN_VOXELS`] voxels past it on every side: the interpolating
//! spline's coefficients depend on a sample d voxels away with a weight of
//! about (3 - 2 sqrt 2)^d = 0.17^d, so the window's own boundary moves the kept
//! coefficients by about 0.17^6 = 2.4e-5 of the samples' range.

use std::collections::{HashMap, HashSet, VecDeque};

use glam::DVec3;
use rayon::prelude::*;

use crate::fit_volume::solve_in_place;
use crate::{BRICK_EDGE_COEFFICIENTS, CoefficientBricks, FieldError, Grid, PaddedVolume, Spline, Volume};

/// Voxels along one edge of a leaf of a [`BandVolume`].
pub const LEAF_EDGE_VOXELS: i32 = 8;
const LEAF_VOXELS: usize = 512;

/// Voxels solved around each coefficient brick.
pub const WINDOW_MARGIN_VOXELS: usize = 6;
const WINDOW: usize = BRICK_EDGE_COEFFICIENTS + 2 * WINDOW_MARGIN_VOXELS;

/// What a [`BandVolume`] holds off its band.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum OffBand {
    /// A signed distance: off the band the value is `background` with the sign
    /// of the nearest band voxel (a level set's inside and outside).
    SignedDistance {
        /// The magnitude off the band.
        background: f32,
    },
    /// One value everywhere off the band (a fog volume's 0).
    Constant(f32),
}

/// One leaf of 8^3 voxels: values and which of them are known.
#[derive(Debug, Clone)]
struct Leaf {
    values: Box<[f32; LEAF_VOXELS]>,
    known: [u64; LEAF_VOXELS / 64],
}

/// The known voxels of a narrow band, in voxel index space (voxel (i, j, k) of
/// any sign), in leaves of [`LEAF_EDGE_VOXELS`]^3.
#[derive(Debug, Clone)]
pub struct BandVolume {
    leaves: HashMap<[i32; 3], Leaf>,
    off_band: OffBand,
    voxels: u64,
}

impl BandVolume {
    /// An empty band with `off_band` beyond it.
    pub fn new(off_band: OffBand) -> Self {
        Self {
            leaves: HashMap::new(),
            off_band,
            voxels: 0,
        }
    }

    /// Sets voxel `index` to `value` (finite), known from now on.
    pub fn set(&mut self, index: [i32; 3], value: f32) -> Result<(), FieldError> {
        if !value.is_finite() {
            return Err(FieldError::bad_parameter(
                "band voxel",
                format!("voxel {index:?} is {value}; expected a finite value"),
            ));
        }
        let (origin, slot) = leaf_slot(index);
        let leaf = self.leaves.entry(origin).or_insert_with(|| Leaf {
            values: Box::new([0.0; LEAF_VOXELS]),
            known: [0; LEAF_VOXELS / 64],
        });
        let bit = 1u64 << (slot % 64);
        if leaf.known[slot / 64] & bit == 0 {
            self.voxels += 1;
        }
        leaf.known[slot / 64] |= bit;
        leaf.values[slot] = value;
        Ok(())
    }

    /// Sets every voxel of the leaf at `origin` (a multiple of
    /// [`LEAF_EDGE_VOXELS`] on each axis: an OpenVDB tile) to `value`.
    pub fn fill_leaf(&mut self, origin: [i32; 3], value: f32) -> Result<(), FieldError> {
        if !value.is_finite() || origin.iter().any(|o| o.rem_euclid(LEAF_EDGE_VOXELS) != 0) {
            return Err(FieldError::bad_parameter(
                "band tile",
                format!("a tile of {value} at {origin:?}; expected a finite value at a multiple of {LEAF_EDGE_VOXELS}"),
            ));
        }
        let leaf = self.leaves.entry(origin).or_insert_with(|| Leaf {
            values: Box::new([0.0; LEAF_VOXELS]),
            known: [0; LEAF_VOXELS / 64],
        });
        let before: u32 = leaf.known.iter().map(|w| w.count_ones()).sum();
        self.voxels += (LEAF_VOXELS as u32 - before) as u64;
        leaf.known = [u64::MAX; LEAF_VOXELS / 64];
        leaf.values.fill(value);
        Ok(())
    }

    /// The value at voxel `index` where it is known.
    pub fn get(&self, index: [i32; 3]) -> Option<f32> {
        let (origin, slot) = leaf_slot(index);
        let leaf = self.leaves.get(&origin)?;
        (leaf.known[slot / 64] >> (slot % 64) & 1 == 1).then(|| leaf.values[slot])
    }

    /// Sets what the band holds off its known voxels.
    pub fn set_off_band(&mut self, off_band: OffBand) {
        self.off_band = off_band;
    }

    /// What the band holds off its known voxels.
    pub fn off_band(&self) -> OffBand {
        self.off_band
    }

    /// The number of known voxels.
    pub fn voxel_count(&self) -> u64 {
        self.voxels
    }

    /// Bytes of the leaves.
    pub fn bytes(&self) -> u64 {
        self.leaves.len() as u64 * (LEAF_VOXELS as u64 * 4 + 64 + 16)
    }

    /// The smallest and largest voxel index known, or `None` for an empty band.
    pub fn index_bounds(&self) -> Option<([i32; 3], [i32; 3])> {
        let mut bounds: Option<([i32; 3], [i32; 3])> = None;
        for (origin, leaf) in &self.leaves {
            let (lo, hi) = leaf_bounds(leaf);
            let (lo, hi) = (
                [0, 1, 2].map(|d| origin[d] + lo[d]),
                [0, 1, 2].map(|d| origin[d] + hi[d]),
            );
            bounds = Some(match bounds {
                None => (lo, hi),
                Some((a, b)) => ([0, 1, 2].map(|d| a[d].min(lo[d])), [0, 1, 2].map(|d| b[d].max(hi[d]))),
            });
        }
        bounds
    }

    /// The smallest and largest known value ((inf, -inf) for an empty band).
    pub fn value_range(&self) -> (f32, f32) {
        let mut range = (f32::INFINITY, f32::NEG_INFINITY);
        self.for_each_known(|_, v| range = (range.0.min(v), range.1.max(v)));
        range
    }

    /// Every known value negated (f -> -f), the off-band value too.
    pub fn negate(&mut self) {
        for leaf in self.leaves.values_mut() {
            leaf.values.iter_mut().for_each(|v| *v = -*v);
        }
        if let OffBand::Constant(c) = &mut self.off_band {
            *c = -*c;
        }
    }

    /// Where the band's own (trilinear) interpolant crosses zero on the voxel
    /// edges: between each two neighbouring known voxels of opposite sign, the
    /// point on the edge where the linear blend of their values is zero, in
    /// voxel index coordinates.
    pub fn zero_crossings(&self) -> Vec<DVec3> {
        let mut crossings = Vec::new();
        self.for_each_known(|i, v| {
            for d in 0..3 {
                let mut j = i;
                j[d] += 1;
                if let Some(w) = self.get(j)
                    && (v > 0.0) != (w > 0.0)
                {
                    let mut p = DVec3::new(i[0].into(), i[1].into(), i[2].into());
                    p[d] += f64::from(v) / f64::from(v - w);
                    crossings.push(p);
                }
            }
        });
        crossings
    }

    /// Calls `f(index, value)` for every known voxel.
    pub fn for_each_known(&self, mut f: impl FnMut([i32; 3], f32)) {
        for (origin, leaf) in &self.leaves {
            for slot in 0..LEAF_VOXELS {
                if leaf.known[slot / 64] >> (slot % 64) & 1 == 1 {
                    let local = slot_local(slot);
                    f([0, 1, 2].map(|d| origin[d] + local[d]), leaf.values[slot]);
                }
            }
        }
    }
}

/// The leaf origin holding voxel `index` and the voxel's slot in it.
fn leaf_slot(index: [i32; 3]) -> ([i32; 3], usize) {
    let origin = index.map(|i| i.div_euclid(LEAF_EDGE_VOXELS) * LEAF_EDGE_VOXELS);
    let l = index.map(|i| i.rem_euclid(LEAF_EDGE_VOXELS) as usize);
    (origin, (l[0] * 8 + l[1]) * 8 + l[2])
}

fn slot_local(slot: usize) -> [i32; 3] {
    [(slot / 64) as i32, (slot / 8 % 8) as i32, (slot % 8) as i32]
}

/// The smallest and largest local index of a leaf's known voxels.
fn leaf_bounds(leaf: &Leaf) -> ([i32; 3], [i32; 3]) {
    let (mut lo, mut hi) = ([i32::MAX; 3], [i32::MIN; 3]);
    for slot in 0..LEAF_VOXELS {
        if leaf.known[slot / 64] >> (slot % 64) & 1 == 1 {
            let l = slot_local(slot);
            for d in 0..3 {
                lo[d] = lo[d].min(l[d]);
                hi[d] = hi[d].max(l[d]);
            }
        }
    }
    (lo, hi)
}

/// The grid of a band whose voxel (i, j, k) is centred at `origin + (i, j, k) *
/// voxel_size`: one cell per voxel of the known voxels' bounding box, cell
/// centres on voxel centres.
pub fn band_grid(band: &BandVolume, origin: DVec3, voxel_size: DVec3) -> Result<Grid, FieldError> {
    let (lo, hi) = band
        .index_bounds()
        .ok_or_else(|| FieldError::bad_parameter("band", "no known voxels; expected at least one"))?;
    let dims = [0, 1, 2].map(|d| (i64::from(hi[d]) - i64::from(lo[d]) + 1) as u32);
    let lo = DVec3::new(lo[0].into(), lo[1].into(), lo[2].into());
    let min = origin + (lo - 0.5) * voxel_size;
    let max = min + DVec3::new(dims[0].into(), dims[1].into(), dims[2].into()) * voxel_size;
    Grid::new(dims, min, max)
}

/// The spline on `grid` (from [`band_grid`]; cell (0, 0, 0) is voxel `first`)
/// that interpolates the band's voxels and its off-band values, stored only in
/// the coefficient bricks that some known voxel touches.
pub fn fit_band(band: &BandVolume, grid: Grid, first: [i32; 3]) -> Result<Spline, FieldError> {
    let extent = grid.dims.map(|n| n + 2);
    let bricks = touched_bricks(band, first, extent);
    // The bricks, and a window's samples and coefficients per thread.
    let window_bytes = 2 * ((WINDOW + 2).pow(3) * 4) as u64;
    crate::memory::check_available(
        || format!("fitting {} coefficient bricks of a narrow band", bricks.len()),
        bricks.len() as u64 * (BRICK_EDGE_COEFFICIENTS.pow(3) as u64 * 4 + 32)
            + rayon::current_num_threads() as u64 * window_bytes,
    )?;
    let solved: Vec<([u32; 3], Vec<f32>)> = bricks
        .into_par_iter()
        .map(|coord| (coord, solve_brick(band, first, coord)))
        .collect();
    let mut coefficients = CoefficientBricks::new(extent);
    for (coord, values) in solved {
        coefficients.insert_brick(coord, &values);
    }
    Spline::new(grid, coefficients)
}

/// The coefficient bricks whose coefficients reach a known voxel: coefficient
/// a (storage index, cell a - 1) reaches the cells a - 2..=a, so a voxel in
/// cell c needs coefficients c..=c + 2.
fn touched_bricks(band: &BandVolume, first: [i32; 3], extent: [u32; 3]) -> Vec<[u32; 3]> {
    let e = BRICK_EDGE_COEFFICIENTS as i64;
    let mut set = HashSet::new();
    for (origin, leaf) in &band.leaves {
        let (lo, hi) = leaf_bounds(leaf);
        let range = |d: usize| {
            let cell_lo = i64::from(origin[d]) + i64::from(lo[d]) - i64::from(first[d]);
            let cell_hi = i64::from(origin[d]) + i64::from(hi[d]) - i64::from(first[d]);
            let last = i64::from(extent[d]) - 1;
            (cell_lo.clamp(0, last) / e)..=((cell_hi + 2).clamp(0, last) / e)
        };
        for bx in range(0) {
            for by in range(1) {
                for bz in range(2) {
                    set.insert([bx as u32, by as u32, bz as u32]);
                }
            }
        }
    }
    let mut bricks: Vec<[u32; 3]> = set.into_iter().collect();
    bricks.sort_unstable();
    bricks
}

/// The 8^3 coefficients of brick `coord`, solved from the window of samples
/// around it.
fn solve_brick(band: &BandVolume, first: [i32; 3], coord: [u32; 3]) -> Vec<f32> {
    let m = WINDOW_MARGIN_VOXELS as i64;
    let e = BRICK_EDGE_COEFFICIENTS as i64;
    // Storage index a = 8 b + t is cell a - 1; the window's first cell is 8 b - 1 - m.
    let window_first = [0, 1, 2].map(|d| i64::from(first[d]) + i64::from(coord[d]) * e - 1 - m);
    let samples = window_samples(band, window_first);
    let volume = PaddedVolume::from_counted_volume(&samples);
    let solved = solve_in_place(volume);
    let offset = WINDOW_MARGIN_VOXELS + 1;
    let mut out = Vec::with_capacity(BRICK_EDGE_COEFFICIENTS.pow(3));
    for x in 0..BRICK_EDGE_COEFFICIENTS {
        for y in 0..BRICK_EDGE_COEFFICIENTS {
            let row = solved.stored_row(x + offset, y + offset);
            out.extend_from_slice(&row[offset..offset + BRICK_EDGE_COEFFICIENTS]);
        }
    }
    out
}

/// The window's samples: known voxels as they are, the rest off-band values
/// (a signed distance takes the sign of the nearest known voxel, found by a
/// breadth-first flood from the known ones).
fn window_samples(band: &BandVolume, window_first: [i64; 3]) -> Volume {
    let n = WINDOW;
    let index = |x: usize, y: usize, z: usize| (x * n + y) * n + z;
    let mut data = vec![0.0f32; n * n * n];
    let mut sign = vec![0i8; n * n * n];
    let mut known = vec![false; n * n * n];
    let mut queue = VecDeque::new();
    let voxel = |d: usize, l: usize| (window_first[d] + l as i64).clamp(i32::MIN.into(), i32::MAX.into()) as i32;
    for x in 0..n {
        for y in 0..n {
            // One leaf lookup per run of voxels along z that share a leaf.
            let mut z = 0;
            while z < n {
                let (origin, first_slot) = leaf_slot([voxel(0, x), voxel(1, y), voxel(2, z)]);
                let run = (LEAF_EDGE_VOXELS as usize - first_slot % 8).min(n - z);
                if let Some(leaf) = band.leaves.get(&origin) {
                    for r in 0..run {
                        let slot = first_slot + r;
                        if leaf.known[slot / 64] >> (slot % 64) & 1 == 1 {
                            let (at, v) = (index(x, y, z + r), leaf.values[slot]);
                            data[at] = v;
                            known[at] = true;
                            sign[at] = if v < 0.0 { -1 } else { 1 };
                            queue.push_back(at);
                        }
                    }
                }
                z += run;
            }
        }
    }
    match band.off_band {
        OffBand::Constant(c) => {
            for (v, &k) in data.iter_mut().zip(&known) {
                if !k {
                    *v = c;
                }
            }
        }
        OffBand::SignedDistance { background } => {
            flood_signs(&mut sign, &mut queue, n);
            for ((v, &k), &s) in data.iter_mut().zip(&known).zip(&sign) {
                if !k {
                    *v = if s < 0 { -background } else { background };
                }
            }
        }
    }
    Volume {
        dims: [n as u32; 3],
        data,
    }
}

/// Spreads signs from the queued entries to every unsigned one, six-connected.
fn flood_signs(sign: &mut [i8], queue: &mut VecDeque<usize>, n: usize) {
    while let Some(at) = queue.pop_front() {
        let (x, y, z) = (at / (n * n), at / n % n, at % n);
        let s = sign[at];
        let mut visit = |next: usize| {
            if sign[next] == 0 {
                sign[next] = s;
                queue.push_back(next);
            }
        };
        if x > 0 {
            visit(at - n * n);
        }
        if x + 1 < n {
            visit(at + n * n);
        }
        if y > 0 {
            visit(at - n);
        }
        if y + 1 < n {
            visit(at + n);
        }
        if z > 0 {
            visit(at - 1);
        }
        if z + 1 < n {
            visit(at + 1);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn voxels_are_kept_at_any_index_and_counted_once() {
        let mut band = BandVolume::new(OffBand::Constant(0.0));
        for (i, index) in [[-1, -9, 0], [7, 8, -64], [-1, -9, 0], [1000, -3, 5]]
            .into_iter()
            .enumerate()
        {
            band.set(index, i as f32).unwrap();
        }
        assert_eq!(band.voxel_count(), 3);
        assert_eq!(band.get([-1, -9, 0]), Some(2.0));
        assert_eq!(band.get([7, 8, -64]), Some(1.0));
        assert_eq!(band.get([7, 8, -63]), None);
        assert_eq!(band.index_bounds(), Some(([-1, -9, -64], [1000, 8, 5])));
        assert!(band.set([0, 0, 0], f32::NAN).is_err());
        band.negate();
        assert_eq!(band.get([1000, -3, 5]), Some(-3.0));
    }

    /// A band two voxels thick around the plane x = 0.5 of f = 0.5 - x (positive
    /// inside, x < 0.5): far from it the off-band values take each side's sign.
    #[test]
    fn off_band_voxels_take_the_sign_of_their_side() {
        let mut band = BandVolume::new(OffBand::SignedDistance { background: 2.0 });
        for x in -1..=2 {
            for y in -20..20 {
                for z in -20..20 {
                    band.set([x, y, z], 0.5 - x as f32).unwrap();
                }
            }
        }
        let (first, _) = band.index_bounds().unwrap();
        let grid = band_grid(&band, DVec3::ZERO, DVec3::ONE).unwrap();
        let spline = fit_band(&band, grid, first).unwrap();
        // The spline interpolates the band's voxels at their centres.
        for p in [
            DVec3::new(0.0, 1.0, -4.0),
            DVec3::new(1.0, 9.0, 3.0),
            DVec3::new(-1.0, -19.0, 19.0),
        ] {
            let v = spline.eval(p).unwrap();
            assert!((v - (0.5 - p.x)).abs() < 1e-5, "{p}: {v}");
        }
        // Windows reach 6 voxels past the band: there the flood set +-2.
        let samples = window_samples(&band, [-7, -3, -3]);
        let at = |x: usize| samples.data[(x * WINDOW + 10) * WINDOW + 10];
        assert_eq!(at(0), 2.0, "x = -7 is inside");
        assert_eq!(at(6), 1.5, "x = -1 is a band voxel");
        assert_eq!(at(13), -2.0, "x = 6 is outside");
    }
}
