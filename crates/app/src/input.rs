//! Turning an INPUT (a scene, a `.npy` volume or a `.cmf` field) into a spline.

use std::path::Path;

use anyhow::{Context, Result, bail};
use cellmarch_field::{Grid, Scene, Spline, fit_scene, fit_volume, io};
use glam::DVec3;

use crate::cli::InputArgs;
use crate::progress::TerminalProgress;

/// The spline of `args`, fitted or loaded.
pub fn load(args: &InputArgs, progress: &TerminalProgress) -> Result<Spline> {
    if let Some(name) = &args.scene {
        return load_scene(name, args, progress);
    }
    let path = args
        .path
        .as_deref()
        .context("no INPUT given: pass a .npy or .cmf file, or --scene NAME")?;
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("npy") => load_volume(path, args),
        Some("cmf") => {
            if args.bounds.is_some() || args.inside_negative {
                bail!(
                    "{}: --bounds and --inside-negative apply to .npy volumes, not to a .cmf field",
                    path.display()
                );
            }
            Ok(io::load_cmf(path)?)
        }
        _ => bail!(
            "{}: unknown input type; expected a .npy volume or a .cmf field",
            path.display()
        ),
    }
}

fn load_scene(name: &str, args: &InputArgs, progress: &TerminalProgress) -> Result<Spline> {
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

fn load_volume(path: &Path, args: &InputArgs) -> Result<Spline> {
    let mut volume = io::read_volume_npy(path)?;
    if args.inside_negative {
        volume.data.iter_mut().for_each(|v| *v = -*v);
    }
    let n = volume.dims.map(f64::from);
    let (min, max) = match args.bounds {
        Some(b) => (DVec3::new(b[0], b[1], b[2]), DVec3::new(b[3], b[4], b[5])),
        None => (DVec3::ZERO, DVec3::from_array(n)),
    };
    let grid = Grid::new(volume.dims, min, max).with_context(|| format!("--bounds for {}", path.display()))?;
    Ok(fit_volume(&volume, grid)?)
}
