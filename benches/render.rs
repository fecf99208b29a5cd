//! `cargo bench --bench render`: the methods in one run, on the adapter
//! `WGPU_BACKEND` / `WGPU_ADAPTER_NAME` pick (lavapipe here).
//!
//! The holey sphere at each of `CELLMARCH_BENCH_RES` cells (a comma-separated
//! list, default `32,128`; empty for none) and each image of `CELLMARCH_BENCH_SIZE` pixels
//! square (default `256,512`); M = `CELLMARCH_BENCH_STEPS` (default 5000;
//! `proposed` also at M / 10), 10 bisections, and `exact` (no M). Each method
//! renders one warm-up frame, then `CELLMARCH_BENCH_FRAMES` frames (default 3);
//! the tables give the median frame time from GPU timestamps where the adapter
//! has them, the speed-up over the first row, and for `exact` the fragments
//! that ran its shader per hit pixel (front to back and in index order) and the
//! pixels `proposed` at M hits that it misses. The raster floors are the same
//! draws with a fragment shader that only discards. The rows of the traversal
//! (`GpuPath::Traversal`, the default GPU path) follow the raster rows.
//!
//! Then the traversal's table: the holey sphere at each of
//! `CELLMARCH_BENCH_WALK_RES` cells (default `32,128`; the sweep is
//! `32,128,512,1024,2048`), `CELLMARCH_BENCH_WALK_SIZE` pixels square (default
//! 512), `exact`: the raster path's frame (where the device takes it), the
//! traversal's with f32 and f16 coefficients, the CPU sparse traversal's in
//! the same run (wall clock, the same algorithm in native code), the store's
//! bytes per binding and per active cell.

use cellmarch::field::{ActiveCells, ActiveSearch, NoProgress, Scene, Spline, fit_scene};
use cellmarch::render::{
    Camera, CellGeometry, DrawOrder, GpuContext, GpuPath, GpuRenderer, Layout, Method, Precision, RenderOutput,
    RenderSettings, SparseCells, render_sparse,
};

fn var(name: &str, default: u32) -> u32 {
    std::env::var(name).ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}

fn list(name: &str, default: &str) -> Vec<u32> {
    let text = std::env::var(name).unwrap_or_else(|_| default.to_string());
    text.split(',')
        .filter(|v| !v.trim().is_empty())
        .map(|v| {
            v.trim().parse().unwrap_or_else(|_| {
                eprintln!("bench render: {name}={text:?}: expected numbers separated by commas");
                std::process::exit(2)
            })
        })
        .collect()
}

/// One row of a table: a method at some settings.
struct Run {
    name: &'static str,
    method: Method,
    layout: Layout,
    order: DrawOrder,
    steps: u32,
    path: GpuPath,
}

fn main() {
    if !cellmarch_testkit::bench_requested("render") {
        return;
    }
    let ctx = match GpuContext::from_env() {
        Ok(ctx) => ctx,
        Err(e) => {
            eprintln!("bench render: {e}; install mesa-vulkan-drivers or set WGPU_BACKEND");
            std::process::exit(1);
        }
    };
    let steps = var("CELLMARCH_BENCH_STEPS", 5000);
    let frames = var("CELLMARCH_BENCH_FRAMES", 3);
    for res in list("CELLMARCH_BENCH_RES", "32,128") {
        let spline = fit_scene(Scene::HoleySphere, res, &NoProgress).expect("the scene fits");
        let active = spline.active_cells(ActiveSearch::Exact, &NoProgress);
        for size in list("CELLMARCH_BENCH_SIZE", "256,512") {
            table(&ctx, &spline, &active, size, steps, frames);
        }
    }
    let size = var("CELLMARCH_BENCH_WALK_SIZE", 512);
    println!(
        "\nthe traversal: holey sphere, exact, {size}x{size}, adapter {} ({:?}); CPU sparse: {} threads\n",
        ctx.adapter.name,
        ctx.adapter.backend,
        std::thread::available_parallelism().map_or(1, usize::from)
    );
    println!(
        "| grid | active cells | raster exact ms | traversal ms (f32) | traversal ms (f16) | raster / traversal (f32) | CPU sparse ms (wall clock) | store bytes per binding (f32) | bytes per active cell, f32 / f16 (compact 111, paper 1116) |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for res in list("CELLMARCH_BENCH_WALK_RES", "32,128") {
        walk_row(&ctx, res, size, frames);
    }
}

