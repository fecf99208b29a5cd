//! Helpers for the unit tests.

use glam::DVec3;

use crate::{CoefficientBricks, Grid, Spline};

/// A spline over `min..max` with coefficients uniform in [-1, 1] + `offset`, from `seed`.
pub fn random_spline(dims: [u32; 3], min: DVec3, max: DVec3, offset: f32, seed: u64) -> Spline {
    let grid = Grid::new(dims, min, max).unwrap();
    let extent = dims.map(|n| n + 2);
    let n = extent.iter().map(|&e| e as usize).product::<usize>();
    let mut s = seed;
    let dense: Vec<f32> = (0..n)
        .map(|_| {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((s >> 33) as f32 / (1u64 << 31) as f32) * 2.0 - 1.0 + offset
        })
        .collect();
    Spline::new(grid, CoefficientBricks::from_dense(extent, &dense)).unwrap()
}
