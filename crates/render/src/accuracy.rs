//! How far one render is from a reference render of the same camera: the
//! pixels it misses or adds, and its depth error in cell units.

use crate::{RenderError, RenderOutput};

/// The error that a pixel shown in only one of the two images counts as in
/// [`Accuracy::p99_pixel`], in cells: as bad as a depth off by a whole cell.
pub const MISMATCH_CELLS: f64 = 1.0;

/// One render measured against a reference.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Accuracy {
    /// Pixels in the image.
    pub pixels: usize,
    /// Pixels the reference shows the surface in.
    pub reference_hits: usize,
    /// Pixels the reference hits and the render does not.
    pub missed: usize,
    /// Pixels the render hits and the reference does not.
    pub extra: usize,
    /// The median of |Z - Z_ref| / cell over pixels hit in both (0 where none is).
    pub median_depth: f64,
    /// The 99th percentile of the same.
    pub p99_depth: f64,
    /// The largest of the same.
    pub max_depth: f64,
    /// The 99th percentile, over the pixels either image hits, of the pixel
    /// error: the depth error in cells up to [`MISMATCH_CELLS`], and
    /// [`MISMATCH_CELLS`] for a missed or extra pixel. One number for the trade
    /// between time and error: below 1 only when fewer than 1 % of the pixels
    /// are missed or extra.
    pub p99_pixel: f64,
}

impl Accuracy {
    /// Measures `run` against `reference` (same size), depths divided by `cell`,
    /// the edge of one cell in world units.
    pub fn of(run: &RenderOutput, reference: &RenderOutput, cell: f64) -> Result<Self, RenderError> {
        if (run.width, run.height) != (reference.width, reference.height) {
            return Err(RenderError::BadSetting {
                what: "reference",
                message: format!(
                    "a {}x{} render cannot be compared with a {}x{} reference",
                    run.width, run.height, reference.width, reference.height
                ),
            });
        }
        if !(cell.is_finite() && cell > 0.0) {
            return Err(RenderError::BadSetting {
                what: "cell",
                message: format!("{cell}; expected a positive cell edge"),
            });
        }
        let mut depth = Vec::new();
        let mut pixel = Vec::new();
        let (mut missed, mut extra) = (0, 0);
        for n in 0..run.depth.len() {
            match (run.is_hit(n), reference.is_hit(n)) {
                (true, true) => {
                    let e = f64::from((run.depth[n] - reference.depth[n]).abs()) / cell;
                    depth.push(e);
                    pixel.push(e.min(MISMATCH_CELLS));
                }
                (false, true) => {
                    missed += 1;
                    pixel.push(MISMATCH_CELLS);
                }
                (true, false) => {
                    extra += 1;
                    pixel.push(MISMATCH_CELLS);
                }
                (false, false) => {}
            }
        }
        depth.sort_by(f64::total_cmp);
        pixel.sort_by(f64::total_cmp);
        Ok(Self {
            pixels: run.depth.len(),
            reference_hits: reference.hit_count(),
            missed,
            extra,
            median_depth: percentile(&depth, 0.5),
            p99_depth: percentile(&depth, 0.99),
            max_depth: depth.last().copied().unwrap_or(0.0),
            p99_pixel: percentile(&pixel, 0.99),
        })
    }

    /// Missed pixels as a share of the reference's hit pixels (0 where it hits none).
    pub fn missed_share(&self) -> f64 {
        share(self.missed, self.reference_hits)
    }

    /// Extra pixels as a share of the reference's hit pixels (0 where it hits
    /// none and the render none either, 1 where only the render hits).
    pub fn extra_share(&self) -> f64 {
        match (self.extra, self.reference_hits) {
            (0, _) => 0.0,
            (_, 0) => 1.0,
            (e, r) => share(e, r),
        }
    }
}

fn share(part: usize, whole: usize) -> f64 {
    if whole == 0 { 0.0 } else { part as f64 / whole as f64 }
}

/// The nearest-rank percentile `p` (0..1) of `sorted`; 0 when it is empty.
pub(crate) fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let rank = (p * sorted.len() as f64).ceil() as usize;
    sorted[rank.clamp(1, sorted.len()) - 1]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn image(depths: &[f32]) -> RenderOutput {
        let mut out = RenderOutput::empty(depths.len() as u32, 1, [0, 0, 0, 255]);
        out.depth.copy_from_slice(depths);
        out
    }

    #[test]
    fn counts_missed_and_extra_pixels_and_depth_errors_in_cells() {
        let inf = f32::INFINITY;
        let reference = image(&[1.0, 2.0, 3.0, inf, 5.0]);
        let run = image(&[1.5, 2.0, inf, 4.0, 5.25]);
        let a = Accuracy::of(&run, &reference, 0.5).unwrap();
        assert_eq!((a.pixels, a.reference_hits, a.missed, a.extra), (5, 4, 1, 1));
        // Depth errors 1.0, 0.0 and 0.5 cells over the three pixels hit in both.
        assert_eq!((a.median_depth, a.max_depth, a.p99_depth), (0.5, 1.0, 1.0));
        assert_eq!(a.missed_share(), 0.25);
        assert_eq!(a.extra_share(), 0.25);
        assert_eq!(a.p99_pixel, MISMATCH_CELLS);
    }

    #[test]
    fn a_render_equal_to_its_reference_has_no_error() {
        let reference = image(&[1.0, f32::INFINITY, 3.0]);
        let a = Accuracy::of(&reference, &reference, 1.0).unwrap();
        assert_eq!((a.missed, a.extra, a.p99_pixel, a.max_depth), (0, 0, 0.0, 0.0));
    }

    #[test]
    fn empty_images_and_mismatched_sizes() {
        let empty = image(&[f32::INFINITY; 3]);
        let a = Accuracy::of(&empty, &empty, 1.0).unwrap();
        assert_eq!((a.missed_share(), a.extra_share(), a.p99_pixel), (0.0, 0.0, 0.0));
        let only_run = Accuracy::of(&image(&[1.0, f32::INFINITY, f32::INFINITY]), &empty, 1.0).unwrap();
        assert_eq!(only_run.extra_share(), 1.0);
        assert!(Accuracy::of(&image(&[1.0]), &empty, 1.0).is_err());
        assert!(Accuracy::of(&empty, &empty, 0.0).is_err());
    }

    #[test]
    fn percentile_is_nearest_rank() {
        let v: Vec<f64> = (1..=100).map(f64::from).collect();
        assert_eq!(percentile(&v, 0.99), 99.0);
        assert_eq!(percentile(&v, 0.5), 50.0);
        assert_eq!(percentile(&v, 1.0), 100.0);
        assert_eq!(percentile(&v, 0.0), 1.0);
        assert_eq!(percentile(&[], 0.5), 0.0);
    }
}
