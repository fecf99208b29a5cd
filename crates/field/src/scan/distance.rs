//! The `distance` fit of a mesh: the exact signed distance to its triangles in a
//! narrow band, signed by the generalized winding number, then the quasi-interpolant.
//!
//! f(x) = d(x) where the winding number w(x) > 1/2 and -d(x) elsewhere, with d the
//! distance to the closest triangle, clamped to [`TRUNCATION_CELLS`] cells. For a closed mesh that is the signed distance
//! (Lipschitz 1), so the band of [`crate::fit_closure`] applies as it is. Where the
//! mesh has holes, f jumps from -d to +d across the surface w = 1/2 that spans each
//! hole, and the fitted surface closes the hole there. That jump is not seen by a
//! Lipschitz bound on d, so the blocks inside each hole's bounding box (grown by the
//! band) are added to the band.
//!
//! Cost: along each row of samples the previous sample's distance bounds the
//! next (d is 1-Lipschitz), which prunes the closest-triangle search, and the
//! sign is carried over from the previous sample when the new one lies inside
//! the previous one's ball free of triangles (where the winding number cannot
//! jump) and outside every hole's box (where it could cross 1/2 smoothly). The
//! hole's spanning surface w = 1/2 is assumed to lie within its loop's box grown
//! by the band, which holds for loops that are close to planar.

use glam::DVec3;

use super::bvh::TriangleBvh;
use crate::fit_scene::{find_band_blocks, fit_blocks};
use crate::{BRICK_EDGE_COEFFICIENTS, Closure, FieldError, Grid, LIPSCHITZ_BAND_CELLS, Progress, Scan, Spline};

/// The distance to the triangles, without a sign (for the band search).
struct Unsigned<'a>(&'a TriangleBvh);

impl Closure for Unsigned<'_> {
    fn eval(&self, x: DVec3) -> f64 {
        self.0.distance(x)
    }
    fn lipschitz(&self) -> f64 {
        1.0
    }
}

/// Distances beyond this many cells are clamped to it: the cells that the surface
/// crosses read samples at most 2.5 cells from it, so their polynomials are exact,
/// and the far part of the band only needs the sign.
pub const TRUNCATION_CELLS: f64 = 4.0;

/// The signed distance, positive inside (winding number above 1/2), truncated at
/// `truncation` (world units).
struct Signed<'a> {
    bvh: &'a TriangleBvh,
    truncation: f64,
    /// The holes' boxes grown by the band, where the sign is never carried over.
    holes: Vec<(DVec3, DVec3)>,
}

/// With more holes than this, no sign is carried over (the box tests would cost more).
const MAX_HOLES_FOR_CARRYING: usize = 64;

impl Closure for Signed<'_> {
    fn eval(&self, x: DVec3) -> f64 {
        let mut out = [0.0];
        self.eval_row(&[x], &mut out);
        out[0]
    }
    fn lipschitz(&self) -> f64 {
        1.0
    }
    fn eval_row(&self, xs: &[DVec3], out: &mut [f64]) {
        // The distance is 1-Lipschitz: the previous point's distance plus the step
        // bounds this one's, and a tight bound prunes most of the hierarchy.
        //
        // The sign is carried over from the previous point when this one lies in the
        // previous point's ball free of triangles: there the winding number does not
        // jump, and away from holes it does not cross 1/2 either.
        let cap = self.truncation * self.truncation;
        let mut previous: Option<(DVec3, f64, bool)> = None;
        for (&x, o) in xs.iter().zip(out) {
            let bound = previous.map_or(cap, |(p, d, _)| {
                let b = (d + p.distance(x)) * (1.0 + 1e-9) + f64::MIN_POSITIVE;
                (b * b).min(cap)
            });
            let d = self.bvh.distance_squared_below(x, bound).sqrt().min(self.truncation);
            let inside = match previous {
                Some((p, dp, inside)) if p.distance(x) < 0.999 * dp && self.may_carry(x) => inside,
                _ => self.bvh.winding_number(x) > 0.5,
            };
            previous = Some((x, d, inside));
            *o = if inside { d } else { -d };
        }
    }
}

impl Signed<'_> {
    fn may_carry(&self, x: DVec3) -> bool {
        self.holes.len() <= MAX_HOLES_FOR_CARRYING
            && !self
                .holes
                .iter()
                .any(|(lo, hi)| x.cmpge(*lo).all() && x.cmple(*hi).all())
    }
}

/// Fits the signed distance of `scan`'s triangles on `grid`.
pub fn fit_distance(scan: &Scan, grid: Grid, progress: &dyn Progress) -> Result<Spline, FieldError> {
    if scan.triangles().is_empty() {
        return Err(FieldError::bad_parameter(
            "fit",
            "the distance fit needs triangles and this scan has none; use the points fit \
             (a point cloud with normals)",
        ));
    }
    progress.start("building the triangle hierarchy", 1);
    let bvh = TriangleBvh::new(scan.positions(), scan.triangles());
    progress.finish();
    progress.start("finding the band", 1);
    let mut blocks = find_band_blocks(&Unsigned(&bvh), &grid, 1.0)?;
    let holes = hole_boxes(scan, &grid);
    blocks.extend(holes.iter().flat_map(|&(lo, hi)| blocks_in(&grid, lo, hi)));
    blocks.sort_unstable();
    blocks.dedup();
    progress.finish();
    let signed = Signed {
        bvh: &bvh,
        truncation: TRUNCATION_CELLS * grid.h.max_element(),
        holes,
    };
    fit_blocks(&signed, grid, &blocks, progress)
}

/// The bounding box of each hole (a loop of boundary edges), grown by the band's half-width.
fn hole_boxes(scan: &Scan, grid: &Grid) -> Vec<(DVec3, DVec3)> {
    let grow = grid.h * (LIPSCHITZ_BAND_CELLS + 1.0);
    scan.holes().iter().map(|h| (h.min - grow, h.max + grow)).collect()
}

/// The blocks that meet the box `lo..hi`.
fn blocks_in(grid: &Grid, lo: DVec3, hi: DVec3) -> Vec<[u32; 3]> {
    let extent = grid.dims.map(|n| n.div_ceil(BRICK_EDGE_COEFFICIENTS as u32));
    let (first, last) = (block_of(grid, lo, extent), block_of(grid, hi, extent));
    let mut out = Vec::new();
    for x in first[0]..=last[0] {
        for y in first[1]..=last[1] {
            for z in first[2]..=last[2] {
                out.push([x, y, z]);
            }
        }
    }
    out
}

fn block_of(grid: &Grid, p: DVec3, extent: [u32; 3]) -> [u32; 3] {
    let g = grid.to_grid(p) / BRICK_EDGE_COEFFICIENTS as f64;
    [0, 1, 2].map(|d| (g[d].floor().max(0.0) as u32).min(extent[d] - 1))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::NoProgress;

    #[test]
    fn a_point_cloud_is_refused() {
        let scan = Scan::new(vec![DVec3::ZERO, DVec3::X], vec![], None).unwrap();
        let grid = scan.domain(16).unwrap();
        let e = fit_distance(&scan, grid, &NoProgress).unwrap_err();
        assert!(e.to_string().contains("points fit"), "{e}");
    }
}
