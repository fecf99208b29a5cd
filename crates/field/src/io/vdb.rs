//! OpenVDB files (`.vdb`) through the `vdb-rs` crate: float and double grids,
//! level sets (made positive inside) and fog volumes, read into a
//! [`BandVolume`] of their active voxels.
//!
//! `vdb-rs` panics on some malformed or unsupported input (an unknown
//! transform, an old file version); those panics are caught here, kept off the
//! terminal, and returned as errors naming the file.

use std::cell::Cell;
use std::io::Cursor;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use std::sync::Once;

use glam::DVec3;
use vdb_rs::{GridDescriptor, Map, MetadataValue, VdbLevel, VdbReader};

use crate::io::{VolumeKind, VolumeMetadata, VoxelFrame};
use crate::{BandVolume, FieldError, LEAF_EDGE_VOXELS, OffBand};

/// One grid of an OpenVDB file, as `cellmarch info` lists it.
#[derive(Debug, Clone, PartialEq)]
pub struct VdbGridSummary {
    /// The grid's name.
    pub name: String,
    /// Its class: "level set", "fog volume", "unknown", ...
    pub class: String,
    /// Its tree type, e.g. "Tree_float_5_4_3_HalfFloat".
    pub value_type: String,
    /// Its active voxels, where the file says.
    pub active_voxels: Option<i64>,
    /// Its index bounding box, where the file says.
    pub index_bounds: Option<([i32; 3], [i32; 3])>,
}

/// A grid of an OpenVDB file, read.
#[derive(Debug, Clone)]
pub struct VdbVolume {
    /// The active voxels (positive inside for a level set).
    pub band: BandVolume,
    /// Where voxel (i, j, k) is: the grid's transform.
    pub frame: VoxelFrame,
    /// What the file says about the grid.
    pub metadata: VolumeMetadata,
    /// Every grid in the file, in file order.
    pub grids: Vec<VdbGridSummary>,
}

/// The largest number of voxels an active tile may expand into.
const MAX_TILE_VOXELS: u64 = 1 << 24;

/// Lists the grids of an OpenVDB file, in file order.
pub fn read_vdb_grids(path: &Path) -> Result<Vec<VdbGridSummary>, FieldError> {
    let bytes = std::fs::read(path).map_err(|e| FieldError::io(path, e))?;
    let reader = open(&bytes, path)?;
    Ok(descriptors(&reader).iter().map(summary).collect())
}

/// Reads grid `grid` of an OpenVDB file (default: the first level set, else
/// the first float grid).
pub fn read_vdb(path: &Path, grid: Option<&str>) -> Result<VdbVolume, FieldError> {
    let bytes = std::fs::read(path).map_err(|e| FieldError::io(path, e))?;
    read_vdb_bytes(&bytes, path, grid)
}

/// [`read_vdb`] of a file's bytes; `path` only names the file in errors.
pub fn read_vdb_bytes(bytes: &[u8], path: &Path, grid: Option<&str>) -> Result<VdbVolume, FieldError> {
    let bad = |m: String| FieldError::bad_file(path, m);
    let mut reader = open(bytes, path)?;
    let descriptors = descriptors(&reader);
    let grids: Vec<VdbGridSummary> = descriptors.iter().map(summary).collect();
    let chosen = choose_grid(&grids, grid).map_err(bad)?;
    let name = chosen.name.clone();
    let (band, frame, datatype) = read_grid(&mut reader, chosen).map_err(bad)?;
    let (lo, hi) = band.value_range();
    let kind = if chosen.class == "level set" {
        VolumeKind::SignedDistance
    } else {
        VolumeKind::Intensity
    };
    let mut band = band;
    if kind == VolumeKind::SignedDistance {
        band.negate();
    }
    let details = vec![
        ("grid".to_string(), name),
        ("class".to_string(), chosen.class.clone()),
        ("tree".to_string(), chosen.value_type.clone()),
        ("active voxels".to_string(), band.voxel_count().to_string()),
        (
            "grids in the file".to_string(),
            grids.iter().map(|g| g.name.as_str()).collect::<Vec<_>>().join(", "),
        ),
    ];
    let bounds = band
        .index_bounds()
        .ok_or_else(|| bad(format!("grid '{}' has no active voxels", chosen.name)))?;
    let dims = [0, 1, 2].map(|d| (i64::from(bounds.1[d]) - i64::from(bounds.0[d]) + 1) as u32);
    let metadata = VolumeMetadata {
        format: "OpenVDB",
        datatype,
        dims,
        frame,
        value_range: [f64::from(lo), f64::from(hi)],
        kind,
        details,
    };
    Ok(VdbVolume {
        band,
        frame,
        metadata,
        grids,
    })
}

