//! Renders against closed forms: a sphere's depth, and the contract's test vectors.

mod common;

use cellmarch_field::{NoProgress, Scene};
use cellmarch_render::{Camera, CpuScene, GpuRenderer, Layout, Method, RenderOutput, RenderSettings, render_cpu};
use common::{camera, gpu, scene};

/// The analytic depth of the ball of radius 0.8 at the origin, per pixel.
fn sphere_depth(cam: &Camera) -> Vec<Option<f64>> {
    let f = cam.frame().forward;
    let mut out = Vec::new();
    for py in 0..cam.height {
        for px in 0..cam.width {
            let d = cam.ray(px, py);
            let b = cam.eye.dot(d);
            let disc = b * b - (cam.eye.length_squared() - 0.64);
            out.push((disc >= 0.0).then(|| (-b - disc.sqrt()) * d.dot(f)));
        }
    }
    out
}

fn check_sphere(out: &RenderOutput, cam: &Camera, cell: f64, what: &str) {
    let want = sphere_depth(cam);
    let mut worst: f64 = 0.0;
    let mut mismatched = 0;
    for (n, w) in want.iter().enumerate() {
        match (w, out.is_hit(n)) {
            (Some(z), true) => worst = worst.max((f64::from(out.depth[n]) - z).abs()),
            (None, false) => {}
            // Grazing rays at the silhouette may go either way.
            _ => mismatched += 1,
        }
    }
    println!(
        "{what}: worst depth error {:.2e} cells, {mismatched} silhouette pixels differ",
        worst / cell
    );
    assert!(worst < 5e-3 * cell, "{what}: depth error {worst} against cell {cell}");
    assert!(
        mismatched < out.width as usize * 2,
        "{what}: {mismatched} pixels differ in coverage"
    );
}

#[test]
fn sphere_depth_matches_the_closed_form_on_cpu_and_gpu() {
    let (spline, active) = scene(Scene::Sphere, 48);
    let cam = camera(&spline, 96, 80);
    let cell = spline.grid().h.x;
    let s = RenderSettings {
        steps: 3000,
        bisection: 20,
        ..Default::default()
    };
    check_sphere(
        &render_cpu(&CpuScene::Active(&active), &cam, &s),
        &cam,
        cell,
        "cpu proposed",
    );
    let Some(ctx) = gpu() else { return };
    for layout in [Layout::Compact, Layout::Paper] {
        let s = RenderSettings { layout, ..s };
        let (out, _) = GpuRenderer::new(&ctx, &spline, &active, s, &cam)
            .unwrap()
            .render(&cam, 1)
            .unwrap();
        check_sphere(&out, &cam, cell, &format!("gpu {layout:?}"));
    }
    let s = RenderSettings {
        method: Method::Conventional,
        ..s
    };
    let (out, _) = GpuRenderer::new(&ctx, &spline, &active, s, &cam)
        .unwrap()
        .render(&cam, 1)
        .unwrap();
    check_sphere(&out, &cam, cell, "gpu conventional");
}

#[test]
fn contract_depth_and_normals_are_reproduced() {
    let Some(c) = cellmarch_testkit::contract() else { return };
    let (spline, cam, json) = (&c.spline, c.camera, &c.json);
    let grid = *spline.grid();
    let active = spline.active_cells(cellmarch_field::ActiveSearch::Exact, &NoProgress);
    let (_, depth) = cellmarch_testkit::read_npy_f64(&c.dir.join("depth_Z.npy"));
    let (_, normals) = cellmarch_testkit::read_npy_f64(&c.dir.join("normals.npy"));
    let cell = grid.h.x;
    let s = RenderSettings {
        steps: 5000,
        bisection: 24,
        ..Default::default()
    };
    let mut outputs = vec![("cpu", render_cpu(&CpuScene::Active(&active), &cam, &s))];
    if let Some(ctx) = gpu() {
        let (out, _) = GpuRenderer::new(&ctx, spline, &active, s, &cam)
            .unwrap()
            .render(&cam, 1)
            .unwrap();
        outputs.push(("gpu", out));
    }
    let reference_hits = depth.iter().filter(|d| d.is_finite()).count();
    assert_eq!(reference_hits as u64, json["hit_pixels"].as_u64().unwrap());
    for (what, out) in outputs {
        let (mut coverage, mut worst_z, mut worst_n) = (0, 0.0f64, 0.0f64);
        for n in 0..depth.len() {
            match (depth[n].is_finite(), out.is_hit(n)) {
                (true, true) => {
                    worst_z = worst_z.max((f64::from(out.depth[n]) - depth[n]).abs());
                    let dn = (0..3)
                        .map(|a| (f64::from(out.normals[n][a]) - normals[3 * n + a]).powi(2))
                        .sum::<f64>()
                        .sqrt();
                    worst_n = worst_n.max(dn);
                }
                (false, false) => {}
                _ => coverage += 1,
            }
        }
        println!(
            "{what}: {coverage} coverage differences, depth {:.2e} cells, normal {worst_n:.2e}",
            worst_z / cell
        );
        assert!(coverage <= 2, "{what}: {coverage} pixels differ in coverage");
        assert!(worst_z < 1e-3 * cell, "{what}: depth error {worst_z}");
        assert!(worst_n < 1e-3, "{what}: normal error {worst_n}");
    }
}
