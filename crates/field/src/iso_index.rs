//! The active cells of any isovalue without a search over every cell: the
//! range of the coefficients that each brick's cells read, from the same pass
//! that the active-cell search makes (after Hadwiger et al. 2005, who kept
//! each block's minimum and maximum), so that a new level visits only the
//! bricks whose range holds it.
//!
//! The trade: the index keeps one range per brick of 8^3 coefficients (20
//! bytes, about 0.04 bytes per cell) and costs one pass over the coefficients
//! to make; a new level then runs the active-cell search on the selected
//! bricks only, with their coefficients shifted as [`Spline::level_set`]
//! shifts them, so that it finds exactly what a search of the shifted field
//! finds, without shifting (copying) the whole field.

use crate::active::{BlockRange, block_ranges, search_blocks};
use crate::{ActiveCells, ActiveSearch, FieldError, Grid, Progress, Spline};

/// The value ranges of a spline's bricks, for [`IsoIndex::active_cells`].
#[derive(Debug, Clone)]
pub struct IsoIndex {
    grid: Grid,
    extent: [u32; 3],
    /// Every stored brick with the range its cells read, in Morton order.
    blocks: Vec<BlockRange>,
}

impl IsoIndex {
    /// Indexes every stored brick of `spline`.
    pub fn new(spline: &Spline, progress: &dyn Progress) -> Self {
        progress.start("isovalue index: brick ranges", 1);
        let blocks = block_ranges(spline);
        progress.advance(1);
        progress.finish();
        Self {
            grid: *spline.grid(),
            extent: spline.coefficients().extent(),
            blocks,
        }
    }

    /// The number of indexed bricks.
    pub fn brick_count(&self) -> usize {
        self.blocks.len()
    }

