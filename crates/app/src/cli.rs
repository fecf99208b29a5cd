//! The command line, as clap-derive types.

use std::path::PathBuf;

use clap::builder::PossibleValuesParser;
use clap::{Args, Parser, Subcommand, ValueEnum};

/// Direct rendering of piecewise-polynomial implicit surfaces.
#[derive(Debug, Parser)]
#[command(name = "cellmarch", version, about)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Fit an input into the spline and save it as a `.cmf` file.
    Fit {
        /// The input.
        #[command(flatten)]
        input: InputArgs,
        /// Where to write the fitted field.
        #[arg(short = 'o', long = "output", value_name = "FIELD.cmf")]
        output: PathBuf,
    },
    /// Print the grid, the active-cell counts of both searches, and bytes.
    Info {
        /// The input.
        #[command(flatten)]
        input: InputArgs,
        /// Samples per cell axis for the sampled search.
        #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u32).range(2..=64))]
        samples: u32,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Export the coefficients and the active cells as `.npy` arrays.
    Export {
        /// The input.
        #[command(flatten)]
        input: InputArgs,
        /// Coefficients, f32 of shape (nx+2, ny+2, nz+2), NaN where none is stored.
        #[arg(long, value_name = "C.npy")]
        coefficients: Option<PathBuf>,
        /// Active cells, int32 of shape (n, 3).
        #[arg(long, value_name = "A.npy")]
        active_cells: Option<PathBuf>,
        /// Which search selects the active cells.
        #[arg(long, value_enum, default_value_t = SearchKind::Exact)]
        active: SearchKind,
        /// Samples per cell axis for the sampled search.
        #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u32).range(2..=64))]
        samples: u32,
    },
}

/// The active-cell searches.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SearchKind {
    /// Convex-hull test of the 27 Bernstein values: misses no cell.
    Exact,
    /// The paper's s^3 samples per cell.
    Sampled,
}

/// Where the field comes from: a file or a built-in scene.
#[derive(Debug, Args)]
pub struct InputArgs {
    /// A `.npy` volume (f32/f64, C order, shape (nx, ny, nz), cell-centred) or a `.cmf` field.
    #[arg(value_name = "INPUT", required_unless_present = "scene", conflicts_with = "scene")]
    pub path: Option<PathBuf>,
    /// A built-in scene instead of a file.
    #[arg(long, value_parser = PossibleValuesParser::new(cellmarch_field::Scene::ALL.map(|s| s.name())))]
    pub scene: Option<String>,
    /// Cells along the longest side of a scene's domain.
    #[arg(long, default_value_t = 128, value_parser = clap::value_parser!(u32).range(1..=1048576))]
    pub res: u32,
    /// The domain: xmin,ymin,zmin,xmax,ymax,zmax (default: a scene's own, or 0..n for a volume).
    #[arg(long, value_parser = parse_bounds, allow_hyphen_values = true)]
    pub bounds: Option<[f64; 6]>,
    /// The volume is a signed distance, negative inside: negate it.
    #[arg(long)]
    pub inside_negative: bool,
}

fn parse_bounds(s: &str) -> Result<[f64; 6], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>().map_err(|_| format!("'{p}' is not a number")))
        .collect::<Result<_, _>>()?;
    let b: [f64; 6] = v
        .try_into()
        .map_err(|v: Vec<f64>| format!("{} numbers; expected six: xmin,ymin,zmin,xmax,ymax,zmax", v.len()))?;
    if b.iter().any(|x| !x.is_finite()) || (0..3).any(|d| b[d] >= b[d + 3]) {
        return Err("expected finite numbers with each min below its max".into());
    }
    Ok(b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_parse_and_refuse_bad_forms() {
        assert_eq!(
            parse_bounds("-1,-2,-3,1,2,3").unwrap(),
            [-1.0, -2.0, -3.0, 1.0, 2.0, 3.0]
        );
        assert!(parse_bounds("0,0,0,1,1").unwrap_err().contains("six"));
        assert!(parse_bounds("0,0,0,1,x,1").unwrap_err().contains("'x'"));
        assert!(parse_bounds("0,0,0,0,1,1").unwrap_err().contains("min below"));
    }

    #[test]
    fn command_line_is_consistent() {
        use clap::CommandFactory;
        Cli::command().debug_assert();
    }
}
