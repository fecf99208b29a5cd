//! The library as a user outside the workspace's crates sees it: only the
//! public API of the root package `cellmarch`, along the path of
//! `examples/headless.rs` (fit a scene, render headless, write image and depth).

use cellmarch::field::{ActiveSearch, NoProgress, Scene, fit_scene};
use cellmarch::render::{Camera, GpuContext, GpuRenderer, RenderSettings, SparseCells, render_sparse};

#[test]
fn the_headless_path_renders_and_writes_image_and_depth_on_gpu_and_cpu() {
    let spline = fit_scene(Scene::HoleySphere, 32, &NoProgress).unwrap();
    let active = spline.active_cells(ActiveSearch::Exact, &NoProgress);
    let grid = spline.grid();
    let camera = Camera::framing(grid.min, grid.max(), 96, 96);
    let settings = RenderSettings::default();
    let cpu = render_sparse(&SparseCells::new(&active), &camera, &settings);
    assert!(cpu.hit_count() > 96 * 96 / 10, "{} pixels hit", cpu.hit_count());
    let dir = std::env::temp_dir().join(format!("cellmarch-library-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    cpu.write_png(&dir.join("cpu.png")).unwrap();
    cpu.write_depth_exr(&dir.join("cpu.exr")).unwrap();
    assert!(std::fs::metadata(dir.join("cpu.png")).unwrap().len() > 0);
    assert!(std::fs::metadata(dir.join("cpu.exr")).unwrap().len() > 0);
    match GpuContext::from_env() {
        Ok(gpu) => {
            let (frame, _) = GpuRenderer::new(&gpu, &spline, &active, settings, &camera)
                .unwrap()
                .render(&camera, 1)
                .unwrap();
            let differ = (0..frame.depth.len())
                .filter(|&i| frame.depth[i].is_finite() != cpu.depth[i].is_finite())
                .count();
            assert!(differ * 200 < frame.depth.len(), "{differ} pixels hit on one side only");
            frame.write_png(&dir.join("gpu.png")).unwrap();
        }
        Err(e) => assert!(
            std::env::var_os("CELLMARCH_REQUIRE_GPU").is_none(),
            "CELLMARCH_REQUIRE_GPU is set: {e}"
        ),
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
