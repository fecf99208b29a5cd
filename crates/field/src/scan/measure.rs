//! How far given points lie from the fitted surface f = 0, measured by root
//! finding along the gradient.

use glam::DVec3;
use rayon::prelude::*;

use crate::Spline;

/// Steps per cell while looking for a sign change.
const SEARCH_STEPS_PER_CELL: f64 = 8.0;

/// Bisection steps after a sign change (the bracket shrinks to 2^-40 of a step).
const BISECTIONS: u32 = 40;

/// The distance from `p` to the surface f = 0 along the line through `p` in the
/// gradient's direction, searched up to `reach` (world units) each way; `None`
/// where no root lies within reach or the field is not stored at `p`.
///
/// This is an upper bound of the Euclidean distance to the surface, and equal to
/// it where the gradient at `p` points at the closest surface point.
pub fn distance_to_surface(spline: &Spline, p: DVec3, reach: f64) -> Option<f64> {
    let f0 = spline.eval(p)?;
    if f0 == 0.0 {
        return Some(0.0);
    }
    let dir = spline.gradient(p)?.normalize_or_zero();
    if dir == DVec3::ZERO {
        return None;
    }
    // Downhill when f > 0, uphill when f < 0: the side where the root should be.
    let towards = if f0 > 0.0 { -dir } else { dir };
    let step = spline.grid().h.min_element() / SEARCH_STEPS_PER_CELL;
    let near = root_along(spline, p, towards, f0, step, reach);
    let far_reach = near.unwrap_or(reach);
    let other = root_along(spline, p, -towards, f0, step, far_reach);
    match (near, other) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    }
}

/// The first root of f(p + t dir) for t in (0, reach], to bisection precision.
fn root_along(spline: &Spline, p: DVec3, dir: DVec3, f0: f64, step: f64, reach: f64) -> Option<f64> {
    let mut lo = 0.0;
    let mut t = 0.0;
    while t < reach {
        t = (t + step).min(reach);
        let f = spline.eval(p + t * dir)?;
        if (f > 0.0) != (f0 > 0.0) || f == 0.0 {
            let mut hi = t;
            for _ in 0..BISECTIONS {
                let mid = 0.5 * (lo + hi);
                match spline.eval(p + mid * dir) {
                    Some(v) if (v > 0.0) == (f0 > 0.0) && v != 0.0 => lo = mid,
                    _ => hi = mid,
                }
            }
            return Some(0.5 * (lo + hi));
        }
        lo = t;
    }
    None
}

/// Distances of points from the surface in cell units, summarized.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceDistances {
    /// Points measured.
    pub points: usize,
    /// Points with no surface within reach (counted as infinitely far in the quantiles).
    pub missed: usize,
    /// Median distance, in cells.
    pub median: f64,
    /// 99th percentile, in cells.
    pub p99: f64,
    /// Largest distance, in cells.
    pub max: f64,
}

/// How far each of `points` lies from the surface, in cells, searching up to
/// `reach_cells` cells each way.
pub fn surface_distances(spline: &Spline, points: &[DVec3], reach_cells: f64) -> SurfaceDistances {
    let h = spline.grid().h.min_element();
    let mut d: Vec<f64> = points
        .par_iter()
        .map(|&p| distance_to_surface(spline, p, reach_cells * h).map_or(f64::INFINITY, |d| d / h))
        .collect();
    d.sort_unstable_by(f64::total_cmp);
    let quantile = |q: f64| {
        if d.is_empty() {
            return f64::NAN;
        }
        d[((d.len() - 1) as f64 * q).round() as usize]
    };
    SurfaceDistances {
        points: d.len(),
        missed: d.iter().filter(|x| x.is_infinite()).count(),
        median: quantile(0.5),
        p99: quantile(0.99),
        max: d.last().copied().unwrap_or(f64::NAN),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{NoProgress, Scene, fit_scene};

    #[test]
    fn distances_to_a_fitted_sphere_match_the_closed_form() {
        let s = fit_scene(Scene::Sphere, 32, &NoProgress).unwrap();
        let h = s.grid().h.x;
        for (r, dir) in [(0.75, DVec3::X), (0.83, DVec3::new(1.0, 2.0, -0.5).normalize())] {
            let d = distance_to_surface(&s, dir * r, 4.0 * h).unwrap();
            assert!((d - (0.8f64 - r).abs()).abs() < 0.02 * h, "{r}: {d}");
        }
        let far = distance_to_surface(&s, DVec3::X * 0.6, 1.0 * h);
        assert!(far.is_none(), "{far:?}");
        let stats = surface_distances(&s, &[DVec3::X * 0.8, DVec3::Y * 0.8], 2.0);
        assert_eq!(stats.missed, 0);
        assert!(stats.max < 0.01, "{stats:?}");
    }
}
