//! `cargo bench --bench cpu`: the fast CPU renderer (`render_sparse`, `exact`,
//! depth and normals) on the holey sphere (criterion), against lavapipe's
//! `exact` render of the same scene and image in the same run.
//!
//! `CELLMARCH_CPU_RES` (default "32 128 512") grids, each at
//! `CELLMARCH_CPU_SIZE` (default "512 1024") pixels square; the lavapipe rows
//! need `WGPU_BACKEND` (skipped with a note where no adapter is found).

use cellmarch::field::{ActiveSearch, NoProgress, Scene, fit_scene};
use cellmarch::render::{Camera, GpuContext, GpuRenderer, Method, RenderSettings, SparseCells, render_sparse};
use criterion::{Criterion, criterion_group};

fn list(name: &str, default: &str) -> Vec<u32> {
    std::env::var(name)
        .unwrap_or_else(|_| default.into())
        .split_whitespace()
        .filter_map(|s| s.parse().ok())
        .collect()
}

fn bench_cpu(c: &mut Criterion) {
    let settings = RenderSettings {
        method: Method::Exact,
        ..Default::default()
    };
    let gpu = GpuContext::from_env()
        .map_err(|e| println!("no lavapipe rows: {e}"))
        .ok();
    let mut group = c.benchmark_group("holey_sphere_exact");
    group.sample_size(10);
    for res in list("CELLMARCH_CPU_RES", "32 128 512") {
        let spline = fit_scene(Scene::HoleySphere, res, &NoProgress).expect("the scene fits");
        let active = spline.active_cells(ActiveSearch::Exact, &NoProgress);
        let sparse = SparseCells::new(&active).expect("the sparse cells fit in memory");
        let g = spline.grid();
        println!(
            "{res}^3: {} active cells in {} bricks, {:.1} MB",
            active.len(),
            sparse.occupied_bricks(),
            sparse.bytes() as f64 / 1e6
        );
        for size in list("CELLMARCH_CPU_SIZE", "512 1024") {
            let camera = Camera::framing(g.min, g.max(), size, size);
            let hits = render_sparse(&sparse, &camera, &settings).hit_count();
            println!("{res}^3 at {size}x{size}: {hits} pixels hit");
            group.bench_function(format!("cpu/{res}/{size}"), |b| {
                b.iter(|| render_sparse(&sparse, &camera, &settings))
            });
            let Some(ctx) = &gpu else { continue };
            match GpuRenderer::new(ctx, &spline, &active, settings, &camera) {
                Ok(mut renderer) => {
                    group.bench_function(format!("lavapipe/{res}/{size}"), |b| {
                        b.iter(|| renderer.render(&camera, 1).expect("a frame"))
                    });
                }
                Err(e) => println!("lavapipe/{res}/{size}: {e}"),
            }
        }
    }
    group.finish();
}

criterion_group!(benches, bench_cpu);

fn main() {
    cellmarch_testkit::criterion_main("cpu", benches);
}
