//! Narrow-band fitting of closures with the local quasi-interpolant.
//!
//! Per axis c_i = (-f_{i-1} + 10 f_i - f_{i+1}) / 8 with f_i = f at the centre of
//! cell i; this is exact on quadratics. Coefficients are computed only in bricks
//! near the surface, found by descending an octree of 8^3-cell blocks and
//! discarding every block that the closure's Lipschitz bound L proves far from
//! the surface.
//!
//! The proof: with w = (-1, 10, -1) / 8 per axis, |c_j - f(x_j)| <= L h_max
//! sum |w_a w_b w_c| |(a, b, c)| < 1.6 L h_max, and the 27 coefficients acting
//! on a cell sit at most |h| from its centre. So when |f(centre)| exceeds
//! L (|h| + 1.6 h_max) all 27 have the sign of f(centre): the spline has no zero
//! in that cell, and the exact active-cell search would drop it anyway.

use glam::DVec3;
use rayon::prelude::*;

use crate::bricks::BRICK_EDGE_COEFFICIENTS;
use crate::{Closure, CoefficientBricks, FieldError, Grid, Progress, Scene, Spline};

/// The band's half-width in cell units for cubic cells: sqrt(3) + 1.6.
pub const LIPSCHITZ_BAND_CELLS: f64 = 1.732_050_807_568_877_2 + 1.6;

/// Fits built-in `scene` on a grid of `res` cells along its longest side.
pub fn fit_scene(scene: Scene, res: u32, progress: &dyn Progress) -> Result<Spline, FieldError> {
    let (min, max) = scene.domain();
    let grid = Grid::cubic(res, min, max)?;
    fit_closure(&scene, grid, progress)
}

/// Fits `f` on `grid`, storing coefficients only in the band around f = 0.
pub fn fit_closure(f: &dyn Closure, grid: Grid, progress: &dyn Progress) -> Result<Spline, FieldError> {
    let lipschitz = f.lipschitz();
    if !(lipschitz.is_finite() && lipschitz > 0.0) {
        return Err(FieldError::bad_parameter(
            "lipschitz",
            format!("{lipschitz}; expected a positive bound"),
        ));
    }
    let band_blocks = find_band_blocks(f, &grid, lipschitz)?;
    fit_blocks(f, grid, &band_blocks, progress)
}

/// Fits `f` by the quasi-interpolant on the cells of `blocks` (8^3-cell blocks,
/// in block coordinates) and stores nothing elsewhere.
pub(crate) fn fit_blocks(
    f: &dyn Closure,
    grid: Grid,
    blocks: &[[u32; 3]],
    progress: &dyn Progress,
) -> Result<Spline, FieldError> {
    let mut store = CoefficientBricks::new(grid.dims.map(|n| n + 2));
    let bricks = bricks_of_blocks(blocks, store.brick_extent());
    progress.start("fitting coefficient bricks", bricks.len() as u64);
    let values: Vec<Vec<f32>> = bricks
        .par_iter()
        .map(|&b| {
            if progress.cancelled() {
                return vec![f32::NAN; BRICK_EDGE_COEFFICIENTS.pow(3)];
            }
            let v = quasi_interpolate_brick(f, &grid, b);
            progress.advance(1);
            v
        })
        .collect();
    progress.finish();
    for (coord, v) in bricks.into_iter().zip(values) {
        store.insert_brick(coord, &v);
    }
    Spline::new(grid, store)
}

/// Host bytes a band block costs while it is fitted: its brick's coefficients,
/// once as computed and once in the store.
const BYTES_PER_BAND_BLOCK: u64 = 2 * (BRICK_EDGE_COEFFICIENTS.pow(3) * 4) as u64;

/// Nodes a level of the descent needs before its count predicts the band.
const NODES_TO_PREDICT: usize = 64;

/// Blocks of 8^3 cells (in block coordinates) that may hold a zero of the spline;
/// refused up front, with the estimate, where the band would not fit in memory.
pub(crate) fn find_band_blocks(f: &dyn Closure, grid: &Grid, lipschitz: f64) -> Result<Vec<[u32; 3]>, FieldError> {
    let blocks = grid.dims.map(|n| n.div_ceil(BRICK_EDGE_COEFFICIENTS as u32));
    let top = blocks.iter().copied().max().unwrap_or(1).next_power_of_two();
    let tau = lipschitz * (grid.h.length() + 1.6 * grid.h.max_element());
    let mut level = vec![([0u32; 3], top)];
    let mut band = Vec::new();
    while !level.is_empty() {
        let next: Vec<([u32; 3], u32)> = level
            .par_iter()
            .flat_map_iter(|&(lo, size)| {
                let keep = node_may_hold_zero(f, grid, lo, size, lipschitz, tau);
                children(lo, size, blocks, keep)
            })
            .collect();
        let (leaves, inner): (Vec<_>, Vec<_>) = next.into_iter().partition(|&(_, s)| s == 0);
        band.extend(leaves.into_iter().map(|(lo, _)| lo));
        level = inner;
        check_band_fits(grid, band.len(), &level)?;
    }
    band.sort_unstable();
    Ok(band)
}

