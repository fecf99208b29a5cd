//! Load a scan (`.obj` or `.ply`), fit the spline to it, save the field as
//! `.cmf`, and print what came out:
//! `cargo run --release --example fit_scan -- SCAN [OUT.cmf] [RES]`
//! (default: `SCAN` with the extension `.cmf`, 128 cells along its longest side).
//!
//! `cellmarch render OUT.cmf` then draws it.

use std::path::{Path, PathBuf};

use cellmarch::field::{ActiveSearch, NoProgress, ScanFitOptions, fit_scan, io, surface_distances};

fn main() -> std::process::ExitCode {
    match run() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("fit_scan: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let input = Path::new(
        args.first()
            .ok_or("usage: fit_scan SCAN.obj|SCAN.ply [OUT.cmf] [RES]")?,
    );
    let output = args.get(1).map_or_else(|| input.with_extension("cmf"), PathBuf::from);
    let res: u32 = match args.get(2) {
        Some(r) => r
            .parse()
            .map_err(|e| format!("RES {r:?}: {e}; expected a number of cells"))?,
        None => 128,
    };
    let scan = io::read_scan(input)?;
    let grid = scan.domain(res)?;
    let (spline, report) = fit_scan(&scan, grid, &ScanFitOptions::default(), &NoProgress)?;
    io::save_cmf(&spline, &output)?;
    let active = spline.active_cells(ActiveSearch::Exact, &NoProgress);
    let d = surface_distances(&spline, scan.positions(), 4.0);
    println!(
        "{}: {} vertices, {} triangles; fitted by {} on {:?} cells",
        input.display(),
        scan.positions().len(),
        scan.triangles().len(),
        report.method.name(),
        spline.grid().dims
    );
    println!(
        "{} active cells, {} bytes of coefficients; vertices from the surface: median {:.3} cells, max {:.3}",
        active.len(),
        spline.coefficients().bytes(),
        d.median,
        d.max
    );
    println!("wrote {}", output.display());
    Ok(())
}
