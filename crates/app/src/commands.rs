//! What each subcommand does.

use std::time::Instant;

use anyhow::{Context, Result, bail};
use cellmarch_field::{ActiveCells, ActiveSearch, IsoIndex, Spline, io};
use serde::Serialize;

use crate::cli::{Cli, Command, search};
use crate::input;
use crate::progress::{TerminalProgress, timed};
use crate::volume_report::SourceReport;

/// Runs one command line.
pub fn run(cli: Cli) -> Result<()> {
    if cli.threads > 0 {
        rayon::ThreadPoolBuilder::new()
            .num_threads(cli.threads)
            .build_global()
            .context("--threads: the thread pool could not be started")?;
    }
    let progress = TerminalProgress::new();
    match cli.command {
        Command::Fit { input, output } => {
            let (spline, summary) = timed("fit", || input::load_with_summary(&input, &progress))?;
            if let Some(s) = summary {
                print_scan_summary(&s)?;
            }
            io::save_cmf(&spline, &output)?;
            say!(
                "wrote {} ({} coefficient bricks, {} bytes of coefficients)",
                output.display(),
                spline.coefficients().brick_count(),
                spline.coefficients().bytes()
            )?;
            Ok(())
        }
        Command::Info {
            input,
            samples,
            isovalues,
            json,
        } => {
            if let Some(bad) = isovalues.iter().find(|c| !c.is_finite()) {
                bail!("--isovalues: {bad} is not a finite number");
            }
            input.level().map_err(anyhow::Error::msg)?;
            if !isovalues.is_empty() && !input.iso.is_empty() {
                bail!(
                    "--iso and --isovalues together: give every level in --isovalues (they are levels of the field as loaded)"
                );
            }
            let started = Instant::now();
            let loaded = input::load_at_zero(&input, &progress)?;
            let fit_ms = started.elapsed().as_secs_f64() * 1e3;
            let level = loaded.level(&input);
            let source = (loaded.volume.as_ref()).map(|v| SourceReport::of(v, level, !input.iso.is_empty()));
            let spline = if level == 0.0 {
                loaded.spline
            } else {
                loaded.spline.into_level_set(level)
            };
            let mut report = Info::measure(&spline, samples, fit_ms, &progress);
            report.source = source;
            if !isovalues.is_empty() {
                report.levels = Some(LevelsReport::measure(&spline, &isovalues, &progress)?);
            }
            report.peak_memory_bytes = cellmarch_field::peak_memory();
            if json {
                say!("{}", serde_json::to_string_pretty(&report)?)?;
            } else {
                report.print()?;
            }
            Ok(())
        }
        Command::Render(args) => crate::render::run(&args, &progress),
        Command::View(args) => crate::view::run(*args),
        Command::Export {
            input,
            coefficients,
            active_cells,
            active,
            samples,
        } => {
            if coefficients.is_none() && active_cells.is_none() {
                bail!("export needs --coefficients C.npy, --active-cells A.npy, or both");
            }
            let spline = input::load(&input, &progress)?;
            if let Some(path) = coefficients {
                io::write_coefficients_npy(&spline, &path)?;
                say!("wrote {}", path.display())?;
            }
            if let Some(path) = active_cells {
                let cells = spline.active_cells(search(active, samples), &progress);
                io::write_active_cells_npy(&cells, &path)?;
                say!("wrote {} ({} active cells)", path.display(), cells.len())?;
            }
            Ok(())
        }
    }
}

/// What `cellmarch info` reports.
#[derive(Debug, Serialize)]
struct Info {
    /// A volume file's own metadata.
    #[serde(skip_serializing_if = "Option::is_none")]
    source: Option<SourceReport>,
    dims: [u32; 3],
    bounds_min: [f64; 3],
    bounds_max: [f64; 3],
    h: [f64; 3],
    cells: u64,
    stored_coefficients: u64,
    coefficient_bytes: u64,
    fit_ms: f64,
    exact: SearchReport,
    sampled: SearchReport,
    #[serde(skip_serializing_if = "Option::is_none")]
    levels: Option<LevelsReport>,
    /// The process's peak resident memory after everything above, where the
    /// operating system reports it.
    peak_memory_bytes: Option<u64>,
}

/// The isovalue index of the field and the active cells of each level asked.
#[derive(Debug, Serialize)]
struct LevelsReport {
    indexed_bricks: usize,
    index_bytes: u64,
    index_ms: f64,
    levels: Vec<LevelReport>,
}

/// One level's active cells (exact search), from the index.
#[derive(Debug, Serialize)]
struct LevelReport {
    isovalue: f64,
    #[serde(flatten)]
    cells: SearchReport,
}

