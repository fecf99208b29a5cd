//! Volumes from other programs' files (NIfTI, NRRD, OpenVDB): their samples
//! as the file stores them, where the file puts its voxels, and what it says
//! about itself; and the step that puts such samples on a [`Grid`].

use glam::DVec3;
use rayon::prelude::*;

use crate::{FieldError, Grid, PaddedVolume};

/// Where a file puts its voxels: voxel (i, j, k)'s centre is at
/// `origin + i * axes[0] + j * axes[1] + k * axes[2]` in the file's world
/// coordinates (millimetres for NIfTI, the file's `space` for NRRD, world units
/// for OpenVDB). Each axis vector's length is the voxel spacing along it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VoxelFrame {
    /// The centre of voxel (0, 0, 0).
    pub origin: DVec3,
    /// The step from one voxel to the next along each index axis.
    pub axes: [DVec3; 3],
}

impl VoxelFrame {
    /// Unit spacing, voxel (0, 0, 0) at the origin.
    pub const IDENTITY: Self = Self {
        origin: DVec3::ZERO,
        axes: [DVec3::X, DVec3::Y, DVec3::Z],
    };

    /// The spacing along each index axis (the axis vectors' lengths).
    pub fn spacing(&self) -> [f64; 3] {
        self.axes.map(DVec3::length)
    }
}

/// What the samples of a volume file are.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VolumeKind {
    /// A signed distance (an OpenVDB level set): the surface is its zero
    /// level. The reader has already made it positive inside.
    SignedDistance,
    /// Intensities or densities (a CT or MRI scan, a phantom, a fog volume):
    /// the surface is a level the user picks, by default [`default_level`].
    ///
    /// [`default_level`]: crate::io::default_level
    Intensity,
}

/// What a volume file says about itself: reported by `cellmarch info`.
#[derive(Debug, Clone, PartialEq)]
pub struct VolumeMetadata {
    /// The format, e.g. "NIfTI-1", "NRRD", "OpenVDB".
    pub format: &'static str,
    /// The stored sample type as the format names it, e.g. "uint8", "short",
    /// "half float".
    pub datatype: String,
    /// Voxels along the file's three index axes.
    pub dims: [u32; 3],
    /// Where the voxels are.
    pub frame: VoxelFrame,
    /// The smallest and largest sample value as read (after the file's own
    /// scaling, before any sign flip).
    pub value_range: [f64; 2],
    /// Signed distance or intensity.
    pub kind: VolumeKind,
    /// Format-specific facts, as (name, value) pairs in the file's order (e.g.
    /// `scl_slope`, `space`, the grid's name and class).
    pub details: Vec<(String, String)>,
}

/// Samples as NIfTI and NRRD store them: index axis 0 varies fastest
/// (`values[i + nx * (j + ny * k)]` is voxel (i, j, k)), already scaled.
#[derive(Debug, Clone, PartialEq)]
pub struct FileSamples {
    /// Voxels along the index axes.
    pub dims: [u32; 3],
    /// The values, finite.
    pub values: Vec<f32>,
}

/// A dense volume file as read: its samples and what it says.
#[derive(Debug, Clone, PartialEq)]
pub struct DenseVolumeFile {
    /// The samples in the file's order.
    pub samples: FileSamples,
    /// The file's metadata.
    pub metadata: VolumeMetadata,
}

/// Samples on a grid, ready for [`crate::fit_volume_in_place`].
#[derive(Debug, Clone, PartialEq)]
pub struct PlacedVolume {
    /// The samples in the grid's (C) order.
    pub volume: PaddedVolume,
    /// The grid whose cell centres are the voxel centres.
    pub grid: Grid,
    /// Where the file's frame could not be kept as it is, what was done
    /// instead (a rotation drawn in the volume's own frame).
    pub note: Option<String>,
}

/// Cosine tolerance within which an index axis counts as lying along a world axis.
const AXIS_ALIGNED_TOLERANCE: f64 = 1e-6;

