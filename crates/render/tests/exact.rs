//! The `exact` method where a fixed step fails: thin sheets, grazing rays, and
//! roots exactly on cell faces (CPU, and lavapipe in CI).

mod common;

use cellmarch_field::{ActiveSearch, Closure, Grid, NoProgress, Spline, fit_closure};
use cellmarch_render::{
    Camera, CpuScene, GpuRenderer, Method, RenderOutput, RenderSettings, SparseCells, render_cpu, render_sparse,
};
use common::{Shell, camera, gpu, scene};
use glam::DVec3;

/// The half-space x < x0, positive inside (a plane, exact in the spline).
struct Plane {
    x0: f64,
}

impl Closure for Plane {
    fn eval(&self, x: DVec3) -> f64 {
        self.x0 - x.x
    }
    fn lipschitz(&self) -> f64 {
        1.0
    }
}

fn settings(method: Method, steps: u32) -> RenderSettings {
    RenderSettings {
        method,
        steps,
        bisection: 20,
        ..Default::default()
    }
}

/// Pixels `reference` hits that `other` does not.
fn missing(reference: &RenderOutput, other: &RenderOutput) -> usize {
    (0..reference.depth.len())
        .filter(|&n| reference.is_hit(n) && !other.is_hit(n))
        .count()
}

#[test]
fn a_thin_shell_has_no_missing_pixels_with_exact_where_proposed_at_m_50_misses() {
    let grid = Grid::cubic(64, DVec3::splat(-1.0), DVec3::splat(1.0)).unwrap();
    let shell = Shell {
        thickness: 0.6 * grid.h.x,
    };
    let spline = fit_closure(&shell, grid, &NoProgress).unwrap();
    let active = spline.active_cells(ActiveSearch::Exact, &NoProgress);
    let cam = Camera::framing(grid.min, grid.max(), 96, 96);
    let scene = CpuScene::Active(&active);
    // The reference: a march at steps of 1/500 of a cell.
    let reference = render_cpu(&scene, &cam, &settings(Method::Proposed, 64 * 500 * 2));
    assert!(
        reference.hit_count() > 500,
        "the shell is visible: {}",
        reference.hit_count()
    );
    let exact = render_cpu(&scene, &cam, &settings(Method::Exact, 500));
    assert_eq!(missing(&reference, &exact), 0, "exact (CPU) misses pixels");
    let coarse = render_cpu(&scene, &cam, &settings(Method::Proposed, 50));
    let coarse_missing = missing(&reference, &coarse);
    println!(
        "reference {} hits; exact misses 0; proposed at M = 50 misses {coarse_missing}",
        reference.hit_count()
    );
    assert!(
        coarse_missing > reference.hit_count() / 20,
        "proposed at M = 50 misses only {coarse_missing}"
    );
    let Some(ctx) = gpu() else { return };
    for (method, steps) in [(Method::Exact, 500), (Method::Proposed, 50)] {
        let s = settings(method, steps);
        let (g, _) = GpuRenderer::new(&ctx, &spline, &active, s, &cam)
            .unwrap()
            .render(&cam, 1)
            .unwrap();
        let m = missing(&reference, &g);
        println!("GPU {method:?}: {m} missing");
        match method {
            Method::Exact => assert_eq!(m, 0, "exact (GPU) misses pixels"),
            _ => assert!(m > reference.hit_count() / 20, "GPU proposed at M = 50 misses only {m}"),
        }
    }
}

