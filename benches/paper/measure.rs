//! Measuring one case (a scene on one grid): fit, search, a CPU reference,
//! then every method's frames at every M, each compared with the reference.

use std::time::Instant;

use cellmarch::field::{ActiveCells, ActiveSearch, NoProgress, ScanFitOptions, Spline, fit_scan, fit_scene, io};
use cellmarch::render::{
    Accuracy, Camera, GpuContext, GpuPath, GpuRenderer, Layout, MAX_STEPS, Method, Precision, RenderError,
    RenderOutput, RenderSettings, SparseCells, TimingSource, render_sparse,
};

use crate::config::{BISECTION, Config, SceneSource};

/// A method of the tables, in their column order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MethodSpec {
    pub label: &'static str,
    /// A name without spaces, for the CSV.
    pub key: &'static str,
    pub method: Method,
    pub layout: Layout,
    pub path: GpuPath,
    pub precision: Precision,
}

pub const METHODS: [MethodSpec; 7] = [
    MethodSpec {
        label: "conventional",
        key: "conventional",
        method: Method::Conventional,
        layout: Layout::Compact,
        path: GpuPath::Raster,
        precision: Precision::F32,
    },
    MethodSpec {
        label: "proposed, paper layout",
        key: "proposed-paper",
        method: Method::Proposed,
        layout: Layout::Paper,
        path: GpuPath::Raster,
        precision: Precision::F32,
    },
    MethodSpec {
        label: "proposed, compact layout",
        key: "proposed-compact",
        method: Method::Proposed,
        layout: Layout::Compact,
        path: GpuPath::Raster,
        precision: Precision::F32,
    },
    MethodSpec {
        label: "exact (no M)",
        key: "exact",
        method: Method::Exact,
        layout: Layout::Compact,
        path: GpuPath::Raster,
        precision: Precision::F32,
    },
    MethodSpec {
        label: "proposed, traversal",
        key: "proposed-traversal",
        method: Method::Proposed,
        layout: Layout::Compact,
        path: GpuPath::Traversal,
        precision: Precision::F32,
    },
    MethodSpec {
        label: "exact, traversal",
        key: "exact-traversal",
        method: Method::Exact,
        layout: Layout::Compact,
        path: GpuPath::Traversal,
        precision: Precision::F32,
    },
    MethodSpec {
        label: "exact, traversal, f16",
        key: "exact-traversal-f16",
        method: Method::Exact,
        layout: Layout::Compact,
        path: GpuPath::Traversal,
        precision: Precision::F16,
    },
];

/// The tolerance of the CPU `exact` reference, in cells.
pub const REFERENCE_TOLERANCE: f64 = 1e-7;
/// The fine CPU march that checks the reference takes this many steps per cell edge.
pub const FINE_STEPS_PER_CELL: f64 = 64.0;
/// Its bisection iterations.
const FINE_BISECTION: u32 = 40;

/// One method at one M: its frame times and its error.
#[derive(Debug, Clone)]
pub struct Point {
    pub method: MethodSpec,
    /// `None` for `exact`.
    pub steps: Option<u32>,
    pub frames_ms: Vec<f64>,
    pub source: TimingSource,
    pub hits: usize,
    pub accuracy: Accuracy,
}

impl Point {
    pub fn median_ms(&self) -> f64 {
        cellmarch::render::FrameTiming::of(self.frames_ms.clone(), self.source).median_ms
    }
    pub fn min_ms(&self) -> f64 {
        self.frames_ms.iter().copied().fold(f64::INFINITY, f64::min)
    }
    pub fn max_ms(&self) -> f64 {
        self.frames_ms.iter().copied().fold(0.0, f64::max)
    }
}

/// One method on one case: its bytes on the device and its points, or why it
/// has none (the paper's blank cell).
#[derive(Debug, Clone)]
pub struct MethodRun {
    pub method: MethodSpec,
    /// Bytes on the device, the per-frame uniforms left out.
    pub bytes: Option<u64>,
    /// Bytes it would need where it does not fit.
    pub needed: Option<u64>,
    pub blank: Option<String>,
    pub points: Vec<Point>,
}

