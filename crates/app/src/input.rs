//! Turning an INPUT (a scene, a volume file, a `.cmf` field or a scan) into a spline.

use std::path::Path;

use anyhow::{Context, Result, bail};
use cellmarch_field::io::{VdbGridSummary, VolumeKind, VolumeMetadata};
use cellmarch_field::{
    FitReport, Grid, Progress, Scan, ScanFitOptions, Scene, Spline, SurfaceDistances, band_grid, fit_band, fit_scan,
    fit_scene, fit_volume_in_place, io, surface_distances,
};
use glam::DVec3;

use crate::cli::InputArgs;
use crate::progress::timed;
use rayon::prelude::*;

/// What fitting a scan did: the method, the solver, and how far the scan's
/// vertices lie from the fitted surface.
pub struct ScanSummary {
    /// The fit's own report.
    pub report: FitReport,
    /// Vertex distances from the surface, in cells.
    pub distances: SurfaceDistances,
}

/// A volume file's own description and the level drawn by default.
#[derive(Debug, Clone)]
pub struct VolumeSource {
    /// What the file says about itself.
    pub metadata: VolumeMetadata,
    /// The level drawn without `--iso`: 0 for a signed distance, Otsu's
    /// threshold for intensities (where `--iso` is given, that level: the
    /// threshold's pass over the samples is skipped).
    pub default_level: f64,
    /// Where the file's frame was not kept as it is, what was done.
    pub note: Option<String>,
    /// An OpenVDB file's grids.
    pub grids: Vec<VdbGridSummary>,
}

/// A spline at level 0 as fitted or loaded, and what its source said.
pub struct Loaded {
    /// The field (its level 0 is not yet shifted to `--iso`).
    pub spline: Spline,
    /// For a scan, what its fit did.
    pub scan: Option<ScanSummary>,
    /// For a NIfTI, NRRD or OpenVDB file, its metadata.
    pub volume: Option<VolumeSource>,
}

impl Loaded {
    /// The level drawn: `--iso` where given, else the source's default (0 but for intensity volumes).
    pub fn level(&self, args: &InputArgs) -> f64 {
        args.iso
            .first()
            .copied()
            .unwrap_or_else(|| self.volume.as_ref().map_or(0.0, |v| v.default_level))
    }
}

/// The spline of `args`, fitted or loaded.
pub fn load(args: &InputArgs, progress: &dyn Progress) -> Result<Spline> {
    Ok(load_with_summary(args, progress)?.0)
}

/// The spline of `args` (shifted to its level), and for a scan what its fit did.
pub fn load_with_summary(args: &InputArgs, progress: &dyn Progress) -> Result<(Spline, Option<ScanSummary>)> {
    args.level().map_err(anyhow::Error::msg)?;
    let loaded = load_at_zero(args, progress)?;
    let level = loaded.level(args);
    if args.iso.is_empty() && level != 0.0 {
        eprintln!("note: level {level} (Otsu's threshold of the samples; --iso to choose another)");
    }
    if level == 0.0 {
        Ok((loaded.spline, loaded.scan))
    } else {
        Ok((loaded.spline.into_level_set(level), loaded.scan))
    }
}

/// The spline of `args` at level 0 (no `--iso` applied) and what its source said.
pub fn load_at_zero(args: &InputArgs, progress: &dyn Progress) -> Result<Loaded> {
    let plain = |spline: Spline| Loaded {
        spline,
        scan: None,
        volume: None,
    };
    if let Some(name) = &args.scene {
        return Ok(plain(load_scene(name, args, progress)?));
    }
    let path = args.path.as_deref().context(
        "no INPUT given: pass a volume (.npy, .nii, .nii.gz, .nrrd, .nhdr, .vdb), a .cmf field, an .obj or .ply scan, \
         or --scene NAME",
    )?;
    let kind = InputKind::of(path)?;
    check_flags(kind, path, args)?;
    match kind {
        InputKind::Npy => Ok(plain(load_volume(path, args)?)),
        InputKind::Scan => load_scan(path, args, progress).map(|(spline, summary)| Loaded {
            spline,
            scan: Some(summary),
            volume: None,
        }),
        InputKind::Cmf => Ok(plain(io::load_cmf(path)?)),
        InputKind::Nifti | InputKind::Nrrd => load_dense_file(path, kind, args),
        InputKind::Vdb => load_vdb(path, args),
    }
}

