//! The GPU traversal (`GpuPath::Traversal`) against the CPU sparse traversal
//! (`render_sparse`), which runs the same algorithm in f64: the same hit pixels
//! on every built-in scene, from outside and inside the domain, for `exact` and
//! `proposed`; f16 coefficients against f32; random fields; no cracks far from
//! the grid's min corner. Without a GPU adapter these tests return at once
//! (with `CELLMARCH_REQUIRE_GPU=1` they fail instead).

mod common;

use cellmarch_field::{ActiveSearch, Closure, Grid, NoProgress, Scene, fit_closure};
use cellmarch_render::{
    Camera, GpuContext, GpuPath, GpuRenderer, Method, Precision, RenderOutput, RenderSettings, SparseCells,
    render_sparse,
};
use common::{Difference, camera, cameras, compare, gpu, scene};
use glam::DVec3;

const SCENES: [(Scene, u32); 4] = [
    (Scene::HoleySphere, 32),
    (Scene::Sphere, 24),
    (Scene::Torus, 24),
    (Scene::Gyroid, 24),
];

fn settings(method: Method, precision: Precision) -> RenderSettings {
    RenderSettings {
        method,
        steps: 400,
        bisection: 20,
        gpu_path: GpuPath::Traversal,
        precision,
        ..Default::default()
    }
}

fn traverse(
    ctx: &GpuContext,
    spline: &cellmarch_field::Spline,
    active: &cellmarch_field::ActiveCells,
    s: RenderSettings,
    cam: &Camera,
) -> RenderOutput {
    let mut renderer = GpuRenderer::new(ctx, spline, active, s, cam).unwrap();
    assert!(
        renderer.store_report().is_some(),
        "the traversal ran, not the raster path"
    );
    renderer.render(cam, 1).unwrap().0
}

/// The depth tolerance of f32 against f64, in world units, for a view whose
/// farthest hit is `depth` away and cells of edge `h`: both find the root to
/// `exact`'s tolerance (1e-5 cells) or the march's bisection, and f32 rounds
/// each distance along the ray (6e-8 of it) and each cell-local position (6e-8
/// of a cell) a few times, so 1e-4 cells plus 8 roundings of the depth, for
/// 99 % of the pixels. The rest include grazing rays, where a root moves by
/// the rounding of f over its slope along the ray: 0.01 cells for every pixel.
fn depth_tolerance(h: f64, depth: f64) -> (f64, f64) {
    (1e-4 * h + 8.0 * 6e-8 * depth, 1e-2 * h + 8.0 * 6e-8 * depth)
}

fn farthest(out: &RenderOutput) -> f64 {
    out.depth
        .iter()
        .filter(|d| d.is_finite())
        .fold(0.0f64, |m, &d| m.max(f64::from(d)))
}

/// Same hit pixels but for a few grazing silhouette pixels (where a double
/// root's sign in f32 and f64 may differ), depths within the tolerance.
fn assert_same_hits(what: &str, reference: &RenderOutput, d: &Difference, h: f64) {
    assert!(reference.hit_count() > 50, "{what}: the surface is in view");
    assert_eq!(d.interior, 0, "{what}: {d:?}");
    assert!(d.silhouette <= reference.hit_count() / 500 + 2, "{what}: {d:?}");
    let (p99, max) = depth_tolerance(h, farthest(reference));
    assert!(
        d.p99_depth < p99 && d.max_depth < max,
        "{what}: {d:?}, tolerance {p99}, {max}"
    );
}

#[test]
fn the_traversal_finds_the_cpu_sparse_traversals_hits_on_every_scene() {
    let Some(ctx) = gpu() else { return };
    for (kind, res) in SCENES {
        let (spline, active) = scene(kind, res);
        let sparse = SparseCells::new(&active).unwrap();
        let h = spline.grid().h.min_element();
        for method in [Method::Exact, Method::Proposed] {
            let s = settings(method, Precision::F32);
            for (n, cam) in cameras(&spline).iter().enumerate() {
                let cpu = render_sparse(&sparse, cam, &s);
                let gpu = traverse(&ctx, &spline, &active, s, cam);
                let d = compare(&cpu, &gpu);
                println!("{kind:?} {method:?} camera {n}: {d:?}");
                assert_same_hits(&format!("{kind:?} {method:?} camera {n}"), &cpu, &d, h);
            }
        }
    }
}

