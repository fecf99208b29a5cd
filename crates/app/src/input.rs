//! Turning an INPUT (a scene, a `.npy` volume, a `.cmf` field or a scan) into a spline.

use std::path::Path;

use anyhow::{Context, Result, bail};
use cellmarch_field::{
    FitReport, Grid, Progress, Scan, ScanFitOptions, Scene, Spline, SurfaceDistances, fit_scan, fit_scene,
    fit_volume_in_place, io, surface_distances,
};
use glam::DVec3;

use crate::cli::InputArgs;
use crate::progress::timed;

/// What fitting a scan did: the method, the solver, and how far the scan's
/// vertices lie from the fitted surface.
pub struct ScanSummary {
    /// The fit's own report.
    pub report: FitReport,
    /// Vertex distances from the surface, in cells.
    pub distances: SurfaceDistances,
}

/// The spline of `args`, fitted or loaded.
pub fn load(args: &InputArgs, progress: &dyn Progress) -> Result<Spline> {
    Ok(load_with_summary(args, progress)?.0)
}

/// The spline of `args` (shifted to its `--iso`), and for a scan what its fit did.
pub fn load_with_summary(args: &InputArgs, progress: &dyn Progress) -> Result<(Spline, Option<ScanSummary>)> {
    let (spline, summary) = load_at_zero(args, progress)?;
    if args.iso == 0.0 {
        Ok((spline, summary))
    } else {
        Ok((spline.level_set(args.iso), summary))
    }
}

fn load_at_zero(args: &InputArgs, progress: &dyn Progress) -> Result<(Spline, Option<ScanSummary>)> {
    if let Some(name) = &args.scene {
        return Ok((load_scene(name, args, progress)?, None));
    }
    let path = args
        .path
        .as_deref()
        .context("no INPUT given: pass a .npy volume, a .cmf field, an .obj or .ply scan, or --scene NAME")?;
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("npy") => Ok((load_volume(path, args)?, None)),
        Some("obj" | "ply") => load_scan(path, args, progress).map(|(s, r)| (s, Some(r))),
        Some("cmf") => {
            if args.bounds.is_some() || args.inside_negative {
                bail!(
                    "{}: --bounds and --inside-negative apply to .npy volumes, not to a .cmf field",
                    path.display()
                );
            }
            Ok((io::load_cmf(path)?, None))
        }
        _ => bail!(
            "{}: unknown input type; expected a .npy volume, a .cmf field, or an .obj or .ply scan",
            path.display()
        ),
    }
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
    if args.inside_negative {
        bail!("--inside-negative applies to .npy volumes, not to --scene {name}");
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
    if args.inside_negative {
        bail!(
            "{}: --inside-negative applies to .npy volumes, not to a scan",
            path.display()
        );
    }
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