/// Renders the plane x = x0 with `exact` on the CPU and, where there is one, the
/// GPU, and checks every ray that crosses the plane inside the domain hits it
/// at the right depth.
fn plane_is_whole(spline: &Spline, x0: f64, cam: &Camera) {
    let grid = spline.grid();
    let active = spline.active_cells(ActiveSearch::Exact, &NoProgress);
    let s = settings(Method::Exact, 500);
    let mut outputs = vec![("cpu", render_cpu(&CpuScene::Active(&active), cam, &s))];
    if let Some(ctx) = gpu() {
        let (g, _) = GpuRenderer::new(&ctx, spline, &active, s, cam)
            .unwrap()
            .render(cam, 1)
            .unwrap();
        outputs.push(("gpu", g));
    }
    let frame = cam.frame();
    let (lo, hi) = (grid.min, grid.max());
    for (name, out) in outputs {
        let (mut expected, mut holes, mut wrong_depth) = (0, 0, 0);
        for y in 0..cam.height {
            for x in 0..cam.width {
                let d = cam.ray(x, y);
                let t = (x0 - cam.eye.x) / d.x;
                let p = cam.eye + d * t;
                // Well inside the domain's face, so the ray certainly crosses inside it.
                let margin = grid.h * 0.5;
                let inside = t > 0.0 && (1..3).all(|k| p[k] > lo[k] + margin[k] && p[k] < hi[k] - margin[k]);
                if !inside {
                    continue;
                }
                expected += 1;
                let n = (y * cam.width + x) as usize;
                if !out.is_hit(n) {
                    holes += 1;
                } else if (f64::from(out.depth[n]) - t * d.dot(frame.forward)).abs() > 1e-3 * grid.h.x {
                    wrong_depth += 1;
                }
            }
        }
        assert!(expected > 800, "{name}: the plane is in view ({expected})");
        assert_eq!((holes, wrong_depth), (0, 0), "{name}: of {expected} rays");
    }
}

#[test]
fn a_plane_on_cell_faces_has_no_cracks_even_for_grazing_rays() {
    let grid = Grid::cubic(16, DVec3::splat(-1.0), DVec3::splat(1.0)).unwrap();
    // x0 on a cell face (-1 + k h): the plane's zero lies exactly on the face
    // between cells k - 1 and k along x; several k, for the ways f32 rounds.
    for k in [4.0, 6.0, 9.0, 11.0] {
        let x0 = -1.0 + k * grid.h.x;
        let spline = fit_closure(&Plane { x0 }, grid, &NoProgress).unwrap();
        let target = DVec3::new(x0, 0.0, 0.0);
        // Looking at the plane from outside (x > x0) along the grid's axes and a
        // diagonal, then from just off the plane almost along it (grazing rays: the
        // image's middle rows meet the plane at well under a degree).
        let views = [
            (target + DVec3::X * 4.0, target, DVec3::Y, 35.0),
            (target + DVec3::new(1.0, 1.0, 1.0) * 2.5, target, DVec3::X, 35.0),
            (
                DVec3::new(x0 + 0.03, 0.1, 1.9),
                DVec3::new(x0 - 0.03, 0.0, -1.0),
                DVec3::X,
                4.0,
            ),
        ];
        for (eye, target, up, fov_degrees) in views {
            let cam = Camera {
                eye,
                target,
                up,
                fov_degrees,
                width: 64,
                height: 64,
                host: None,
                pixel_offset: [0.0; 2],
            };
            plane_is_whole(&spline, x0, &cam);
        }
    }
}

#[test]
fn fragments_per_hit_pixel_are_counted_and_front_to_back_needs_fewer() {
    let Some(ctx) = gpu() else { return };
    let (spline, active) = common::scene(cellmarch_field::Scene::HoleySphere, 32);
    let cam = common::camera(&spline, 128, 128);
    let mut per_order = Vec::new();
    for order in [
        cellmarch_render::DrawOrder::FrontToBack,
        cellmarch_render::DrawOrder::Index,
    ] {
        let s = RenderSettings {
            method: Method::Exact,
            order,
            // Fragments are the raster path's.
            gpu_path: cellmarch_render::GpuPath::Raster,
            ..Default::default()
        };
        let mut r = GpuRenderer::new(&ctx, &spline, &active, s, &cam).unwrap();
        let (out, _) = r.render(&cam, 1).unwrap();
        let count = r.count_fragments(&cam).unwrap().expect("exact counts");
        println!("{order:?}: {count:?}, {:.2} per hit pixel", count.per_hit_pixel());
        assert_eq!(
            count.hit_pixels,
            out.hit_count() as u64,
            "the counting pass finds the same hits"
        );
        assert!(count.fragments >= count.hit_pixels);
        per_order.push(count.per_hit_pixel());
    }
    assert!(
        per_order[0] < per_order[1],
        "front to back runs fewer fragments: {per_order:?}"
    );
    // A perfect front-to-back order runs exactly the surface boxes each ray enters
    // up to its hit: the sort by cell centre comes within a few percent of that.
    let least = least_fragments(&active, &cam);
    let sorted = per_order[0];
    assert!(
        sorted >= 0.98 * least && sorted <= 1.1 * least,
        "front to back {sorted:.3} per hit pixel, the least possible {least:.3}"
    );
    assert!(
        sorted < 2.5,
        "surface boxes keep the fragments near one per hit pixel: {sorted:.3}"
    );
    let proposed = RenderSettings::default();
    let mut r = GpuRenderer::new(&ctx, &spline, &active, proposed, &cam).unwrap();
    assert_eq!(r.count_fragments(&cam).unwrap(), None, "only exact counts");
}

