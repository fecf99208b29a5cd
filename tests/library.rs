//! The library as a user outside the workspace's crates sees it: only the
//! public API of the root package `cellmarch`, along the paths of
//! `examples/headless.rs` (fit a scene, render headless, write image and
//! depth) and `examples/fit_scan.rs` (read a mesh file, fit it, save and load
//! the field). The path of `examples/embed.rs` (drawing into a host's pass
//! with its depth buffer) is `tests/compositing.rs`.

use std::fmt::Write as _;

use cellmarch::field::{
    ActiveSearch, NoProgress, Scan, ScanFitOptions, Scene, fit_scan, fit_scene, io, surface_distances,
};
use cellmarch::render::{Camera, GpuRenderer, RenderSettings, SparseCells, render_sparse};

#[test]
fn the_headless_path_renders_and_writes_image_and_depth_on_gpu_and_cpu() {
    let spline = fit_scene(Scene::HoleySphere, 32, &NoProgress).unwrap();
    let active = spline.active_cells(ActiveSearch::Exact, &NoProgress);
    let grid = spline.grid();
    let camera = Camera::framing(grid.min, grid.max(), 96, 96);
    let settings = RenderSettings::default();
    let cpu = render_sparse(&SparseCells::new(&active).unwrap(), &camera, &settings);
    assert!(cpu.hit_count() > 96 * 96 / 10, "{} pixels hit", cpu.hit_count());
    let dir = std::env::temp_dir().join(format!("cellmarch-library-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    cpu.write_png(&dir.join("cpu.png")).unwrap();
    cpu.write_depth_exr(&dir.join("cpu.exr")).unwrap();
    assert!(std::fs::metadata(dir.join("cpu.png")).unwrap().len() > 0);
    assert!(std::fs::metadata(dir.join("cpu.exr")).unwrap().len() > 0);
    if let Some(gpu) = cellmarch_testkit::gpu() {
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
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_scan_path_reads_a_mesh_fits_it_and_saves_a_field_that_loads_back() {
    let dir = std::env::temp_dir().join(format!("cellmarch-library-scan-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // A host's mesh file: a sphere of radius 0.5 written as OBJ.
    let sphere = Scan::uv_sphere(0.5, 16, 32);
    let mut obj = String::new();
    for p in sphere.positions() {
        writeln!(obj, "v {} {} {}", p.x, p.y, p.z).unwrap();
    }
    for t in sphere.triangles() {
        writeln!(obj, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1).unwrap();
    }
    let (mesh, field) = (dir.join("sphere.obj"), dir.join("sphere.cmf"));
    std::fs::write(&mesh, obj).unwrap();
    let scan = io::read_scan(&mesh).unwrap();
    assert_eq!(scan.triangles().len(), sphere.triangles().len());
    let grid = scan.domain(32).unwrap();
    let (spline, _) = fit_scan(&scan, grid, &ScanFitOptions::default(), &NoProgress).unwrap();
    io::save_cmf(&spline, &field).unwrap();
    let loaded = io::load_cmf(&field).unwrap();
    assert_eq!(loaded, spline);
    let d = surface_distances(&loaded, scan.positions(), 4.0);
    assert!(d.median < 0.05 && d.missed == 0, "{d:?}");
    assert!(!loaded.active_cells(ActiveSearch::Exact, &NoProgress).is_empty());
    std::fs::remove_dir_all(&dir).unwrap();
}