/// The kinds of INPUT file, by extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum InputKind {
    Npy,
    Nifti,
    Nrrd,
    Vdb,
    Cmf,
    Scan,
}

impl InputKind {
    fn of(path: &Path) -> Result<Self> {
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        let extension = name.rsplit_once('.').map(|(_, e)| e).unwrap_or("");
        Ok(match extension {
            _ if name.ends_with(".nii.gz") => Self::Nifti,
            "npy" => Self::Npy,
            "nii" => Self::Nifti,
            "nrrd" | "nhdr" => Self::Nrrd,
            "vdb" => Self::Vdb,
            "cmf" => Self::Cmf,
            "obj" | "ply" => Self::Scan,
            _ => bail!(
                "{}: unknown input type; expected a volume (.npy, .nii, .nii.gz, .nrrd, .nhdr, .vdb), a .cmf field, \
                 or an .obj or .ply scan",
                path.display()
            ),
        })
    }
}

/// Refuses flags that do not apply to the input's kind, naming both.
fn check_flags(kind: InputKind, path: &Path, args: &InputArgs) -> Result<()> {
    let file = path.display();
    if args.inside_negative && !matches!(kind, InputKind::Npy | InputKind::Nifti | InputKind::Nrrd) {
        bail!("{file}: --inside-negative applies to .npy, NIfTI and NRRD volumes (a VDB level set is flipped already)");
    }
    if args.bounds.is_some() && !matches!(kind, InputKind::Npy | InputKind::Scan) {
        bail!("{file}: --bounds applies to .npy volumes and scans; this file gives its own bounds");
    }
    if args.grid.is_some() && kind != InputKind::Vdb {
        bail!("{file}: --grid applies to OpenVDB (.vdb) files");
    }
    if args.volume != 0 && kind != InputKind::Nifti {
        bail!("{file}: --volume applies to 4D NIfTI files");
    }
    Ok(())
}

/// A NIfTI or NRRD volume, on the grid its own frame gives.
fn load_dense_file(path: &Path, kind: InputKind, args: &InputArgs) -> Result<Loaded> {
    let file = timed("read volume", || match kind {
        InputKind::Nifti => io::read_nifti(path, args.volume),
        _ => io::read_nrrd(path),
    })?;
    let metadata = file.metadata;
    let default_level = match args.iso.first().copied() {
        Some(iso) => iso,
        None if args.inside_negative => 0.0,
        None => timed("default level", || {
            io::default_level(file.samples.values.par_iter().copied(), metadata.value_range)
        }),
    };
    let placed = timed("place samples", || io::place_samples(file.samples, &metadata.frame))
        .with_context(|| format!("placing {}", path.display()))?;
    if let Some(note) = &placed.note {
        eprintln!("note: {}: {note}", path.display());
    }
    let mut volume = placed.volume;
    if args.inside_negative {
        volume.negate();
    }
    let spline = timed("fit volume", || fit_volume_in_place(volume, placed.grid))?;
    Ok(Loaded {
        spline,
        scan: None,
        volume: Some(VolumeSource {
            metadata,
            default_level,
            note: placed.note,
            grids: Vec::new(),
        }),
    })
}