/// Puts a file's samples on a grid whose cell centres are the voxel centres.
///
/// Where each index axis lies along a world axis (any order, either sign: the
/// usual case, e.g. a radiological x flip or an LPS file), the samples are
/// reordered into world-axis order and the grid's bounds are the file's in its
/// own units: `min` half a voxel below the lowest voxel centre. Where the frame
/// rotates (an oblique scan), the volume is drawn in its own frame instead,
/// index axes as x, y, z with the file's spacing and origin, and `note` says
/// so and by how many degrees the frame turns: nothing is resampled.
pub fn place_samples(samples: FileSamples, frame: &VoxelFrame) -> Result<PlacedVolume, FieldError> {
    let dims = samples.dims;
    let expected: u64 = dims.iter().map(|&d| u64::from(d)).product();
    if expected == 0 || expected != samples.values.len() as u64 {
        return Err(FieldError::bad_parameter(
            "volume",
            format!("shape {dims:?} needs {expected} samples, got {}", samples.values.len()),
        ));
    }
    let spacing = frame.spacing();
    if spacing.iter().any(|s| !(s.is_finite() && *s > 0.0)) || !frame.origin.is_finite() {
        return Err(FieldError::bad_parameter(
            "voxel frame",
            format!(
                "axes {:?} and origin {}; expected finite axes of positive length",
                frame.axes, frame.origin
            ),
        ));
    }
    let [a, b, c] = frame.axes;
    if a.dot(b.cross(c)).abs() < 1e-9 * spacing.iter().product::<f64>() {
        return Err(FieldError::bad_parameter(
            "voxel frame",
            format!(
                "axes {:?} lie in one plane; expected three independent axes",
                frame.axes
            ),
        ));
    }
    let (order, note) = match world_axes(frame) {
        Some(order) => (order, None),
        None => (
            AxisOrder::identity(),
            Some(format!(
                "the file's voxel axes are turned {:.2} degrees from the world axes; drawn in the volume's own \
                 frame (voxel axes as x, y, z, with the file's spacing and origin), not resampled",
                rotation_degrees(frame)
            )),
        ),
    };
    let grid_dims = order.source_axis.map(|a| dims[a]);
    let mut min = DVec3::ZERO;
    let mut h = DVec3::ZERO;
    for w in 0..3 {
        let a = order.source_axis[w];
        h[w] = spacing[a];
        let along = if note.is_some() {
            frame.origin.dot(frame.axes[a] / spacing[a])
        } else {
            frame.origin[w]
        };
        let length = (f64::from(dims[a]) - 1.0) * spacing[a];
        let lowest = if order.flipped[w] { along - length } else { along };
        min[w] = lowest - 0.5 * h[w];
    }
    let max = min + h * DVec3::new(grid_dims[0].into(), grid_dims[1].into(), grid_dims[2].into());
    let grid = Grid::new(grid_dims, min, max)?;
    let volume = reorder(&samples, &order, grid_dims)?;
    Ok(PlacedVolume { volume, grid, note })
}

/// Which index axis feeds each world axis, and whether it runs backwards.
#[derive(Debug, Clone, Copy, PartialEq)]
struct AxisOrder {
    source_axis: [usize; 3],
    flipped: [bool; 3],
}

impl AxisOrder {
    fn identity() -> Self {
        Self {
            source_axis: [0, 1, 2],
            flipped: [false; 3],
        }
    }
}

/// The world axis of each index axis, where each lies along one (a signed
/// permutation), else `None`.
fn world_axes(frame: &VoxelFrame) -> Option<AxisOrder> {
    let mut order = AxisOrder::identity();
    let mut taken = [false; 3];
    for (a, axis) in frame.axes.iter().enumerate() {
        let unit = *axis / axis.length();
        let w = (0..3).max_by(|&p, &q| unit[p].abs().total_cmp(&unit[q].abs()))?;
        if taken[w] || unit[w].abs() < 1.0 - AXIS_ALIGNED_TOLERANCE {
            return None;
        }
        taken[w] = true;
        order.source_axis[w] = a;
        order.flipped[w] = unit[w] < 0.0;
    }
    Some(order)
}

/// The largest angle, in degrees, between an index axis and the world axis nearest it.
fn rotation_degrees(frame: &VoxelFrame) -> f64 {
    frame
        .axes
        .iter()
        .map(|axis| {
            (axis.abs().max_element() / axis.length())
                .clamp(-1.0, 1.0)
                .acos()
                .to_degrees()
        })
        .fold(0.0, f64::max)
}