/// Per hit pixel, the surface boxes that the pixel's ray enters before its hit
/// (CPU, `exact`): the fragments that any draw order must run.
fn least_fragments(active: &cellmarch_field::ActiveCells, cam: &Camera) -> f64 {
    let g = active.grid();
    let o = cam.eye - g.min;
    let solver = cellmarch_render::SegmentSolver::Exact {
        tolerance: cellmarch_render::exact::DEFAULT_TOLERANCE,
    };
    let (mut entered, mut hits) = (0usize, 0usize);
    for py in 0..cam.height {
        for px in 0..cam.width {
            let d = cam.ray(px, py);
            let hit = cellmarch_render::trace_active(active, o, d, cellmarch_render::WHOLE_RAY, solver).map(|h| h.t);
            hits += usize::from(hit.is_some());
            let t_hit = hit.unwrap_or(f64::INFINITY);
            cellmarch_render::visit_cells(g, o, d, cellmarch_render::WHOLE_RAY, |cell, t0, _| {
                if t0 > t_hit {
                    return true;
                }
                let Some(b) = active.find(cell).and_then(|n| active.cells()[n].surface_box()) else {
                    return false;
                };
                let lo = DVec3::from_array(cell.map(f64::from));
                let (a, z) = ((lo + b.lo()) * g.h - o, (lo + b.hi()) * g.h - o);
                let (near, far) = ((a / d).min(z / d), (a / d).max(z / d));
                if near.max_element() <= far.min_element().min(t_hit) {
                    entered += 1;
                }
                false
            });
        }
    }
    entered as f64 / hits.max(1) as f64
}

/// Cells smaller than a pixel (512^3 at 64 and 128 pixels): a ray that passes a
/// thousandth of a cell inside a cell's edge, with its root there, is still
/// found. Before the boxes were dilated by a sixteenth of a pixel the
/// rasterizer's sub-pixel snapping dropped such pixels (2 of 640 on the sphere,
/// 3 of 1690 on the torus), and before each fragment took its pixel's ray from
/// the eye (not from the interpolated face position) rounding far from the
/// origin moved the ray across such an edge.
#[test]
fn cells_smaller_than_a_pixel_leave_no_pixel_out() {
    let Some(ctx) = gpu() else { return };
    for (which, size) in [
        (cellmarch_field::Scene::Sphere, 64),
        (cellmarch_field::Scene::Torus, 128),
    ] {
        let (spline, active) = scene(which, 512);
        let cam = camera(&spline, size, size);
        let sparse = SparseCells::new(&active).unwrap();
        for method in [Method::Exact, Method::Proposed] {
            let s = settings(method, 20000);
            let (g, _) = GpuRenderer::new(&ctx, &spline, &active, s, &cam)
                .unwrap()
                .render(&cam, 1)
                .unwrap();
            let c = render_sparse(&sparse, &cam, &s);
            assert!(c.hit_count() > 300, "{which:?}: the surface is in view");
            assert_eq!(missing(&c, &g), 0, "{which:?} {method:?}: pixels the CPU hits");
            assert_eq!(missing(&g, &c), 0, "{which:?} {method:?}: pixels only the GPU hits");
        }
    }
}
