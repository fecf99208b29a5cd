//! The active cells of any isovalue, found in time proportional to their
//! number: every cell's range of Bernstein control values in an interval tree
//! (after Hadwiger et al. 2005, who kept each block's minimum and maximum).
//!
//! The trade: the index keeps 24 bytes per cell whose 27 coefficients are
//! stored (its Morton key and its range twice, once sorted by minimum and once
//! by maximum), on the host, for the whole value range; the device holds only
//! the cells active at the chosen isovalue. Cells on which f is constant are
//! kept too, so that the answer is exact for every isovalue.

use rayon::prelude::*;

use crate::active::{Sampler, block_cells, gather_block, gather_cell};
use crate::{ActiveCells, ActiveSearch, BernsteinCell, FieldError, Grid, Progress, Spline, morton_encode};

/// Intervals at most this many are kept in a leaf and tested one by one.
const LEAF: usize = 16;

/// Subtrees of more intervals than this are built in parallel.
const PARALLEL: usize = 1 << 15;

/// No child.
const NONE: u32 = u32::MAX;

/// One cell's range while the tree is built.
#[derive(Debug, Clone, Copy)]
struct Interval {
    lo: f32,
    hi: f32,
    cell: u32,
}

impl Interval {
    fn middle(&self) -> f64 {
        (f64::from(self.lo) + f64::from(self.hi)) * 0.5
    }

    fn contains(&self, c: f64) -> bool {
        f64::from(self.lo) <= c && c <= f64::from(self.hi)
    }
}

/// A node of the interval tree: the intervals that contain `center` (or, in a
/// leaf, all of its intervals) at `start..start + len` of both sorted arrays;
/// the left subtree holds the intervals below `center`, the right those above.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Node {
    center: f64,
    start: u32,
    len: u32,
    left: u32,
    right: u32,
    leaf: bool,
}

/// The value ranges of a spline's cells, for [`IsoIndex::active_cells`].
#[derive(Debug, Clone)]
pub struct IsoIndex {
    grid: Grid,
    extent: [u32; 3],
    /// Morton key per indexed cell, ascending.
    keys: Vec<u64>,
    nodes: Vec<Node>,
    /// (minimum, cell) in each node's span, minimum ascending.
    by_lo: Vec<(f32, u32)>,
    /// (maximum, cell) in each node's span, maximum descending.
    by_hi: Vec<(f32, u32)>,
}

impl IsoIndex {
    /// Indexes every cell of `spline` whose 27 coefficients are stored.
    pub fn new(spline: &Spline, progress: &dyn Progress) -> Self {
        let mut bricks = spline.coefficients().brick_coords().to_vec();
        bricks.sort_unstable_by_key(|&c| morton_encode(c));
        progress.start("isovalue index: cell ranges", bricks.len() as u64);
        let dims = spline.grid().dims;
        let chunks: Vec<Vec<(u64, (f32, f32))>> = bricks
            .par_iter()
            .map(|&b| {
                if progress.cancelled() {
                    return Vec::new();
                }
                let block = gather_block(spline, b);
                let ranges = block_cells(dims, b)
                    .filter_map(|(cell, local)| {
                        let c = gather_cell(&block, local)?;
                        Some((morton_encode(cell), BernsteinCell::from_bspline(&c).range()))
                    })
                    .collect();
                progress.advance(1);
                ranges
            })
            .collect();
        progress.finish();
        let (keys, mut intervals): (Vec<u64>, Vec<Interval>) = chunks
            .into_iter()
            .flatten()
            .enumerate()
            .map(|(n, (key, (lo, hi)))| (key, Interval { lo, hi, cell: n as u32 }))
            .unzip();
        let nodes = build(&mut intervals, 0);
        let by_lo = intervals.iter().map(|i| (i.lo, i.cell)).collect();
        let mut by_hi: Vec<(f32, u32)> = intervals.iter().map(|i| (i.hi, i.cell)).collect();
        for node in nodes.iter().filter(|n| !n.leaf) {
            let span = &mut by_hi[node.start as usize..(node.start + node.len) as usize];
            span.par_sort_unstable_by(|a, b| b.0.total_cmp(&a.0));
        }
        Self {
            grid: *spline.grid(),
            extent: spline.coefficients().extent(),
            keys,
            nodes,
            by_lo,
            by_hi,
        }
    }

