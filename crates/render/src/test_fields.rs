//! Fields for the unit tests.

use cellmarch_field::{CoefficientBricks, Grid, Spline};
use glam::DVec3;

/// A spline on `dims` cells filling `min..max` whose B-spline coefficients are
/// uniform random numbers in [-1, 1) plus `offset` (a fixed generator per `seed`).
pub fn random_spline(seed: u64, offset: f32, dims: [u32; 3], min: DVec3, max: DVec3) -> Spline {
    let grid = Grid::new(dims, min, max).unwrap();
    let extent = dims.map(|n| n + 2);
    let mut s = seed;
    let dense: Vec<f32> = (0..extent.iter().product::<u32>())
        .map(|_| {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (s >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0 + offset
        })
        .collect();
    Spline::new(grid, CoefficientBricks::from_dense(extent, &dense)).unwrap()
}