/// Refuses a band that would not fit in memory. A surface crosses a kept node of
/// `s` blocks a side in about `s^2` blocks, so once a level has many nodes, its
/// count times `s^2` predicts the band's blocks.
fn check_band_fits(grid: &Grid, leaves: usize, level: &[([u32; 3], u32)]) -> Result<(), FieldError> {
    let Some(&(_, side)) = level.first() else {
        return Ok(());
    };
    if level.len() < NODES_TO_PREDICT {
        return Ok(());
    }
    let blocks = leaves as u64 + level.len() as u64 * u64::from(side).pow(2);
    let needed = blocks.saturating_mul(BYTES_PER_BAND_BLOCK);
    crate::memory::check_available(
        || {
            format!(
                "fitting the band of a {}x{}x{} grid (about {blocks} blocks of 8^3 cells, estimated from {} blocks of {side}^3 at a coarser level) on this machine's available memory",
                grid.dims[0],
                grid.dims[1],
                grid.dims[2],
                level.len()
            )
        },
        needed,
    )
}

/// The children of a kept node; a kept single block comes back with size 0 (a leaf).
fn children(lo: [u32; 3], size: u32, blocks: [u32; 3], keep: bool) -> Vec<([u32; 3], u32)> {
    if !keep {
        return Vec::new();
    }
    if size == 1 {
        return vec![(lo, 0)];
    }
    let half = size / 2;
    let mut out = Vec::with_capacity(8);
    for n in 0..8u32 {
        let c = [
            lo[0] + (n & 1) * half,
            lo[1] + (n >> 1 & 1) * half,
            lo[2] + (n >> 2 & 1) * half,
        ];
        if (0..3).all(|d| c[d] < blocks[d]) {
            out.push((c, half));
        }
    }
    out
}

/// Whether some cell centre in the node of `size` blocks at block `lo` can have |f| <= tau.
fn node_may_hold_zero(f: &dyn Closure, grid: &Grid, lo: [u32; 3], size: u32, lipschitz: f64, tau: f64) -> bool {
    let b = BRICK_EDGE_COEFFICIENTS as i64;
    let first = lo.map(|l| i64::from(l) * b);
    let last = [0, 1, 2].map(|d| ((i64::from(lo[d]) + i64::from(size)) * b).min(i64::from(grid.dims[d])) - 1);
    let (p0, p1) = (grid.cell_centre(first), grid.cell_centre(last));
    let centre = (p0 + p1) * 0.5;
    let radius = (p1 - p0).length() * 0.5;
    let value = f.eval(centre);
    // A NaN from the closure keeps the node: never drop what cannot be proved empty.
    let excess = value.abs() - lipschitz * radius;
    excess.is_nan() || excess <= tau * (1.0 + 1e-9) + 1e-300
}

/// The coefficient bricks that the cells of the band blocks read: block b reads
/// storage indices 8b .. 8b + 9, that is bricks b and b + 1 along each axis.
fn bricks_of_blocks(blocks: &[[u32; 3]], brick_extent: [u32; 3]) -> Vec<[u32; 3]> {
    let mut bricks: Vec<[u32; 3]> = blocks
        .iter()
        .flat_map(|&b| {
            (0..8u32).filter_map(move |n| {
                let c = [b[0] + (n & 1), b[1] + (n >> 1 & 1), b[2] + (n >> 2 & 1)];
                (0..3).all(|d| c[d] < brick_extent[d]).then_some(c)
            })
        })
        .collect();
    bricks.sort_unstable_by_key(|&c| crate::morton_encode(c));
    bricks.dedup();
    bricks
}

