//! `cargo bench --bench depth`: what the hit depth (`DepthMode::Hit`, the
//! `frag_depth` that makes compositing with a host's meshes right) costs
//! against the cell-face depth (`DepthMode::Face`), in one run on the adapter
//! `WGPU_BACKEND` / `WGPU_ADAPTER_NAME` pick (lavapipe here).
//!
//! The holey sphere at each of `CELLMARCH_BENCH_RES` cells (default `32,128`),
//! images of `CELLMARCH_BENCH_SIZE` pixels square (default `512`); `proposed` at
//! M = 500 (front to back and in index order) and `exact`; one warm-up frame,
//! then the median of `CELLMARCH_BENCH_FRAMES` frames (default 5), from GPU
//! timestamps where the adapter has them. Prints a Markdown table.

use cellmarch::field::{ActiveSearch, NoProgress, Scene, fit_scene};
use cellmarch::render::{Camera, DepthMode, DrawOrder, GpuContext, GpuRenderer, Method, RenderSettings};

fn list(name: &str, default: &str) -> Vec<u32> {
    let text = std::env::var(name).unwrap_or_else(|_| default.to_string());
    text.split(',')
        .map(|v| {
            v.trim().parse().unwrap_or_else(|_| {
                eprintln!("bench depth: {name}={text:?}: expected numbers separated by commas");
                std::process::exit(2)
            })
        })
        .collect()
}

fn main() {
    if !cellmarch_testkit::bench_requested("depth") {
        return;
    }
    let ctx = GpuContext::from_env().unwrap_or_else(|e| {
        eprintln!("bench depth: {e}; install mesa-vulkan-drivers or set WGPU_BACKEND");
        std::process::exit(1)
    });
    let frames = list("CELLMARCH_BENCH_FRAMES", "5")[0];
    let rows = [
        (
            "proposed M=500, front to back",
            Method::Proposed,
            DrawOrder::FrontToBack,
        ),
        ("proposed M=500, index order", Method::Proposed, DrawOrder::Index),
        ("exact, front to back", Method::Exact, DrawOrder::FrontToBack),
    ];
    println!("adapter: {} ({:?})", ctx.adapter.name, ctx.adapter.backend);
    println!();
    println!("| grid | image | method | face depth | hit depth | hit / face |");
    println!("|---|---|---|---|---|---|");
    for res in list("CELLMARCH_BENCH_RES", "32,128") {
        let spline = fit_scene(Scene::HoleySphere, res, &NoProgress).expect("the scene fits");
        let active = spline.active_cells(ActiveSearch::Exact, &NoProgress);
        for size in list("CELLMARCH_BENCH_SIZE", "512") {
            let g = spline.grid();
            let camera = Camera::framing(g.min, g.max(), size, size);
            for (name, method, order) in rows {
                let ms = |depth| {
                    let settings = RenderSettings {
                        method,
                        order,
                        depth,
                        ..RenderSettings::default()
                    };
                    let mut r = GpuRenderer::new(&ctx, &spline, &active, settings, &camera).expect("a renderer");
                    r.render(&camera, 1).expect("a warm-up frame");
                    r.render(&camera, frames).expect("frames").1
                };
                let (face, hit) = (ms(DepthMode::Face), ms(DepthMode::Hit));
                println!(
                    "| {res}^3 | {size}^2 | {name} | {:.1} ms | {:.1} ms | {:.2}x |",
                    face.median_ms,
                    hit.median_ms,
                    hit.median_ms / face.median_ms
                );
            }
        }
    }
}