    /// The number of indexed cells.
    pub fn len(&self) -> usize {
        self.keys.len()
    }

    /// Whether no cell is indexed.
    pub fn is_empty(&self) -> bool {
        self.keys.is_empty()
    }

    /// Host bytes of the index.
    pub fn bytes(&self) -> u64 {
        (self.keys.len() * size_of::<u64>()
            + (self.by_lo.len() + self.by_hi.len()) * size_of::<(f32, u32)>()
            + self.nodes.len() * size_of::<Node>()) as u64
    }

    /// The Morton keys of the cells whose range of control values contains
    /// `iso`, ascending; none for NaN. Visits one path of the tree and, on
    /// it, only the intervals it returns (plus at most one leaf).
    pub fn select(&self, iso: f64) -> Vec<u64> {
        let mut cells = Vec::new();
        let mut at = if self.nodes.is_empty() || iso.is_nan() { NONE } else { 0 };
        while at != NONE {
            let node = self.nodes[at as usize];
            let span = node.start as usize..(node.start + node.len) as usize;
            if node.leaf {
                let lows = &self.by_lo[span.clone()];
                let highs = &self.by_hi[span];
                cells.extend(
                    lows.iter()
                        .zip(highs)
                        .filter(|(l, h)| f64::from(l.0) <= iso && iso <= f64::from(h.0))
                        .map(|(l, _)| l.1),
                );
                break;
            }
            if iso < node.center {
                let from = &self.by_lo[span];
                cells.extend(from.iter().take_while(|(lo, _)| f64::from(*lo) <= iso).map(|e| e.1));
                at = node.left;
            } else if iso > node.center {
                let from = &self.by_hi[span];
                cells.extend(from.iter().take_while(|(hi, _)| f64::from(*hi) >= iso).map(|e| e.1));
                at = node.right;
            } else {
                cells.extend(self.by_lo[span].iter().map(|e| e.1));
                break;
            }
        }
        cells.par_sort_unstable();
        cells.into_iter().map(|n| self.keys[n as usize]).collect()
    }

    /// The active cells of the level set f = `iso` of `spline` (the spline this
    /// index was made from), as [`Spline::active_cells`] finds them on
    /// `spline.level_set(iso)`, up to the rounding of the shift: each cell's
    /// control values are those of `spline` minus `iso`, rounded to f32 once.
    /// Only the selected cells are read.
    pub fn active_cells(&self, spline: &Spline, iso: f64, search: ActiveSearch) -> Result<ActiveCells, FieldError> {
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
        let sampler = match search {
            ActiveSearch::Exact => None,
            ActiveSearch::Sampled { samples } => Some(Sampler::new(samples)),
        };
        let keys = self.select(iso);
        // Morton keys group the cells of one brick together (its low 9 bits).
        let bricks: Vec<&[u64]> = keys.chunk_by(|a, b| a >> 9 == b >> 9).collect();
        let dims = self.grid.dims;
        let chunks = bricks
            .par_iter()
            .map(|same_brick| {
                let brick = crate::morton_decode(same_brick[0]).map(|v| v / crate::BRICK_EDGE_COEFFICIENTS as u32);
                let block = gather_block(spline, brick);
                let mut wanted = same_brick.iter().peekable();
                let mut found = Vec::with_capacity(same_brick.len());
                for (cell, local) in block_cells(dims, brick) {
                    let key = morton_encode(cell);
                    if wanted.next_if_eq(&&key).is_none() {
                        continue;
                    }
                    let Some(c) = gather_cell(&block, local) else {
                        continue;
                    };
                    let shifted = BernsteinCell(BernsteinCell::from_bspline(&c).0.map(|v| (f64::from(v) - iso) as f32));
                    if sampler.as_ref().is_none_or(|s| s.sign_change(&shifted)) {
                        found.push((key, shifted));
                    }
                }
                found
            })
            .collect();
        Ok(ActiveCells::from_chunks(self.grid, chunks))
    }
}