/// The 8^3 coefficients of brick `coord` by the quasi-interpolant.
fn quasi_interpolate_brick(f: &dyn Closure, grid: &Grid, coord: [u32; 3]) -> Vec<f32> {
    const S: usize = BRICK_EDGE_COEFFICIENTS + 2;
    let b = BRICK_EDGE_COEFFICIENTS as i64;
    // Storage index a = 8 B + m holds c_{a-1}; it needs samples at cells a-2, a-1, a.
    let first = coord.map(|c| i64::from(c) * b - 2);
    let mut samples = vec![0.0f64; S * S * S];
    let mut row = [DVec3::ZERO; S];
    for x in 0..S {
        for y in 0..S {
            for (z, p) in row.iter_mut().enumerate() {
                *p = grid.cell_centre([first[0] + x as i64, first[1] + y as i64, first[2] + z as i64]);
            }
            let at = (x * S + y) * S;
            f.eval_row(&row, &mut samples[at..at + S]);
        }
    }
    let q = |a: f64, c: f64, d: f64| (-a + 10.0 * c - d) * 0.125;
    // Filter along z, then y, then x.
    let mut tz = vec![0.0; S * S * BRICK_EDGE_COEFFICIENTS];
    for xy in 0..S * S {
        for z in 0..BRICK_EDGE_COEFFICIENTS {
            let s = &samples[xy * S + z..xy * S + z + 3];
            tz[xy * BRICK_EDGE_COEFFICIENTS + z] = q(s[0], s[1], s[2]);
        }
    }
    let mut ty = vec![0.0; S * BRICK_EDGE_COEFFICIENTS * BRICK_EDGE_COEFFICIENTS];
    for x in 0..S {
        for y in 0..BRICK_EDGE_COEFFICIENTS {
            for z in 0..BRICK_EDGE_COEFFICIENTS {
                let at = |yy: usize| tz[(x * S + yy) * BRICK_EDGE_COEFFICIENTS + z];
                ty[(x * BRICK_EDGE_COEFFICIENTS + y) * BRICK_EDGE_COEFFICIENTS + z] = q(at(y), at(y + 1), at(y + 2));
            }
        }
    }
    let mut out = vec![0.0f32; BRICK_EDGE_COEFFICIENTS.pow(3)];
    for x in 0..BRICK_EDGE_COEFFICIENTS {
        for yz in 0..BRICK_EDGE_COEFFICIENTS * BRICK_EDGE_COEFFICIENTS {
            let at = |xx: usize| ty[xx * BRICK_EDGE_COEFFICIENTS * BRICK_EDGE_COEFFICIENTS + yz];
            out[x * BRICK_EDGE_COEFFICIENTS * BRICK_EDGE_COEFFICIENTS + yz] = q(at(x), at(x + 1), at(x + 2)) as f32;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::NoProgress;

    struct Quadratic;
    impl Closure for Quadratic {
        fn eval(&self, x: DVec3) -> f64 {
            0.36 - x.length_squared() + 0.1 * x.x * x.y - 0.05 * x.z
        }
        fn lipschitz(&self) -> f64 {
            3.0
        }
    }

    #[test]
    fn quasi_interpolant_is_exact_on_quadratics() {
        let grid = Grid::cubic(20, DVec3::splat(-1.0), DVec3::splat(1.0)).unwrap();
        let s = fit_closure(&Quadratic, grid, &NoProgress).unwrap();
        let mut checked = 0;
        for i in 0..200 {
            let t = i as f64 / 200.0;
            let p = DVec3::new((t * 17.0).sin(), (t * 23.0).cos(), (t * 5.0).sin()) * 0.7;
            if let Some(v) = s.eval(p) {
                assert!((v - Quadratic.eval(p)).abs() < 1e-6, "{p}: {v}");
                checked += 1;
            }
        }
        assert!(checked > 50, "only {checked} points had coefficients");
    }

    #[test]
    fn a_band_over_the_memory_is_refused_up_front_with_the_estimate() {
        // A sphere at 2^20 cells a side: a band of about 10^10 blocks, tens of TB,
        // refused from the coarse levels of the descent (it would not end otherwise).
        let err = fit_scene(Scene::Sphere, 1 << 20, &NoProgress).unwrap_err();
        let message = err.to_string();
        assert!(matches!(err, FieldError::TooLarge { .. }), "{message}");
        assert!(
            message.contains("1048576x1048576x1048576") && message.contains("TB"),
            "{message}"
        );
        // A band that fits is not refused, though its descent has many nodes.
        let grid = Grid::cubic(1024, DVec3::splat(-1.0), DVec3::splat(1.0)).unwrap();
        assert!(find_band_blocks(&Scene::Sphere, &grid, 1.0).is_ok());
    }

    #[test]
    fn band_is_thin_and_covers_the_surface() {
        let s = fit_scene(Scene::Sphere, 256, &NoProgress).unwrap();
        let stored = s.coefficients().stored_coefficients();
        let dense = 258u64 * 258 * 258;
        assert!(stored < dense / 4, "stored {stored} of {dense}");
        // Every point on the sphere has coefficients and a small value.
        for i in 0..500 {
            let t = i as f64 * 0.37;
            let dir = DVec3::new(t.sin() * (t * 0.3).cos(), t.cos() * (t * 0.3).cos(), (t * 0.3).sin()).normalize();
            let v = s.eval(dir * 0.8).expect("a surface point lies in the band");
            assert!(v.abs() < 1e-3, "{v}");
        }
    }
}