#[test]
fn f16_coefficients_move_the_surface_by_a_small_fraction_of_a_cell() {
    let Some(ctx) = gpu() else { return };
    for (kind, res) in SCENES {
        let (spline, active) = scene(kind, res);
        let cam = camera(&spline, 96, 80);
        let full = traverse(&ctx, &spline, &active, settings(Method::Exact, Precision::F32), &cam);
        let half = traverse(&ctx, &spline, &active, settings(Method::Exact, Precision::F16), &cam);
        let d = compare(&full, &half);
        println!("{kind:?}: {d:?}");
        let h = spline.grid().h.min_element();
        assert_eq!(d.interior, 0, "{kind:?}: {d:?}");
        assert!(d.silhouette <= full.hit_count() / 100, "{kind:?}: {d:?}");
        assert!(d.p99_depth < 0.01 * h, "{kind:?}: {d:?}");
    }
}

/// The f32 store takes at most 64 bytes per active cell, the f16 one 32, every table included.
#[test]
fn the_store_stays_within_its_bytes_per_active_cell() {
    let Some(ctx) = gpu() else { return };
    let (spline, active) = scene(Scene::HoleySphere, 128);
    let cam = camera(&spline, 64, 64);
    for (precision, most) in [(Precision::F32, 64.0), (Precision::F16, 32.0)] {
        let r = GpuRenderer::new(&ctx, &spline, &active, settings(Method::Exact, precision), &cam).unwrap();
        let report = r.store_report().unwrap();
        println!(
            "{precision:?}: {report:?} {} bytes per active cell",
            report.bytes_per_active_cell()
        );
        assert!(report.bytes_per_active_cell() <= most, "{precision:?}: {report:?}");
        let max = ctx.max_binding().min(ctx.max_buffer());
        assert!(report.binding_bytes.iter().all(|&b| b <= max));
    }
}

/// Balls of a few cells over a grid of many bricks: most rays jump over cubes of empty bricks.
struct Balls(Vec<(DVec3, f64)>);

impl Closure for Balls {
    fn eval(&self, x: DVec3) -> f64 {
        self.0
            .iter()
            .map(|&(c, r)| r - (x - c).length())
            .fold(f64::NEG_INFINITY, f64::max)
    }
    fn lipschitz(&self) -> f64 {
        1.0
    }
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(10))]
    /// Random balls on a grid of partial bricks, seen from random eyes (inside
    /// the domain too), along the axes too: the CPU sparse traversal's hits.
    #[test]
    fn random_fields_render_as_the_cpu_sparse_traversal_renders_them(
        balls in proptest::collection::vec((proptest::array::uniform3(0.1f64..0.9), 1.5f64..6.0), 1..6),
        from in proptest::array::uniform3(-0.5f64..1.5),
        axis in 0usize..4,
        method in proptest::sample::select(vec![Method::Exact, Method::Proposed]),
    ) {
        let Some(ctx) = gpu() else { return Ok(()) };
        let size = DVec3::new(45.0, 30.0, 37.0);
        let grid = Grid::new([45, 30, 37], DVec3::ZERO, size).unwrap();
        let balls = Balls(balls.iter().map(|&(c, r)| (DVec3::from_array(c) * size, r)).collect());
        let spline = fit_closure(&balls, grid, &NoProgress).unwrap();
        let active = spline.active_cells(ActiveSearch::Exact, &NoProgress);
        let target = balls.0[0].0;
        let mut eye = DVec3::from_array(from) * size;
        if axis < 3 {
            // Look along an axis: the eye on the target's line.
            for a in 0..3 {
                if a != axis {
                    eye[a] = target[a];
                }
            }
        }
        proptest::prop_assume!((eye - target).length() > 1.0);
        let up = if axis == 1 { DVec3::Z } else { DVec3::Y };
        let cam = Camera { eye, target, up, fov_degrees: 50.0, width: 40, height: 32, host: None,
            pixel_offset: [0.0; 2] };
        let s = settings(method, Precision::F32);
        let cpu = render_sparse(&SparseCells::new(&active).unwrap(), &cam, &s);
        let gpu = traverse(&ctx, &spline, &active, s, &cam);
        let d = compare(&cpu, &gpu);
        proptest::prop_assert_eq!(d.interior, 0, "{:?}", d);
        proptest::prop_assert!(d.silhouette <= cpu.hit_count() / 200 + 2, "{:?}", d);
        let (p99, max) = depth_tolerance(1.0, farthest(&cpu));
        proptest::prop_assert!(d.p99_depth < p99 && d.max_depth < max, "{:?}", d);
    }
}

