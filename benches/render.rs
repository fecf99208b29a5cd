//! `cargo bench --bench render`: the paper's two methods in one run, on the
//! adapter `WGPU_BACKEND` / `WGPU_ADAPTER_NAME` pick (lavapipe here).
//!
//! The holey sphere at `CELLMARCH_BENCH_RES` cells (default 32), an image of
//! `CELLMARCH_BENCH_SIZE` pixels square (default 512), M = `CELLMARCH_BENCH_STEPS`
//! (default 5000; `proposed` also at M / 10), 10 bisections, and `exact` (no M).
//! Each method renders one warm-up frame, then
//! `CELLMARCH_BENCH_FRAMES` frames (default 3); the
//! table gives the median frame time from GPU timestamps where the adapter has them.

use cellmarch::field::{ActiveSearch, NoProgress, Scene, fit_scene};
use cellmarch::render::{Camera, DrawOrder, GpuContext, GpuRenderer, Layout, Method, RenderSettings};

fn var(name: &str, default: u32) -> u32 {
    std::env::var(name).ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}

fn main() {
    // `cargo test --all-targets` runs bench targets without `--bench`: build-check only.
    if !std::env::args().any(|a| a == "--bench") {
        println!("render bench: run it with `cargo bench --bench render`");
        return;
    }
    let (res, size, steps) = (
        var("CELLMARCH_BENCH_RES", 32),
        var("CELLMARCH_BENCH_SIZE", 512),
        var("CELLMARCH_BENCH_STEPS", 5000),
    );
    let frames = var("CELLMARCH_BENCH_FRAMES", 3);
    let ctx = match GpuContext::from_env() {
        Ok(ctx) => ctx,
        Err(e) => {
            eprintln!("bench render: {e}; install mesa-vulkan-drivers or set WGPU_BACKEND");
            std::process::exit(1);
        }
    };
    let spline = fit_scene(Scene::HoleySphere, res, &NoProgress).expect("the scene fits");
    let active = spline.active_cells(ActiveSearch::Exact, &NoProgress);
    let g = spline.grid();
    let camera = Camera::framing(g.min, g.max(), size, size);
    println!(
        "holey sphere, {res}^3 cells ({} active), {size}x{size}, M = {steps}, adapter {} ({:?})\n",
        active.len(),
        ctx.adapter.name,
        ctx.adapter.backend
    );
    println!("| method | M | frame ms (median) | speed-up | device bytes | bytes per active cell | hit pixels |");
    println!("|---|---|---|---|---|---|---|");
    // (name, method, layout, order, M): M / 10 shows `proposed` at a coarser step.
    let coarse = (steps / 10).max(1);
    let runs = [
        (
            "conventional",
            Method::Conventional,
            Layout::Compact,
            DrawOrder::FrontToBack,
            steps,
        ),
        (
            "proposed, paper layout",
            Method::Proposed,
            Layout::Paper,
            DrawOrder::FrontToBack,
            steps,
        ),
        (
            "proposed, compact layout",
            Method::Proposed,
            Layout::Compact,
            DrawOrder::FrontToBack,
            steps,
        ),
        (
            "proposed, compact, index order",
            Method::Proposed,
            Layout::Compact,
            DrawOrder::Index,
            steps,
        ),
        (
            "proposed, compact layout",
            Method::Proposed,
            Layout::Compact,
            DrawOrder::FrontToBack,
            coarse,
        ),
        (
            "exact (no M)",
            Method::Exact,
            Layout::Compact,
            DrawOrder::FrontToBack,
            steps,
        ),
    ];
    let mut baseline = None;
    for (name, method, layout, order, steps) in runs {
        let settings = RenderSettings {
            method,
            layout,
            order,
            steps,
            bisection: 10,
            ..Default::default()
        };
        let mut renderer = GpuRenderer::new(&ctx, &spline, &active, settings, &camera).expect("upload");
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
        println!(
            "| {name} | {} | {ms:.1} ({:?}, {} frames) | {:.1}x | {bytes} | {:.0} | {} |",
            if method == Method::Exact {
                "-".to_string()
            } else {
                steps.to_string()
            },
            timing.source,
            timing.frames_ms.len(),
            base / ms,
            bytes as f64 / active.len() as f64,
            out.hit_count()
        );
    }
}