fn open<'a>(bytes: &'a [u8], path: &Path) -> Result<VdbReader<Cursor<&'a [u8]>>, FieldError> {
    quietly(|| VdbReader::new(Cursor::new(bytes)))
        .and_then(|r| r.map_err(|e| e.to_string()))
        .map_err(|m| FieldError::bad_file(path, format!("not a readable OpenVDB file ({m})")))
}

/// The grids' descriptors in file order.
fn descriptors<R: std::io::Read + std::io::Seek>(reader: &VdbReader<R>) -> Vec<GridDescriptor> {
    let mut all: Vec<GridDescriptor> = reader.grid_descriptors.values().cloned().collect();
    all.sort_by_key(|d| d.grid_pos);
    all
}

fn summary(d: &GridDescriptor) -> VdbGridSummary {
    let meta = &d.meta_data.0;
    let class = match meta.get("class") {
        Some(MetadataValue::String(s)) => s.clone(),
        _ => "unknown".to_string(),
    };
    let active_voxels = match meta.get("file_voxel_count") {
        Some(MetadataValue::I64(n)) => Some(*n),
        _ => None,
    };
    let index_bounds = match (meta.get("file_bbox_min"), meta.get("file_bbox_max")) {
        (Some(MetadataValue::Vec3i(lo)), Some(MetadataValue::Vec3i(hi))) => Some((lo.to_array(), hi.to_array())),
        _ => None,
    };
    VdbGridSummary {
        name: d.name.clone(),
        class,
        value_type: d.grid_type.clone(),
        active_voxels,
        index_bounds,
    }
}

/// Whether a tree type holds floats (`Tree_float_5_4_3`, possibly saved as half) or doubles.
fn scalar_type(value_type: &str) -> Option<&'static str> {
    if value_type.starts_with("Tree_float_5_4_3") {
        Some("float")
    } else if value_type.starts_with("Tree_double_5_4_3") {
        Some("double")
    } else {
        None
    }
}

/// The grid asked for, else the first level set, else the first scalar grid.
fn choose_grid<'a>(grids: &'a [VdbGridSummary], name: Option<&str>) -> Result<&'a VdbGridSummary, String> {
    let names = || {
        grids
            .iter()
            .map(|g| format!("'{}' ({})", g.name, g.value_type))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let chosen = match name {
        Some(name) => grids
            .iter()
            .find(|g| g.name == name)
            .ok_or_else(|| format!("--grid {name}: no such grid; the file holds {}", names()))?,
        None => grids
            .iter()
            .find(|g| g.class == "level set" && scalar_type(&g.value_type).is_some())
            .or_else(|| grids.iter().find(|g| scalar_type(&g.value_type).is_some()))
            .ok_or_else(|| format!("no float or double grid; the file holds {}", names()))?,
    };
    if scalar_type(&chosen.value_type).is_none() {
        return Err(format!(
            "grid '{}' is a {}; expected a float or double grid",
            chosen.name, chosen.value_type
        ));
    }
    Ok(chosen)
}