/// An OpenVDB grid, fitted in its narrow band.
fn load_vdb(path: &Path, args: &InputArgs) -> Result<Loaded> {
    let vdb = timed("read volume", || io::read_vdb(path, args.grid.as_deref()))?;
    let (first, _) = vdb
        .band
        .index_bounds()
        .context("an OpenVDB grid without active voxels")?;
    let voxel = glam::DVec3::from_array(vdb.frame.spacing());
    let grid =
        band_grid(&vdb.band, vdb.frame.origin, voxel).with_context(|| format!("the grid of {}", path.display()))?;
    let spline = timed("fit band", || fit_band(&vdb.band, grid, first))?;
    let default_level = match (args.iso.first().copied(), vdb.metadata.kind) {
        (Some(iso), _) => iso,
        (None, VolumeKind::SignedDistance) => 0.0,
        (None, VolumeKind::Intensity) => {
            let mut values = Vec::new();
            vdb.band.for_each_known(|_, v| values.push(v));
            io::default_level(values.into_par_iter(), vdb.metadata.value_range)
        }
    };
    Ok(Loaded {
        spline,
        scan: None,
        volume: Some(VolumeSource {
            metadata: vdb.metadata,
            default_level,
            note: None,
            grids: vdb.grids,
        }),
    })
}

/// The grid a built-in scene will be fitted on, known before the fit (`None`
/// for files, whose grid comes from reading them).
pub fn scene_grid(args: &InputArgs) -> Option<Grid> {
    let scene = Scene::from_name(args.scene.as_deref()?)?;
    let (min, max) = match args.bounds {
        None => scene.domain(),
        Some(b) => (DVec3::new(b[0], b[1], b[2]), DVec3::new(b[3], b[4], b[5])),
    };
    Grid::cubic(args.res, min, max).ok()
}

fn load_scene(name: &str, args: &InputArgs, progress: &dyn Progress) -> Result<Spline> {
    let scene = Scene::from_name(name).with_context(|| format!("--scene {name}: no such scene"))?;
    if args.inside_negative || args.grid.is_some() || args.volume != 0 {
        bail!("--inside-negative, --grid and --volume apply to volume files, not to --scene {name}");
    }
    match args.bounds {
        None => Ok(fit_scene(scene, args.res, progress)?),
        Some(b) => {
            let grid = Grid::cubic(args.res, DVec3::new(b[0], b[1], b[2]), DVec3::new(b[3], b[4], b[5]))?;
            Ok(cellmarch_field::fit_closure(&scene, grid, progress)?)
        }
    }
}

fn load_scan(path: &Path, args: &InputArgs, progress: &dyn Progress) -> Result<(Spline, ScanSummary)> {
    let scan = io::read_scan(path)?;
    let grid = match args.bounds {
        None => scan.domain(args.res),
        Some(b) => Grid::cubic(args.res, DVec3::new(b[0], b[1], b[2]), DVec3::new(b[3], b[4], b[5])),
    }
    .with_context(|| format!("the domain of {}", path.display()))?;
    let options = ScanFitOptions {
        method: args.fit.map(Into::into),
        points: args.points_options(),
    };
    let (spline, report) =
        fit_scan(&scan, grid, &options, progress).with_context(|| format!("fitting {}", path.display()))?;
    let distances = vertex_distances(&scan, &spline);
    Ok((spline, ScanSummary { report, distances }))
}

/// How far the scan's vertices lie from the fitted surface, searched 4 cells each way.
fn vertex_distances(scan: &Scan, spline: &Spline) -> SurfaceDistances {
    surface_distances(spline, scan.positions(), 4.0)
}

fn load_volume(path: &Path, args: &InputArgs) -> Result<Spline> {
    let mut volume = timed("read volume", || io::read_volume_npy_padded(path))?;
    if args.inside_negative {
        volume.negate();
    }
    let dims = volume.dims();
    let (min, max) = match args.bounds {
        Some(b) => (DVec3::new(b[0], b[1], b[2]), DVec3::new(b[3], b[4], b[5])),
        None => (DVec3::ZERO, DVec3::from_array(dims.map(f64::from))),
    };
    let grid = Grid::new(dims, min, max).with_context(|| format!("--bounds for {}", path.display()))?;
    Ok(timed("fit volume", || fit_volume_in_place(volume, grid))?)
}