/// The CPU reference and its check against a fine march.
#[derive(Debug, Clone)]
pub struct ReferenceCheck {
    pub hits: usize,
    pub ms: f64,
    pub fine_steps: u32,
    /// The fine march measured against the reference.
    pub fine: Accuracy,
    /// The largest step between neighbouring f32 depths at the reference's hits,
    /// in cells: depth errors below it are not resolved.
    pub depth_ulp: f64,
}

impl ReferenceCheck {
    /// Whether the fine march confirms the reference: at most one pixel in a
    /// thousand differs, and depths agree to 1e-3 cells or four f32 depth steps.
    pub fn agrees(&self) -> bool {
        let differ = self.fine.missed + self.fine.extra;
        differ * 1000 <= self.hits && self.fine.p99_depth <= (4.0 * self.depth_ulp).max(1e-3)
    }
}

/// A scene on one grid.
#[derive(Debug, Clone)]
pub struct Case {
    pub scene: String,
    pub res: u32,
    pub cells: u64,
    pub active: usize,
    pub fit_s: f64,
    pub search_s: f64,
    pub reference: ReferenceCheck,
    pub runs: Vec<MethodRun>,
}

impl Case {
    /// Every point of every method.
    pub fn points(&self) -> impl Iterator<Item = &Point> {
        self.runs.iter().flat_map(|r| &r.points)
    }

    /// The run of `key`.
    pub fn run(&self, key: &str) -> Option<&MethodRun> {
        self.runs.iter().find(|r| r.method.key == key)
    }
}

/// Fits `source` on `res` cells a side.
fn fit(source: &SceneSource, res: u32) -> Result<Spline, String> {
    match source {
        SceneSource::BuiltIn(scene) => fit_scene(*scene, res, &NoProgress).map_err(|e| e.to_string()),
        SceneSource::Scan { path, .. } => {
            let scan = io::read_scan(path).map_err(|e| e.to_string())?;
            let grid = scan.domain(res).map_err(|e| e.to_string())?;
            fit_scan(&scan, grid, &ScanFitOptions::default(), &NoProgress)
                .map(|(spline, _)| spline)
                .map_err(|e| format!("{}: {e}", path.display()))
        }
    }
}

/// Measures `source` at `res` with the M values `steps`.
pub fn case(ctx: &GpuContext, config: &Config, source: &SceneSource, res: u32, steps: &[u32]) -> Result<Case, String> {
    let started = Instant::now();
    let spline = fit(source, res)?;
    let fit_s = started.elapsed().as_secs_f64();
    let started = Instant::now();
    let active = spline.active_cells(ActiveSearch::Exact, &NoProgress);
    let search_s = started.elapsed().as_secs_f64();
    let g = *spline.grid();
    let camera = Camera::framing(g.min, g.max(), config.size, config.size);
    let cell = g.h.max_element();
    let (reference, check) = reference(&active, &camera, cell);
    eprintln!(
        "{} {res}^3: fit {fit_s:.1} s, {} active cells, reference {} pixels (fine march: {} missed, {} extra, p99 depth {:.1e} cells)",
        source.name(),
        active.len(),
        check.hits,
        check.fine.missed,
        check.fine.extra,
        check.fine.p99_depth
    );
    if !check.agrees() {
        eprintln!("  warning: the fine march does not confirm the reference; its accuracy figures are in doubt");
    }
    let runs = METHODS
        .iter()
        .map(|m| run_method(ctx, config, (&spline, &active), &camera, (&reference, cell), *m, steps))
        .collect();
    Ok(Case {
        scene: source.name().to_string(),
        res,
        cells: g.cell_count(),
        active: active.len(),
        fit_s,
        search_s,
        reference: check,
        runs,
    })
}