/// Builds the tree over `intervals` (reordered so that each node's span is
/// contiguous, spans at `offset` onwards), root first.
fn build(intervals: &mut [Interval], offset: u32) -> Vec<Node> {
    if intervals.is_empty() {
        return Vec::new();
    }
    if intervals.len() <= LEAF {
        intervals.sort_unstable_by(|a, b| a.lo.total_cmp(&b.lo));
        return vec![Node {
            center: 0.0,
            start: offset,
            len: intervals.len() as u32,
            left: NONE,
            right: NONE,
            leaf: true,
        }];
    }
    let m = intervals.len() / 2;
    intervals.select_nth_unstable_by(m, |a, b| a.middle().total_cmp(&b.middle()));
    let center = intervals[m].middle();
    // [below center | containing it | above it]; the median's own interval
    // contains its middle, so the middle part is never empty.
    let below = partition(intervals, |i| f64::from(i.hi) < center);
    let here = below + partition(&mut intervals[below..], |i| i.contains(center) || i.middle().is_nan());
    let (left, rest) = intervals.split_at_mut(below);
    let (middle, right) = rest.split_at_mut(here - below);
    middle.par_sort_unstable_by(|a, b| a.lo.total_cmp(&b.lo));
    let right_offset = offset + here as u32;
    let (left, right) = if left.len() + right.len() > PARALLEL {
        rayon::join(|| build(left, offset), || build(right, right_offset))
    } else {
        (build(left, offset), build(right, right_offset))
    };
    let mut nodes = Vec::with_capacity(1 + left.len() + right.len());
    nodes.push(Node {
        center,
        start: offset + below as u32,
        len: (here - below) as u32,
        left: if left.is_empty() { NONE } else { 1 },
        right: if right.is_empty() { NONE } else { 1 + left.len() as u32 },
        leaf: false,
    });
    let moved = |sub: Vec<Node>, by: u32| {
        sub.into_iter().map(move |n| Node {
            left: if n.left == NONE { NONE } else { n.left + by },
            right: if n.right == NONE { NONE } else { n.right + by },
            ..n
        })
    };
    let left_len = left.len() as u32;
    nodes.extend(moved(left, 1));
    nodes.extend(moved(right, 1 + left_len));
    nodes
}

