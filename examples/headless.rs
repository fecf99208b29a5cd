//! Fit a built-in scene, render it headless, and write the image and its depth:
//! `cargo run --release --example headless [OUT_DIR]`.
//!
//! On the renderer `auto` takes: the GPU on a hardware adapter, the CPU where
//! the only adapter is a software rasterizer (Mesa's lavapipe) or none can run
//! the passes; both give the same surface. `CELLMARCH_RENDERER=gpu` insists on
//! the GPU. Built without the `gpu` feature (`--no-default-features`, no wgpu
//! at all) it renders on the CPU.

use std::path::PathBuf;

use cellmarch::field::{ActiveSearch, NoProgress, Scene, fit_scene};
use cellmarch::render::{Camera, RenderSettings, RendererKind, SparseCells, choose_renderer, render_sparse};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| ".".into()));
    let spline = fit_scene(Scene::HoleySphere, 64, &NoProgress)?;
    let active = spline.active_cells(ActiveSearch::Exact, &NoProgress);
    let grid = spline.grid();
    let camera = Camera::framing(grid.min, grid.max(), 256, 256);
    let settings = RenderSettings::default();
    let kind = match std::env::var("CELLMARCH_RENDERER").as_deref() {
        Ok("gpu") => RendererKind::Gpu,
        Ok("cpu") => RendererKind::Cpu,
        _ => RendererKind::Auto,
    };
    let choice = choose_renderer(kind, None)?;
    eprintln!("renderer: {}", choice.reason);
    #[cfg(feature = "gpu")]
    let frame = match &choice.gpu {
        Some(gpu) => {
            cellmarch::render::GpuRenderer::new(gpu, &spline, &active, settings, &camera)?
                .render(&camera, 1)?
                .0
        }
        None => render_sparse(&SparseCells::new(&active)?, &camera, &settings),
    };
    #[cfg(not(feature = "gpu"))]
    let frame = render_sparse(&SparseCells::new(&active)?, &camera, &settings);
    frame.write_png(&out.join("headless.png"))?;
    frame.write_depth_exr(&out.join("headless-depth.exr"))?;
    println!(
        "{} of {} pixels hit; wrote headless.png and headless-depth.exr",
        frame.hit_count(),
        frame.depth.len()
    );
    Ok(())
}