/// Rows along x and along y that [`reorder`] fills together.
const TILE: usize = 16;

/// The samples in the grid's C order: grid (x, y, z) = index `source_axis`, reversed where flipped.
fn reorder(samples: &FileSamples, order: &AxisOrder, grid_dims: [u32; 3]) -> Result<PaddedVolume, FieldError> {
    let dims = samples.dims.map(|d| d as usize);
    let stride = [1, dims[0], dims[0] * dims[1]];
    let mut volume = PaddedVolume::zeroed(grid_dims)?;
    let [gx, gy, gz] = grid_dims.map(|d| d as usize);
    let start_and_step = |w: usize, n: usize| -> (isize, isize) {
        let s = stride[order.source_axis[w]] as isize;
        if order.flipped[w] {
            ((n as isize - 1) * s, -s)
        } else {
            (0, s)
        }
    };
    let (x0, dx) = start_and_step(0, gx);
    let (y0, dy) = start_and_step(1, gy);
    let (z0, dz) = start_and_step(2, gz);
    let values = &samples.values;
    // Tiles of TILE x TILE rows (x, y) filled together along z: whichever
    // grid axis the file's fastest axis feeds, the reads run along it in
    // whole cache lines, and the tile's rows stay in cache as they fill.
    volume
        .par_plane_runs_mut(TILE)
        .enumerate()
        .for_each(|(run, mut planes)| {
            let first_x = run * TILE;
            for first_y in (0..gy).step_by(TILE) {
                let ys = first_y..(first_y + TILE).min(gy);
                let mut rows: Vec<(isize, &mut [f32])> = Vec::with_capacity(TILE * TILE);
                for (p, plane) in planes.iter_mut().enumerate() {
                    let x = first_x + p;
                    for (y, row) in plane.rows_mut(ys.clone()) {
                        rows.push((x0 + dx * x as isize + y0 + dy * y as isize + z0, row));
                    }
                }
                for z in 0..gz {
                    let step = dz * z as isize;
                    for (base, row) in rows.iter_mut() {
                        row[z] = values[(*base + step) as usize];
                    }
                }
            }
        });
    Ok(volume)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn samples(dims: [u32; 3]) -> FileSamples {
        let n = dims.iter().product::<u32>() as usize;
        FileSamples {
            dims,
            values: (0..n).map(|v| v as f32).collect(),
        }
    }

    /// The file index of grid cell `cell`, by brute force over the frame.
    fn voxel_at(frame: &VoxelFrame, dims: [u32; 3], grid: &Grid, cell: [u32; 3]) -> usize {
        let centre = grid.cell_centre(cell.map(i64::from));
        let mut best = (f64::INFINITY, 0);
        for k in 0..dims[2] {
            for j in 0..dims[1] {
                for i in 0..dims[0] {
                    let p = frame.origin
                        + frame.axes[0] * f64::from(i)
                        + frame.axes[1] * f64::from(j)
                        + frame.axes[2] * f64::from(k);
                    let d = (p - centre).length();
                    if d < best.0 {
                        best = (d, (i + dims[0] * (j + dims[1] * k)) as usize);
                    }
                }
            }
        }
        assert!(best.0 < 1e-9, "no voxel centre at {centre}");
        best.1
    }

    #[test]
    fn signed_permutations_put_every_voxel_at_its_centre() {
        let dims = [3, 4, 5];
        let frames = [
            VoxelFrame::IDENTITY,
            VoxelFrame {
                origin: DVec3::new(-78.0, -91.0, -91.0),
                axes: [DVec3::X * 2.75, DVec3::Y * 2.75, DVec3::Z * 2.75],
            },
            VoxelFrame {
                origin: DVec3::new(10.0, 0.5, -3.0),
                axes: [DVec3::NEG_X * 0.5, DVec3::Z * 2.0, DVec3::NEG_Y * 1.5],
            },
            VoxelFrame {
                origin: DVec3::ZERO,
                axes: [DVec3::Y, DVec3::Z * 3.0, DVec3::X * 0.25],
            },
        ];
        for frame in frames {
            let placed = place_samples(samples(dims), &frame).unwrap();
            assert!(placed.note.is_none());
            let g = placed.grid;
            for x in 0..g.dims[0] {
                for y in 0..g.dims[1] {
                    for z in 0..g.dims[2] {
                        let want = voxel_at(&frame, dims, &g, [x, y, z]) as f32;
                        assert_eq!(placed.volume.get(x, y, z), want, "{frame:?} at {x},{y},{z}");
                    }
                }
            }
        }
    }

    #[test]
    fn every_signed_permutation_of_volumes_larger_than_a_tile_places_each_voxel() {
        // Sizes that are not whole tiles, so that partial tiles and several
        // runs of planes are filled, along every axis in either direction.
        let dims = [11, 9, 19];
        let units = [DVec3::X, DVec3::Y, DVec3::Z];
        for perm in [[0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]] {
            for signs in 0..8 {
                let axes: [DVec3; 3] = std::array::from_fn(|a| {
                    let sign = if signs >> a & 1 == 1 { -1.0 } else { 1.0 };
                    units[perm[a]] * sign * (1.0 + a as f64 * 0.5)
                });
                let frame = VoxelFrame {
                    origin: DVec3::new(3.0, -2.0, 7.5),
                    axes,
                };
                let placed = place_samples(samples(dims), &frame).unwrap();
                let g = placed.grid;
                for k in 0..dims[2] {
                    for j in 0..dims[1] {
                        for i in 0..dims[0] {
                            let centre =
                                frame.origin + axes[0] * f64::from(i) + axes[1] * f64::from(j) + axes[2] * f64::from(k);
                            let cell = ((centre - g.min) / g.h - 0.5).round();
                            let value = placed.volume.get(cell.x as u32, cell.y as u32, cell.z as u32);
                            let want = (i + dims[0] * (j + dims[1] * k)) as f32;
                            assert_eq!(value, want, "{perm:?} signs {signs} voxel {i},{j},{k}");
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn the_bounds_are_half_a_voxel_beyond_the_outer_centres() {
        let frame = VoxelFrame {
            origin: DVec3::new(-78.0, -91.0, -91.0),
            axes: [DVec3::X * 2.75, DVec3::Y * 2.75, DVec3::Z * 2.75],
        };
        let g = place_samples(samples([57, 67, 56]), &frame).unwrap().grid;
        let want_min = DVec3::new(-79.375, -92.375, -92.375);
        let want_max = DVec3::new(-78.0 + 56.5 * 2.75, -91.0 + 66.5 * 2.75, -91.0 + 55.5 * 2.75);
        assert!((g.min - want_min).abs().max_element() < 1e-9, "{}", g.min);
        assert!((g.max() - want_max).abs().max_element() < 1e-9, "{}", g.max());
    }

    #[test]
    fn a_rotated_frame_is_drawn_in_its_own_frame_and_says_so() {
        let (s, c) = 30f64.to_radians().sin_cos();
        let frame = VoxelFrame {
            origin: DVec3::new(1.0, 2.0, 3.0),
            axes: [DVec3::new(c, s, 0.0) * 2.0, DVec3::new(-s, c, 0.0) * 2.0, DVec3::Z],
        };
        let placed = place_samples(samples([2, 3, 4]), &frame).unwrap();
        let note = placed.note.expect("a note for the rotation");
        assert!(note.contains("30.00 degrees"), "{note}");
        assert_eq!(placed.grid.dims, [2, 3, 4]);
        assert!((placed.grid.h - DVec3::new(2.0, 2.0, 1.0)).abs().max_element() < 1e-12);
        assert_eq!(placed.volume.get(1, 2, 3), (1 + 2 * 2 + 3 * 6) as f32);
    }

    #[test]
    fn refuses_degenerate_frames_and_wrong_sample_counts() {
        let flat = VoxelFrame {
            axes: [DVec3::X, DVec3::ZERO, DVec3::Z],
            ..VoxelFrame::IDENTITY
        };
        assert!(place_samples(samples([2, 2, 2]), &flat).is_err());
        let mut short = samples([2, 2, 2]);
        short.values.pop();
        assert!(place_samples(short, &VoxelFrame::IDENTITY).is_err());
    }
}

/// How many of `values` fall in each of `bins` bins of equal width over
/// `range` (values outside it in the end bins), counted in parallel.
pub fn bin_counts(values: impl ParallelIterator<Item = f32>, range: [f64; 2], bins: usize) -> Vec<u64> {
    let [lo, hi] = range;
    let bins = bins.max(1);
    let per_unit = bins as f64 / (hi - lo).max(f64::MIN_POSITIVE);
    values
        .fold(
            // A Vec, not an array: the accumulator moves with every value.
            || vec![0u64; bins],
            |mut counts, v| {
                let bin = ((f64::from(v) - lo) * per_unit).clamp(0.0, (bins - 1) as f64) as usize;
                counts[bin] += 1;
                counts
            },
        )
        .reduce(
            || vec![0u64; bins],
            |mut a, b| {
                a.iter_mut().zip(b).for_each(|(a, b)| *a += b);
                a
            },
        )
}

/// Bins of the histogram that [`default_level`] splits.
pub const LEVEL_HISTOGRAM_BINS: usize = 256;

/// The level that best splits intensity samples into two classes: Otsu's
/// threshold (the largest variance between the classes) over a histogram of
/// [`LEVEL_HISTOGRAM_BINS`] bins across `range`; where several splits tie (a
/// binary phantom) the middle of them. The middle of `range` when every sample
/// is equal. The histogram is counted in parallel.
pub fn default_level(values: impl ParallelIterator<Item = f32>, range: [f64; 2]) -> f64 {
    let [lo, hi] = range;
    let width = hi - lo;
    if !(width > 0.0 && width.is_finite()) {
        return 0.5 * (lo + hi);
    }
    let scale = LEVEL_HISTOGRAM_BINS as f64 / width;
    let counts = bin_counts(values, range, LEVEL_HISTOGRAM_BINS);
    let total: f64 = counts.iter().map(|&c| c as f64).sum();
    let weighted: f64 = counts.iter().enumerate().map(|(b, &c)| b as f64 * c as f64).sum();
    let (mut below, mut below_weighted) = (0.0, 0.0);
    let mut variances = [0.0f64; LEVEL_HISTOGRAM_BINS - 1];
    for (split, variance) in variances.iter_mut().enumerate() {
        below += counts[split] as f64;
        below_weighted += split as f64 * counts[split] as f64;
        let above = total - below;
        if below > 0.0 && above > 0.0 {
            let difference = below_weighted / below - (weighted - below_weighted) / above;
            *variance = below * above * difference * difference;
        }
    }
    let best = variances.iter().copied().fold(0.0, f64::max);
    if best <= 0.0 {
        return 0.5 * (lo + hi);
    }
    let tied = |v: f64| v >= best * (1.0 - 1e-12);
    let first = variances.iter().position(|&v| tied(v)).unwrap_or(0);
    let last = variances.iter().rposition(|&v| tied(v)).unwrap_or(first);
    // Split s puts bins 0..=s below: its level is bin s's upper edge.
    let edge = |s: usize| lo + (s + 1) as f64 / scale;
    0.5 * (edge(first) + edge(last))
}

#[cfg(test)]
mod level_tests {
    use super::*;

    #[test]
    fn a_binary_volume_splits_halfway() {
        let values = (0..1000).into_par_iter().map(|i| if i % 3 == 0 { 1.0 } else { 0.0 });
        assert!((default_level(values, [0.0, 1.0]) - 0.5).abs() < 1e-12);
    }

    #[test]
    fn two_clusters_split_between_them() {
        let values = (0..2000).into_par_iter().map(|i| {
            if i % 2 == 0 {
                10.0 + (i % 7) as f32
            } else {
                100.0 + (i % 11) as f32
            }
        });
        let level = default_level(values, [10.0, 110.0]);
        assert!(level > 16.0 && level < 100.0, "{level}");
    }

    #[test]
    fn a_constant_volume_gives_the_middle_of_its_range() {
        assert_eq!(default_level(rayon::iter::repeat_n(3.0, 10), [3.0, 3.0]), 3.0);
    }
}