    /// The smallest and largest stored coefficient, NaN left out ((inf, -inf)
    /// when none is stored), from the bricks' ranges.
    pub fn value_range(&self) -> (f32, f32) {
        self.blocks
            .iter()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), b| {
                let (l, h) = b.range();
                (lo.min(l), hi.max(h))
            })
    }

    /// Host bytes of the index.
    pub fn bytes(&self) -> u64 {
        (self.blocks.len() * size_of::<BlockRange>()) as u64
    }

    /// The bricks whose cells may hold the level f = `iso` (none for NaN), in Morton order.
    pub fn select_bricks(&self, iso: f64) -> Vec<[u32; 3]> {
        self.blocks
            .iter()
            .filter(|b| b.may_hold(iso))
            .map(|b| b.brick)
            .collect()
    }

    /// The active cells of the level set f = `iso` of `spline` (the spline this
    /// index was made from): exactly what [`Spline::active_cells`] finds on
    /// `spline.level_set(iso)`, the same cells with the same values. Only
    /// the selected bricks are read.
    pub fn active_cells(&self, spline: &Spline, iso: f64, search: ActiveSearch) -> Result<ActiveCells, FieldError> {
        self.active_cells_with(spline, iso, search, &crate::NoProgress)
    }

    /// [`IsoIndex::active_cells`], reporting each selected brick to `progress`.
    pub fn active_cells_with(
        &self,
        spline: &Spline,
        iso: f64,
        search: ActiveSearch,
        progress: &dyn Progress,
    ) -> Result<ActiveCells, FieldError> {
        if *spline.grid() != self.grid || spline.coefficients().extent() != self.extent {
            return Err(FieldError::bad_parameter(
                "spline",
                format!(
                    "grid {:?} is not the indexed grid {:?}",
                    spline.grid().dims,
                    self.grid.dims
                ),
            ));
        }
        Ok(search_blocks(spline, &self.blocks, iso, search, progress))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{NoProgress, Scene, Volume, fit_scene, fit_volume, morton_encode};
    use glam::DVec3;
    use proptest::prelude::*;

    fn volume(n: [u32; 3], values: &[f64]) -> Spline {
        let count = (n[0] * n[1] * n[2]) as usize;
        let data: Vec<f32> = (0..count).map(|i| values[i % values.len()] as f32).collect();
        let grid = Grid::new(n, DVec3::ZERO, DVec3::from_array(n.map(f64::from))).unwrap();
        fit_volume(&Volume { dims: n, data }, grid).unwrap()
    }

    /// The cells whose Bernstein control values straddle `iso`, by visiting every cell.
    fn straddling(spline: &Spline, iso: f64) -> Vec<[u32; 3]> {
        let d = spline.grid().dims;
        let mut cells = Vec::new();
        for i in 0..d[0] {
            for j in 0..d[1] {
                for k in 0..d[2] {
                    if let Some(cell) = spline.cell_bernstein([i, j, k]) {
                        let (lo, hi) = cell.range();
                        if f64::from(lo) <= iso && iso <= f64::from(hi) {
                            cells.push([i, j, k]);
                        }
                    }
                }
            }
        }
        cells
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(24))]
        #[test]
        fn the_active_cells_are_the_search_of_the_shifted_field_bit_for_bit(
            values in prop::collection::vec(-1.0f64..1.0, 5..60),
            dims in prop::array::uniform3(1u32..20),
            c in -1.2f64..1.2,
        ) {
            let spline = volume(dims, &values);
            let index = IsoIndex::new(&spline, &NoProgress);
            // A control value itself too, where the comparisons are tight.
            let at = f64::from(spline.cell_bernstein([0, 0, 0]).unwrap().0[13]);
            for level in [c, at] {
                let shifted = spline.level_set(level);
                for search in [ActiveSearch::Exact, ActiveSearch::Sampled { samples: 4 }] {
                    let fast = index.active_cells(&spline, level, search).unwrap();
                    prop_assert_eq!(&fast, &shifted.active_cells(search, &NoProgress));
                }
            }
        }

        #[test]
        fn every_straddling_cell_lies_in_a_selected_brick(
            values in prop::collection::vec(-1.0f64..1.0, 5..60),
            dims in prop::array::uniform3(1u32..20),
            c in -1.2f64..1.2,
        ) {
            let spline = volume(dims, &values);
            let index = IsoIndex::new(&spline, &NoProgress);
            let bricks = index.select_bricks(c);
            for cell in straddling(&spline, c) {
                let brick = cell.map(|v| v / crate::BRICK_EDGE_COEFFICIENTS as u32);
                prop_assert!(bricks.contains(&brick), "{:?} in {:?}", cell, brick);
            }
        }
    }

    #[test]
    fn at_zero_the_index_gives_the_search_of_the_field_itself() {
        for scene in Scene::ALL {
            let spline = fit_scene(scene, 24, &NoProgress).unwrap();
            let index = IsoIndex::new(&spline, &NoProgress);
            for search in [ActiveSearch::Exact, ActiveSearch::Sampled { samples: 3 }] {
                let fast = index.active_cells(&spline, 0.0, search).unwrap();
                assert_eq!(fast, spline.active_cells(search, &NoProgress), "{scene:?} {search:?}");
                // The band-limited field: its other levels exist near the surface only.
                let c = 0.02;
                let fast = index.active_cells(&spline, c, search).unwrap();
                let shifted = spline.level_set(c).active_cells(search, &NoProgress);
                assert_eq!(fast, shifted, "{scene:?} {search:?} at {c}");
            }
        }
    }

    #[test]
    fn outside_the_values_nothing_is_selected() {
        let spline = volume([5, 4, 6], &[0.1, 0.5, -0.3, 0.25]);
        let index = IsoIndex::new(&spline, &NoProgress);
        for c in [10.0, -10.0, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            assert!(index.select_bricks(c).is_empty(), "{c}");
            assert!(index.active_cells(&spline, c, ActiveSearch::Exact).unwrap().is_empty());
        }
    }

    #[test]
    fn constant_cells_are_active_only_at_their_value() {
        // Zero samples fit to exactly zero coefficients (a constant 0.5 fits
        // to values within rounding of 0.5, some of them above it everywhere).
        let spline = volume([20, 3, 3], &[0.0]);
        let index = IsoIndex::new(&spline, &NoProgress);
        let cells = index.active_cells(&spline, 0.0, ActiveSearch::Exact).unwrap();
        assert_eq!(cells.len(), 180);
        assert!(cells.keys().contains(&morton_encode([19, 2, 2])));
        for off in [1e-7, -1e-7] {
            assert!(
                index
                    .active_cells(&spline, off, ActiveSearch::Exact)
                    .unwrap()
                    .is_empty()
            );
        }
    }

    #[test]
    fn another_spline_is_refused() {
        let a = volume([4, 4, 4], &[0.1, -0.2]);
        let b = volume([5, 4, 4], &[0.1, -0.2]);
        let index = IsoIndex::new(&a, &NoProgress);
        let err = index.active_cells(&b, 0.0, ActiveSearch::Exact).unwrap_err();
        assert!(err.to_string().contains("not the indexed grid"), "{err}");
    }

    #[test]
    fn the_index_holds_one_range_per_stored_brick() {
        let values: Vec<f64> = (0..997).map(|n| ((n * 7919) % 1000) as f64 / 500.0 - 1.0).collect();
        let spline = volume([40, 40, 40], &values);
        let index = IsoIndex::new(&spline, &NoProgress);
        // 42 coefficients a side: 6 bricks.
        assert_eq!(index.brick_count(), 6 * 6 * 6);
        assert_eq!(index.bytes(), 216 * 20);
        assert_eq!(index.value_range(), spline.coefficients().stored_range());
        let all = index.select_bricks(0.0);
        assert!(!all.is_empty() && all.len() <= 216);
    }
}