/// The CPU `exact` reference at [`REFERENCE_TOLERANCE`], checked against a
/// CPU march of [`FINE_STEPS_PER_CELL`] steps per cell.
fn reference(active: &ActiveCells, camera: &Camera, cell: f64) -> (RenderOutput, ReferenceCheck) {
    let sparse = SparseCells::new(active).expect("the sparse cells fit in memory");
    let exact = RenderSettings {
        method: Method::Exact,
        tolerance: REFERENCE_TOLERANCE,
        ..Default::default()
    };
    let started = Instant::now();
    let reference = render_sparse(&sparse, camera, &exact);
    let ms = started.elapsed().as_secs_f64() * 1e3;
    let g = active.grid();
    let fine_steps = ((g.diagonal() / cell) * FINE_STEPS_PER_CELL)
        .ceil()
        .min(f64::from(MAX_STEPS)) as u32;
    let march = RenderSettings {
        method: Method::Proposed,
        steps: fine_steps,
        bisection: FINE_BISECTION,
        ..Default::default()
    };
    let fine = render_sparse(&sparse, camera, &march);
    let fine = Accuracy::of(&fine, &reference, cell).expect("same camera, positive cell");
    let depth_ulp = reference
        .depth
        .iter()
        .filter(|d| d.is_finite())
        .map(|&d| f64::from(f32::from_bits(d.abs().to_bits() + 1) - d.abs()))
        .fold(0.0, f64::max)
        / cell;
    let check = ReferenceCheck {
        hits: reference.hit_count(),
        ms,
        fine_steps,
        fine,
        depth_ulp,
    };
    (reference, check)
}

/// One method at every M of `steps` (once for `exact`).
fn run_method(
    ctx: &GpuContext,
    config: &Config,
    (spline, active): (&Spline, &ActiveCells),
    camera: &Camera,
    (reference, cell): (&RenderOutput, f64),
    method: MethodSpec,
    steps: &[u32],
) -> MethodRun {
    let settings = RenderSettings {
        method: method.method,
        layout: method.layout,
        gpu_path: method.path,
        precision: method.precision,
        steps: 10,
        bisection: BISECTION,
        ..Default::default()
    };
    let mut run = MethodRun {
        method,
        bytes: None,
        needed: None,
        blank: None,
        points: Vec::new(),
    };
    let mut renderer = match GpuRenderer::new(ctx, spline, active, settings, camera) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("  {}: {e}", method.label);
            run.blank = Some(match e {
                RenderError::TooLarge { needed, available, .. } => {
                    run.needed = Some(needed);
                    format!(
                        "does not fit: needs {:.1} GB, the device allows {:.2} GB",
                        needed as f64 / 1e9,
                        available as f64 / 1e9
                    )
                }
                other => other.to_string(),
            });
            return run;
        }
    };
    run.bytes = Some(
        renderer
            .buffer_bytes()
            .iter()
            .filter(|b| b.name != "uniforms")
            .map(|b| b.bytes)
            .sum(),
    );
    let all: Vec<Option<u32>> = match method.method {
        Method::Exact => vec![None],
        _ => steps.iter().copied().map(Some).collect(),
    };
    let measured = renderer.render(camera, 1).map(drop).and_then(|()| {
        all.into_iter()
            .map(|m| point(&mut renderer, config, camera, (reference, cell), (method, settings), m))
            .collect::<Result<Vec<_>, _>>()
    });
    match measured {
        Ok(points) => run.points = points,
        Err(e) => run.blank = Some(e.to_string()),
    }
    run
}

/// The frames of one point: `config.frames`, or fewer once they took `config.budget_s`.
fn point(
    renderer: &mut GpuRenderer,
    config: &Config,
    camera: &Camera,
    (reference, cell): (&RenderOutput, f64),
    (method, settings): (MethodSpec, RenderSettings),
    steps: Option<u32>,
) -> Result<Point, RenderError> {
    if let Some(m) = steps {
        renderer.set_settings(RenderSettings { steps: m, ..settings })?;
    }
    let started = Instant::now();
    let mut frames_ms = Vec::new();
    let (out, source) = loop {
        let (out, timing) = renderer.render(camera, 1)?;
        frames_ms.extend(timing.frames_ms);
        if frames_ms.len() >= config.frames as usize || started.elapsed().as_secs_f64() >= config.budget_s {
            break (out, timing.source);
        }
    };
    let point = Point {
        method,
        steps,
        frames_ms,
        source,
        hits: out.hit_count(),
        accuracy: Accuracy::of(&out, reference, cell).expect("same camera, positive cell"),
    };
    eprintln!(
        "  {} M={}: {:.1} ms ({} frames), {} missed, {} extra, p99 depth {:.1e} cells",
        method.label,
        steps.map_or("-".into(), |m| m.to_string()),
        point.median_ms(),
        point.frames_ms.len(),
        point.accuracy.missed,
        point.accuracy.extra,
        point.accuracy.p99_depth
    );
    Ok(point)
}