/// Median frame time of `settings` (one warm-up frame first), or why the device refused it.
fn frame_ms(
    ctx: &GpuContext,
    spline: &Spline,
    active: &ActiveCells,
    settings: RenderSettings,
    camera: &Camera,
    frames: u32,
) -> Result<(f64, GpuRenderer), String> {
    let mut renderer = GpuRenderer::new(ctx, spline, active, settings, camera).map_err(|e| e.to_string())?;
    renderer.render(camera, 1).map_err(|e| e.to_string())?;
    let (_, timing) = renderer.render(camera, frames).map_err(|e| e.to_string())?;
    Ok((timing.median_ms, renderer))
}

/// "GPU timestamps" or "wall clock": where a renderer's frame times come from.
fn source(r: &Result<(f64, GpuRenderer), String>) -> &'static str {
    match r.as_ref().map(|(_, g)| g.timing_source()) {
        Ok(cellmarch::render::TimingSource::GpuTimestamps) => "GPU timestamps",
        Ok(cellmarch::render::TimingSource::WallClock) => "wall clock",
        Err(_) => "-",
    }
}

/// One grid's row of the traversal's table.
fn walk_row(ctx: &GpuContext, res: u32, size: u32, frames: u32) {
    let spline = fit_scene(Scene::HoleySphere, res, &NoProgress).expect("the scene fits");
    let active = spline.active_cells(ActiveSearch::Exact, &NoProgress);
    let camera = Camera::framing(spline.grid().min, spline.grid().max(), size, size);
    let exact = |path, precision| RenderSettings {
        method: Method::Exact,
        gpu_path: path,
        precision,
        ..Default::default()
    };
    let raster = frame_ms(
        ctx,
        &spline,
        &active,
        exact(GpuPath::Raster, Precision::F32),
        &camera,
        frames,
    );
    let walks = [Precision::F32, Precision::F16]
        .map(|p| frame_ms(ctx, &spline, &active, exact(GpuPath::Traversal, p), &camera, frames));
    let sparse = SparseCells::new(&active).expect("the sparse cells fit in memory");
    let settings = exact(GpuPath::Traversal, Precision::F32);
    render_sparse(&sparse, &camera, &settings);
    let mut cpu: Vec<f64> = (0..frames.max(1))
        .map(|_| {
            let started = std::time::Instant::now();
            render_sparse(&sparse, &camera, &settings);
            started.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    cpu.sort_by(f64::total_cmp);
    let ms = |r: &Result<(f64, GpuRenderer), String>| match r {
        Ok((ms, _)) => format!("{ms:.1}"),
        Err(e) => format!("refused: {e}"),
    };
    let ratio = match (&raster, &walks[0]) {
        (Ok((r, _)), Ok((w, _))) => format!("{:.1}x", r / w),
        _ => "-".to_string(),
    };
    let report = |r: &Result<(f64, GpuRenderer), String>| r.as_ref().ok().and_then(|(_, g)| g.store_report());
    let bindings = report(&walks[0]).map_or("-".to_string(), |r| {
        r.binding_bytes
            .iter()
            .map(u64::to_string)
            .collect::<Vec<_>>()
            .join(" + ")
    });
    let per_cell = |r| report(r).map_or("-".to_string(), |r| format!("{:.1}", r.bytes_per_active_cell()));
    println!(
        "| {res}^3 | {} | {} ({}) | {} ({}) | {} | {ratio} | {:.1} | {bindings} | {} / {} |",
        active.len(),
        ms(&raster),
        source(&raster),
        ms(&walks[0]),
        source(&walks[0]),
        ms(&walks[1]),
        cpu[cpu.len() / 2],
        per_cell(&walks[0]),
        per_cell(&walks[1]),
    );
}

/// The table of one grid and image size.
fn table(ctx: &GpuContext, spline: &Spline, active: &ActiveCells, size: u32, steps: u32, frames: u32) {
    let g = spline.grid();
    let camera = Camera::framing(g.min, g.max(), size, size);
    let res = g.dims[0];
    println!(
        "\nholey sphere, {res}^3 cells ({} active), {size}x{size}, M = {steps}, adapter {} ({:?})\n",
        active.len(),
        ctx.adapter.name,
        ctx.adapter.backend
    );
    println!(
        "| method | M | frame ms (median) | speed-up | device bytes | bytes per active cell | hit pixels | fragments per hit pixel | missed |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    let coarse = (steps / 10).max(1);
    let run = |name, method, layout, order, steps| Run {
        name,
        method,
        layout,
        order,
        steps,
        path: GpuPath::Raster,
    };
    let walk = |name, method, steps| Run {
        path: GpuPath::Traversal,
        ..run(name, method, Compact, FrontToBack, steps)
    };
    use {DrawOrder::*, Layout::*, Method::*};
    let runs = [
        run("conventional", Conventional, Compact, FrontToBack, steps),
        run("proposed, paper layout", Proposed, Paper, FrontToBack, steps),
        run("proposed, compact layout", Proposed, Compact, FrontToBack, steps),
        run("proposed, compact, index order", Proposed, Compact, Index, steps),
        run("proposed, compact layout", Proposed, Compact, FrontToBack, coarse),
        run("exact (no M)", Exact, Compact, FrontToBack, steps),
        walk("proposed, traversal", Proposed, steps),
        walk("proposed, traversal", Proposed, coarse),
        walk("exact, traversal", Exact, steps),
    ];
    let mut baseline = None;
    let mut reference: Option<RenderOutput> = None;
    for r in runs {
        let settings = RenderSettings {
            method: r.method,
            layout: r.layout,
            order: r.order,
            steps: r.steps,
            bisection: 10,
            gpu_path: r.path,
            ..Default::default()
        };
        let mut renderer = GpuRenderer::new(ctx, spline, active, settings, &camera).expect("upload");
        renderer.render(&camera, 1).expect("warm-up frame");
        let (out, timing) = renderer.render(&camera, frames).expect("frames");
        let bytes: u64 = renderer
            .buffer_bytes()
            .iter()
            .filter(|b| b.name != "uniforms")
            .map(|b| b.bytes)
            .sum();
        let ms = timing.median_ms;
        let base = *baseline.get_or_insert(ms);
        let (fragments, missed) = if r.method == Exact && r.path == GpuPath::Raster {
            (
                exact_fragments(ctx, spline, active, &camera, &mut renderer),
                missed(reference.as_ref(), &out),
            )
        } else {
            ("-".to_string(), "-".to_string())
        };
        println!(
            "| {} | {} | {ms:.1} ({:?}, {} frames) | {:.1}x | {bytes} | {:.0} | {} | {fragments} | {missed} |",
            r.name,
            if r.method == Exact {
                "-".to_string()
            } else {
                r.steps.to_string()
            },
            timing.source,
            timing.frames_ms.len(),
            base / ms,
            bytes as f64 / active.len() as f64,
            out.hit_count()
        );
        if (r.method, r.layout, r.order, r.steps, r.path) == (Proposed, Compact, FrontToBack, steps, GpuPath::Raster) {
            reference = Some(out);
        }
        if r.method == Exact && r.path == GpuPath::Raster {
            floors(&mut renderer, &camera, frames, base);
        }
    }
}

/// `exact`'s fragments per hit pixel, front to back (this renderer) / index order.
fn exact_fragments(
    ctx: &GpuContext,
    spline: &Spline,
    active: &ActiveCells,
    camera: &Camera,
    renderer: &mut GpuRenderer,
) -> String {
    let sorted = renderer.count_fragments(camera).expect("count").expect("exact counts");
    let settings = RenderSettings {
        order: DrawOrder::Index,
        ..*renderer.settings()
    };
    let mut index = GpuRenderer::new(ctx, spline, active, settings, camera).expect("upload");
    let unsorted = index.count_fragments(camera).expect("count").expect("exact counts");
    format!("{:.2} / {:.2}", sorted.per_hit_pixel(), unsorted.per_hit_pixel())
}

/// Pixels `reference` hits that `out` does not.
fn missed(reference: Option<&RenderOutput>, out: &RenderOutput) -> String {
    match reference {
        Some(r) => (0..out.color.len())
            .filter(|&n| r.is_hit(n) && !out.is_hit(n))
            .count()
            .to_string(),
        None => "-".to_string(),
    }
}

/// Rows for the raster floors of `exact`'s draw and of the cube draws.
fn floors(renderer: &mut GpuRenderer, camera: &Camera, frames: u32, base: f64) {
    for (name, geometry) in [
        (
            "raster floor: surface boxes, indexed (exact's draw)",
            CellGeometry::SurfaceBox,
        ),
        ("raster floor: cubes, indexed (proposed's draw)", CellGeometry::Cube),
        ("raster floor: cubes, 36 vertices", CellGeometry::Cube36),
    ] {
        let timing = renderer
            .raster_floor(camera, frames, geometry)
            .expect("floor frames")
            .expect("exact has every geometry");
        let ms = timing.median_ms;
        println!(
            "| {name} | - | {ms:.1} ({:?}, {} frames) | {:.1}x | | | | | |",
            timing.source,
            timing.frames_ms.len(),
            base / ms
        );
    }
}