/// Moves the intervals for which `first` holds to the front; their count.
fn partition(intervals: &mut [Interval], first: impl Fn(&Interval) -> bool) -> usize {
    let mut n = 0;
    for i in 0..intervals.len() {
        if first(&intervals[i]) {
            intervals.swap(n, i);
            n += 1;
        }
    }
    n
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{NoProgress, Scene, Volume, fit_scene, fit_volume};
    use glam::DVec3;
    use proptest::prelude::*;

    fn volume(n: [u32; 3], values: &[f64]) -> Spline {
        let count = (n[0] * n[1] * n[2]) as usize;
        let data: Vec<f32> = (0..count).map(|i| values[i % values.len()] as f32).collect();
        let grid = Grid::new(n, DVec3::ZERO, DVec3::from_array(n.map(f64::from))).unwrap();
        fit_volume(&Volume { dims: n, data }, grid).unwrap()
    }

    /// The cells whose control values straddle `iso`, by visiting every cell.
    fn straddling(spline: &Spline, iso: f64) -> Vec<u64> {
        let d = spline.grid().dims;
        let mut keys = Vec::new();
        for i in 0..d[0] {
            for j in 0..d[1] {
                for k in 0..d[2] {
                    if let Some(cell) = spline.cell_bernstein([i, j, k]) {
                        let (lo, hi) = cell.range();
                        if f64::from(lo) <= iso && iso <= f64::from(hi) {
                            keys.push(morton_encode([i, j, k]));
                        }
                    }
                }
            }
        }
        keys.sort_unstable();
        keys
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(24))]
        #[test]
        fn the_selected_cells_are_those_whose_control_values_straddle_c(
            values in prop::collection::vec(-1.0f64..1.0, 5..60),
            dims in prop::array::uniform3(1u32..12),
            c in -1.2f64..1.2,
        ) {
            let spline = volume(dims, &values);
            let index = IsoIndex::new(&spline, &NoProgress);
            prop_assert_eq!(index.len() as u64, spline.grid().cell_count());
            prop_assert_eq!(index.select(c), straddling(&spline, c));
            // A control value itself, where the comparison is tight.
            let at = f64::from(spline.cell_bernstein([0, 0, 0]).unwrap().0[13]);
            prop_assert_eq!(index.select(at), straddling(&spline, at));
        }

        #[test]
        fn the_active_cells_match_the_search_on_the_shifted_field(
            values in prop::collection::vec(-1.0f64..1.0, 5..60),
            c in -0.9f64..0.9,
        ) {
            let spline = volume([7, 9, 8], &values);
            let index = IsoIndex::new(&spline, &NoProgress);
            let level = spline.level_set(c);
            for search in [ActiveSearch::Exact, ActiveSearch::Sampled { samples: 4 }] {
                let fast = index.active_cells(&spline, c, search).unwrap();
                let slow = level.active_cells(search, &NoProgress);
                // The same cells but where the shift's rounding decides; values within it.
                let differ = fast.keys().iter().filter(|k| slow.keys().binary_search(k).is_err()).count()
                    + slow.keys().iter().filter(|k| fast.keys().binary_search(k).is_err()).count();
                prop_assert!(differ <= 2, "{} cells differ", differ);
                for (n, key) in fast.keys().iter().enumerate() {
                    if let Ok(m) = slow.keys().binary_search(key) {
                        for (a, b) in fast.cells()[n].0.iter().zip(slow.cells()[m].0) {
                            prop_assert!((a - b).abs() <= 4e-7 * (1.0 + b.abs()), "{} vs {}", a, b);
                        }
                    }
                }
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
            }
            // The band-limited field: its other levels exist near the surface only.
            let c = 0.02;
            assert_eq!(index.select(c), straddling(&spline, c), "{scene:?} at {c}");
        }
    }

    #[test]
    fn outside_the_values_nothing_is_selected() {
        let spline = volume([5, 4, 6], &[0.1, 0.5, -0.3, 0.25]);
        let index = IsoIndex::new(&spline, &NoProgress);
        for c in [10.0, -10.0, f64::NAN, f64::INFINITY] {
            assert!(index.select(c).is_empty(), "{c}");
            assert!(index.active_cells(&spline, c, ActiveSearch::Exact).unwrap().is_empty());
        }
    }

    #[test]
    fn constant_cells_are_selected_only_at_their_value() {
        let spline = volume([20, 3, 3], &[0.5]);
        let index = IsoIndex::new(&spline, &NoProgress);
        assert_eq!(index.select(0.5).len(), 180);
        assert!(index.select(0.5000001).is_empty());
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
    fn the_tree_is_shallow_and_holds_every_cell_once() {
        let values: Vec<f64> = (0..997).map(|n| ((n * 7919) % 1000) as f64 / 500.0 - 1.0).collect();
        let spline = volume([40, 40, 40], &values);
        let index = IsoIndex::new(&spline, &NoProgress);
        let mut cells: Vec<u32> = index.by_lo.iter().map(|e| e.1).collect();
        cells.sort_unstable();
        assert!(cells.iter().enumerate().all(|(n, &c)| n as u32 == c));
        let depth = depth(&index.nodes, 0);
        assert!(
            depth <= 2 * (64_000f64 / LEAF as f64).log2().ceil() as usize,
            "depth {depth}"
        );
    }

    fn depth(nodes: &[Node], at: u32) -> usize {
        if at == NONE {
            return 0;
        }
        let n = nodes[at as usize];
        1 + depth(nodes, n.left).max(depth(nodes, n.right))
    }
}