impl LevelsReport {
    fn measure(spline: &Spline, isovalues: &[f64], progress: &TerminalProgress) -> Result<Self> {
        let started = Instant::now();
        let index = IsoIndex::new(spline, progress);
        let index_ms = started.elapsed().as_secs_f64() * 1e3;
        let levels = isovalues
            .iter()
            .map(|&isovalue| {
                let started = Instant::now();
                let cells = index.active_cells(spline, isovalue, ActiveSearch::Exact)?;
                let ms = started.elapsed().as_secs_f64() * 1e3;
                Ok(LevelReport {
                    isovalue,
                    cells: SearchReport::of(&cells, None, ms),
                })
            })
            .collect::<Result<_>>()?;
        Ok(Self {
            indexed_bricks: index.brick_count(),
            index_bytes: index.bytes(),
            index_ms,
            levels,
        })
    }

    fn print(&self) -> std::io::Result<()> {
        say!(
            "isovalue index {} bricks, {} bytes on the host, built in {:.0} ms",
            self.indexed_bricks,
            self.index_bytes,
            self.index_ms
        )?;
        for level in &self.levels {
            say!("{}", search_line(&format!("f = {}", level.isovalue), &level.cells))?;
        }
        Ok(())
    }
}

/// One active-cell search's figures.
#[derive(Debug, Serialize)]
struct SearchReport {
    samples: Option<u32>,
    active_cells: usize,
    ratio: f64,
    ms: f64,
    key_bytes: u64,
    coefficient_bytes: u64,
    total_bytes: u64,
}

impl SearchReport {
    fn of(cells: &ActiveCells, samples: Option<u32>, ms: f64) -> Self {
        let m = cells.memory();
        Self {
            samples,
            active_cells: cells.len(),
            ratio: cells.len() as f64 / cells.grid().cell_count() as f64,
            ms,
            key_bytes: m.keys,
            coefficient_bytes: m.coefficients,
            total_bytes: m.total(),
        }
    }
}

impl Info {
    fn measure(spline: &Spline, samples: u32, fit_ms: f64, progress: &TerminalProgress) -> Self {
        let g = spline.grid();
        let run = |s: ActiveSearch, n: Option<u32>| {
            let started = Instant::now();
            let cells = spline.active_cells(s, progress);
            SearchReport::of(&cells, n, started.elapsed().as_secs_f64() * 1e3)
        };
        let exact = run(ActiveSearch::Exact, None);
        let sampled = run(ActiveSearch::Sampled { samples }, Some(samples));
        Self {
            source: None,
            dims: g.dims,
            bounds_min: g.min.to_array(),
            bounds_max: g.max().to_array(),
            h: g.h.to_array(),
            cells: g.cell_count(),
            stored_coefficients: spline.coefficients().stored_coefficients(),
            coefficient_bytes: spline.coefficients().bytes(),
            fit_ms,
            exact,
            sampled,
            levels: None,
            peak_memory_bytes: None,
        }
    }

    fn print(&self) -> std::io::Result<()> {
        let v = |a: [f64; 3]| format!("{}, {}, {}", a[0], a[1], a[2]);
        if let Some(source) = &self.source {
            source.print()?;
        }
        say!(
            "dims          {} x {} x {} ({} cells)",
            self.dims[0],
            self.dims[1],
            self.dims[2],
            self.cells
        )?;
        say!("bounds        ({}) .. ({})", v(self.bounds_min), v(self.bounds_max))?;
        say!("cell edges    {}", v(self.h))?;
        say!(
            "coefficients  {} stored, {} bytes (fitted or loaded in {:.0} ms)",
            self.stored_coefficients,
            self.coefficient_bytes,
            self.fit_ms
        )?;
        for (name, r) in [("exact", &self.exact), ("sampled", &self.sampled)] {
            let label = match r.samples {
                Some(s) => format!("{name} (s={s})"),
                None => name.to_string(),
            };
            say!("{}", search_line(&label, r))?;
        }
        if let Some(levels) = &self.levels {
            levels.print()?;
        }
        match self.peak_memory_bytes {
            Some(peak) => say!("peak memory   {}", cellmarch_field::human_bytes(peak)),
            None => Ok(()),
        }
    }
}

/// One line of a search's figures.
fn search_line(label: &str, r: &SearchReport) -> String {
    format!(
        "{label:13} {} active cells ({:.3}% of all), {} bytes (keys {}, coefficients {}), {:.0} ms",
        r.active_cells,
        r.ratio * 100.0,
        r.total_bytes,
        r.key_bytes,
        r.coefficient_bytes,
        r.ms
    )
}

fn print_scan_summary(s: &input::ScanSummary) -> std::io::Result<()> {
    say!("fit: {}", s.report.method.name())?;
    if let Some(c) = s.report.convergence {
        say!(
            "  conjugate gradients: {} unknowns, {} points, {} iterations, residual {:.2e} of the first ({})",
            c.unknowns,
            c.points_used,
            c.iterations,
            c.relative_residual,
            if c.converged {
                "converged"
            } else {
                "NOT converged: raise --iterations"
            }
        )?;
    }
    let d = &s.distances;
    say!(
        "  input vertices from the fitted surface: median {:.3} cells, 99th percentile {:.3}, max {:.3}; {} of {} with no surface within 4 cells",
        d.median,
        d.p99,
        d.max,
        d.missed,
        d.points
    )
}