/// A plane z = z0 through a grid 2048 cells long (as far from the grid's min
/// corner as the far side of a 2048^3 grid), crossing cell faces, edges and
/// corners, seen grazing from the far end: every pixel whose ray meets the
/// plane inside the domain hits it, at its depth, on both GPU paths.
#[test]
fn no_cracks_open_2048_cells_from_the_grids_corner() {
    let Some(ctx) = gpu() else { return };
    struct Plane;
    impl Closure for Plane {
        fn eval(&self, x: DVec3) -> f64 {
            // Through cell edges: x + z = 2044 runs along cell edges.
            (2044.0 - x.x - x.z) / std::f64::consts::SQRT_2
        }
        fn lipschitz(&self) -> f64 {
            1.0
        }
    }
    let grid = Grid::new([2048, 4, 8], DVec3::ZERO, DVec3::new(2048.0, 4.0, 8.0)).unwrap();
    let spline = fit_closure(&Plane, grid, &NoProgress).unwrap();
    let active = spline.active_cells(ActiveSearch::Exact, &NoProgress);
    let cam = Camera {
        eye: DVec3::new(2047.3, 2.0, 7.5),
        target: DVec3::new(2040.0, 2.0, 4.0),
        up: DVec3::Y,
        fov_degrees: 70.0,
        width: 64,
        height: 64,
        host: None,
        pixel_offset: [0.0; 2],
    };
    for gpu_path in [GpuPath::Traversal, GpuPath::Raster] {
        for method in [Method::Exact, Method::Proposed] {
            let s = RenderSettings {
                gpu_path,
                steps: 200_000,
                ..settings(method, Precision::F32)
            };
            let (out, _) = GpuRenderer::new(&ctx, &spline, &active, s, &cam)
                .unwrap()
                .render(&cam, 1)
                .unwrap();
            let rays = cam.pixel_rays();
            let (mut expected, mut missed, mut worst) = (0, 0, 0.0f64);
            for y in 0..cam.height {
                for x in 0..cam.width {
                    let d = rays.ray(x, y);
                    // Where the ray meets x + z = 2044.
                    let t = (2044.0 - cam.eye.x - cam.eye.z) / (d.x + d.z);
                    let p = cam.eye + d * t;
                    let inside = t > 0.0 && (0..3).all(|a| p[a] > 1e-3 && p[a] < grid.max()[a] - 1e-3);
                    let n = (y * cam.width + x) as usize;
                    if !inside {
                        continue;
                    }
                    expected += 1;
                    if !out.is_hit(n) {
                        missed += 1;
                        continue;
                    }
                    let depth = (p - cam.eye).dot(cam.frame().forward);
                    worst = worst.max((f64::from(out.depth[n]) - depth).abs());
                }
            }
            println!("{gpu_path:?} {method:?}: {expected} pixels on the plane, {missed} missed, depth error {worst}");
            assert!(expected > 1000, "the plane is in view");
            assert_eq!(missed, 0, "{gpu_path:?} {method:?}: cracks");
            assert!(worst < 1e-3, "{gpu_path:?} {method:?}: depth error {worst}");
        }
    }
}