/// The grid's active voxels and tiles, its frame and the stored type's name.
fn read_grid<R: std::io::Read + std::io::Seek>(
    reader: &mut VdbReader<R>,
    chosen: &VdbGridSummary,
) -> Result<(BandVolume, VoxelFrame, String), String> {
    let half = chosen.value_type.ends_with("_HalfFloat");
    let stored = if half {
        "half float"
    } else {
        scalar_type(&chosen.value_type).unwrap_or("float")
    };
    let off_band = if chosen.class == "level set" {
        OffBand::SignedDistance { background: 0.0 }
    } else {
        OffBand::Constant(0.0)
    };
    let mut band = BandVolume::new(off_band);
    let transform = if stored == "double" {
        let grid = quietly(|| reader.read_grid::<f64>(&chosen.name))?.map_err(|e| e.to_string())?;
        collect(grid.iter().map(|(c, v, l)| (c.to_array(), v as f32, l)), &mut band)?;
        grid.transform
    } else {
        let grid = quietly(|| reader.read_grid::<f32>(&chosen.name))?.map_err(|e| e.to_string())?;
        collect(grid.iter().map(|(c, v, l)| (c.to_array(), v, l)), &mut band)?;
        grid.transform
    };
    if let OffBand::SignedDistance { .. } = off_band {
        // The file's background is not passed on by vdb-rs: the band's largest
        // magnitude stands for it (a level set's band ends where |f| reaches it).
        let (lo, hi) = band.value_range();
        let background = lo.abs().max(hi.abs());
        band.set_off_band(OffBand::SignedDistance { background });
    }
    Ok((band, frame_of(&transform)?, stored.to_string()))
}

/// Puts every active voxel and tile into `band`; tiles fill whole leaves.
fn collect(items: impl Iterator<Item = ([f32; 3], f32, VdbLevel)>, band: &mut BandVolume) -> Result<(), String> {
    let mut expanded = 0u64;
    let leaf = LEAF_EDGE_VOXELS;
    for (coord, value, level) in items {
        let origin = coord.map(|c| c as i32);
        let edge = level.scale() as i32;
        if edge == 1 {
            band.set(origin, value).map_err(|e| e.to_string())?;
            continue;
        }
        expanded += (edge as u64).pow(3);
        if expanded > MAX_TILE_VOXELS {
            return Err(format!(
                "active tiles hold more than {MAX_TILE_VOXELS} voxels; expected a narrow band"
            ));
        }
        for x in (0..edge).step_by(leaf as usize) {
            for y in (0..edge).step_by(leaf as usize) {
                for z in (0..edge).step_by(leaf as usize) {
                    band.fill_leaf([origin[0] + x, origin[1] + y, origin[2] + z], value)
                        .map_err(|e| e.to_string())?;
                }
            }
        }
    }
    Ok(())
}

/// Voxel centres from a scale (and translation) map; others are refused by
/// vdb-rs, naming the map.
fn frame_of(map: &Map) -> Result<VoxelFrame, String> {
    let (scale, translation) = match map {
        Map::UniformScaleMap { scale_values, .. } => (scale_values.to_array(), [0.0; 3]),
        Map::ScaleTranslateMap {
            scale_values,
            translation,
            ..
        } => (scale_values.to_array(), translation.to_array()),
    };
    let (scale, translation) = (DVec3::from_array(scale), DVec3::from_array(translation));
    if !(scale.is_finite() && scale.min_element() > 0.0 && translation.is_finite()) {
        return Err(format!(
            "a transform with scale {scale} and translation {translation}; expected a positive, finite scale"
        ));
    }
    Ok(VoxelFrame {
        origin: translation,
        axes: [DVec3::X * scale.x, DVec3::Y * scale.y, DVec3::Z * scale.z],
    })
}

thread_local! {
    static QUIET: Cell<bool> = const { Cell::new(false) };
}

/// Runs `f`, turning a panic into its message, printed by no panic hook.
fn quietly<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    static HOOK: Once = Once::new();
    HOOK.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !QUIET.with(Cell::get) {
                previous(info);
            }
        }));
    });
    QUIET.with(|q| q.set(true));
    let outcome = catch_unwind(AssertUnwindSafe(f));
    QUIET.with(|q| q.set(false));
    outcome.map_err(|payload| {
        let message = payload
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_else(|| "an unreadable structure".to_string());
        format!("vdb-rs could not read it: {message}")
    })
}