/// The store split over bindings of 64 KiB (a power of two of words each)
/// renders bit for bit as in one; a new isovalue's cells go into the same
/// renderer and render as a renderer made for them.
#[test]
fn a_store_split_over_several_bindings_renders_as_in_one_and_takes_new_cells() {
    let Some(ctx) = gpu() else { return };
    let binding = 64 * 1024;
    let Some(small) = common::gpu_with_binding_size(binding) else {
        return;
    };
    let (spline, active) = scene(Scene::HoleySphere, 32);
    let cam = camera(&spline, 96, 80);
    for method in [Method::Proposed, Method::Exact] {
        let s = settings(method, Precision::F32);
        let mut split = GpuRenderer::new(&small, &spline, &active, s, &cam).unwrap();
        let report = split.store_report().unwrap();
        assert!(report.binding_bytes.len() >= 3, "{method:?}: {report:?}");
        assert!(
            report.binding_bytes.iter().all(|&b| b <= binding),
            "{method:?}: {report:?}"
        );
        let whole = traverse(&ctx, &spline, &active, s, &cam);
        let (parts, _) = split.render(&cam, 1).unwrap();
        assert!(whole.hit_count() > 300);
        assert_eq!(whole.color, parts.color, "{method:?}");
        assert_eq!(whole.depth, parts.depth, "{method:?}");
        let level = spline.level_set(0.2);
        let fewer = level.active_cells(ActiveSearch::Exact, &NoProgress);
        split.set_active_cells(&fewer, &cam).unwrap();
        let (c, _) = split.render(&cam, 1).unwrap();
        let reference = traverse(&ctx, &level, &fewer, s, &cam);
        assert_ne!(c.hit_count(), whole.hit_count(), "{method:?}: another surface");
        assert_eq!(c.color, reference.color, "{method:?} after new cells");
    }
}

/// A store beyond the device's bindings is one clear error, not a panic.
#[test]
fn a_store_over_the_devices_bindings_is_refused_clearly() {
    let Some(small) = common::gpu_with_binding_size(4096) else {
        return;
    };
    let (spline, active) = scene(Scene::HoleySphere, 64);
    let cam = camera(&spline, 32, 32);
    let err = match GpuRenderer::new(&small, &spline, &active, settings(Method::Exact, Precision::F32), &cam) {
        Err(e) => e.to_string(),
        Ok(_) => panic!("the store needs more than the device's bindings of 4 KiB"),
    };
    assert!(
        err.contains("traversal's store") && err.contains("storage bindings"),
        "{err}"
    );
}

/// 4096 x 4096 x 300 cells (more than 2^32): the ball's cells lie past 2^32 in
/// linear order, which the traversal never forms (it indexes bricks, and cells
/// within a brick); it renders them as the CPU sparse traversal does.
#[test]
fn a_grid_of_more_than_2_to_the_32_cells_traverses_as_on_the_cpu() {
    let Some(ctx) = gpu() else { return };
    let grid = Grid::new([4096, 4096, 300], DVec3::ZERO, DVec3::new(4096.0, 4096.0, 300.0)).unwrap();
    assert!(grid.cell_count() > u64::from(u32::MAX));
    let centre = DVec3::new(4000.3, 4001.7, 290.2);
    let spline = fit_closure(&Balls(vec![(centre, 4.2)]), grid, &NoProgress).unwrap();
    let active = spline.active_cells(ActiveSearch::Exact, &NoProgress);
    let mut cam = Camera::framing(centre - 6.0, centre + 6.0, 64, 48);
    cam.target = centre;
    for method in [Method::Proposed, Method::Exact] {
        let s = RenderSettings {
            steps: 20000,
            ..settings(method, Precision::F32)
        };
        let cpu = render_sparse(&SparseCells::new(&active).unwrap(), &cam, &s);
        let gpu = traverse(&ctx, &spline, &active, s, &cam);
        let d = compare(&cpu, &gpu);
        println!("{method:?}: {d:?}");
        assert_same_hits(&format!("{method:?}"), &cpu, &d, 1.0);
    }
}
