//! Numerical extremes (issue 7's first list, in part). Each case renders on the
//! GPU (lavapipe in CI) and on the CPU and checks that they agree and that no
//! pixel holds a NaN:
//!
//! | case | test | checks |
//! |---|---|---|
//! | domains at scale 1, 1e-6, 1e6, 1e-3 and offsets 1e5, -1e4 | `depth_errors_in_cell_units_do_not_depend_on_scale_or_offset` | GPU against CPU depth error in cells below 1e-3 and within 10x of unit scale; sparse CPU = oracle |
//! | M = 1, 10, 100, 1000, 10000 and the largest M | `step_counts_from_one_to_the_largest_render_and_converge` | a 0.6-cell shell: pixels missed never grow with M, none at M = 10000, some at M = 10; the largest M renders (bounded per fragment) with exactly the exact method's hits |
//! | grids of 1^3, 2^3 and 1 x 64 x 3 cells | `grids_of_one_two_and_flat_cells_render_alike_everywhere` | exact, proposed and conventional, GPU against CPU |
//! | a camera inside the domain on two cell faces, looking along an axis | `a_camera_on_a_cell_face_looking_along_an_axis_sees_the_same_everywhere` | exact on the GPU, the CPU oracle and the sparse CPU renderer agree |
//! | `conventional` on a grid over the device's storage (172^3 cells on lavapipe: more than four 128 MiB bindings) | `a_field_over_the_device_limits_is_a_typed_error_and_the_device_still_works` | `TooLarge` with the bytes needed and offered, no wgpu panic; the same context renders next |

mod common;

use cellmarch_field::{ActiveCells, ActiveSearch, Closure, Grid, NoProgress, Spline, fit_closure};
use cellmarch_render::{
    Camera, CpuScene, GpuContext, GpuRenderer, MAX_STEPS, Method, RenderError, RenderOutput, RenderSettings,
    SparseCells, dense_cells, render_cpu, render_sparse,
};
use common::{Shell, compare, gpu};
use glam::DVec3;

/// A ball of radius `radius` around `centre`, positive inside.
struct Ball {
    centre: DVec3,
    radius: f64,
}

impl Closure for Ball {
    fn eval(&self, x: DVec3) -> f64 {
        self.radius - (x - self.centre).length()
    }
    fn lipschitz(&self) -> f64 {
        1.0
    }
}

fn fitted(ball: &Ball, grid: Grid) -> (Spline, ActiveCells) {
    let spline = fit_closure(ball, grid, &NoProgress).unwrap();
    let active = spline.active_cells(ActiveSearch::Exact, &NoProgress);
    (spline, active)
}

/// Every depth is finite or +inf (no hit), every normal finite.
fn assert_no_nan(out: &RenderOutput, what: &str) {
    for n in 0..out.depth.len() {
        let z = out.depth[n];
        assert!(z.is_finite() || z == f32::INFINITY, "{what}: depth {z} at pixel {n}");
        assert!(
            out.normals[n].iter().all(|v| v.is_finite()),
            "{what}: normal at pixel {n}"
        );
    }
}

/// The GPU render of `settings`, or `None` without an adapter.
fn on_gpu(
    ctx: &Option<GpuContext>,
    spline: &Spline,
    active: &ActiveCells,
    settings: RenderSettings,
    cam: &Camera,
) -> Option<RenderOutput> {
    let ctx = ctx.as_ref()?;
    let (out, _) = GpuRenderer::new(ctx, spline, active, settings, cam)
        .unwrap()
        .render(cam, 1)
        .unwrap();
    Some(out)
}

fn exact() -> RenderSettings {
    RenderSettings {
        method: Method::Exact,
        ..Default::default()
    }
}

#[test]
fn depth_errors_in_cell_units_do_not_depend_on_scale_or_offset() {
    let ctx = gpu();
    let mut errors = Vec::new();
    for (scale, offset) in [(1.0, 0.0), (1e-6, 0.0), (1e6, 0.0), (1.0, 1e5), (1e-3, -1e4)] {
        let centre = DVec3::new(0.3, -0.2, 0.1) * scale + DVec3::splat(offset);
        let ball = Ball {
            centre,
            radius: 0.61 * scale,
        };
        let grid = Grid::cubic(16, centre - DVec3::splat(scale), centre + DVec3::splat(scale)).unwrap();
        let (spline, active) = fitted(&ball, grid);
        let cam = Camera::framing(grid.min, grid.max(), 64, 48);
        let cpu = render_cpu(&CpuScene::Active(&active), &cam, &exact());
        let sparse = render_sparse(&SparseCells::new(&active), &cam, &exact());
        assert!(
            cpu.hit_count() > 150,
            "scale {scale}, offset {offset}: the ball is in view"
        );
        let h = grid.h.x;
        let d = compare(&cpu, &sparse);
        assert_eq!(d.interior + d.silhouette, 0, "scale {scale}, offset {offset}: {d:?}");
        assert_no_nan(&cpu, "cpu");
        if let Some(g) = on_gpu(&ctx, &spline, &active, exact(), &cam) {
            assert_no_nan(&g, "gpu");
            let d = compare(&cpu, &g);
            assert_eq!(d.interior, 0, "scale {scale}, offset {offset}: {d:?}");
            assert!(d.silhouette <= 4, "scale {scale}, offset {offset}: {d:?}");
            errors.push((scale, offset, d.max_depth / h));
        }
    }
    println!("GPU against CPU, max depth error in cells: {errors:?}");
    let unit = errors.first().map_or(0.0, |e| e.2);
    for &(scale, offset, e) in &errors {
        // Single precision in cell-local coordinates: the same error at any scale.
        assert!(
            e < 1e-3 && e < 10.0 * unit + 1e-5,
            "scale {scale}, offset {offset}: {e} cells"
        );
    }
}

#[test]
fn step_counts_from_one_to_the_largest_render_and_converge() {
    let ctx = gpu();
    // A shell 0.6 cells thick, where a coarse step jumps over the surface.
    let grid = Grid::cubic(64, DVec3::splat(-1.0), DVec3::splat(1.0)).unwrap();
    let spline = fit_closure(
        &Shell {
            thickness: 0.6 * grid.h.x,
        },
        grid,
        &NoProgress,
    )
    .unwrap();
    let active = spline.active_cells(ActiveSearch::Exact, &NoProgress);
    let cam = Camera::framing(grid.min, grid.max(), 48, 48);
    let reference = render_cpu(&CpuScene::Active(&active), &cam, &exact());
    let mut errors = Vec::new();
    for steps in [1, 10, 100, 1000, 10_000] {
        let s = RenderSettings {
            steps,
            bisection: 20,
            ..Default::default()
        };
        let cpu = render_cpu(&CpuScene::Active(&active), &cam, &s);
        assert_no_nan(&cpu, "cpu");
        let missed = (0..reference.depth.len())
            .filter(|&n| reference.is_hit(n) && !cpu.is_hit(n))
            .count();
        errors.push((steps, missed, compare(&reference, &cpu).max_depth));
        if let Some(g) = on_gpu(&ctx, &spline, &active, s, &cam) {
            assert_no_nan(&g, "gpu");
        }
    }
    println!("(M, pixels missed, max depth error) against exact: {errors:?}");
    for pair in errors.windows(2) {
        let ((_, miss_a, _), (m, miss_b, _)) = (pair[0], pair[1]);
        assert!(miss_b <= miss_a, "M = {m} misses more pixels: {errors:?}");
    }
    let (_, coarse, _) = errors[1];
    let (_, missed, error) = errors[errors.len() - 1];
    assert!(coarse > 0, "M = 10 jumps over the thin shell somewhere: {errors:?}");
    assert_eq!(missed, 0, "{errors:?}");
    assert!(error < 1e-3 * grid.h.x, "{errors:?}");
    // The largest M allowed: bounded per fragment, no hang (a 4x4 image).
    let tiny = Camera {
        width: 4,
        height: 4,
        fov_degrees: 12.0,
        ..cam
    };
    let most = RenderSettings {
        steps: MAX_STEPS,
        ..Default::default()
    };
    let expected = render_cpu(&CpuScene::Active(&active), &tiny, &exact()).hit_count();
    assert!(expected > 0, "the tiny image sees the ball");
    if let Some(g) = on_gpu(&ctx, &spline, &active, most, &tiny) {
        assert_no_nan(&g, "gpu at the largest M");
        assert_eq!(g.hit_count(), expected, "gpu at the largest M");
    }
}

#[test]
fn grids_of_one_two_and_flat_cells_render_alike_everywhere() {
    let ctx = gpu();
    let cases = [
        ("1^3", [1, 1, 1], DVec3::new(0.5, 0.5, 0.5), 0.45),
        ("2^3", [2, 2, 2], DVec3::new(1.0, 0.9, 1.1), 0.8),
        ("1 x 64 x 3", [1, 64, 3], DVec3::new(0.5, 30.0, 1.5), 1.3),
    ];
    for (name, dims, centre, radius) in cases {
        let size = DVec3::from_array(dims.map(f64::from));
        let grid = Grid::new(dims, DVec3::ZERO, size).unwrap();
        let (spline, active) = fitted(&Ball { centre, radius }, grid);
        assert!(!active.is_empty(), "{name}: the ball crosses the grid");
        // Close to the ball (the flat grid's own framing shows it a few pixels wide).
        let cam = Camera {
            eye: centre + DVec3::new(0.6, 0.45, 0.85).normalize() * 4.0 * radius,
            target: centre,
            up: DVec3::Y,
            fov_degrees: 35.0,
            width: 48,
            height: 48,
            host: None,
        };
        for method in [Method::Exact, Method::Proposed, Method::Conventional] {
            let s = RenderSettings {
                method,
                steps: 4000,
                bisection: 20,
                ..Default::default()
            };
            let dense = dense_cells(&spline);
            let cpu = match method {
                Method::Conventional => render_cpu(&CpuScene::Dense { grid, cells: &dense }, &cam, &s),
                _ => render_cpu(&CpuScene::Active(&active), &cam, &s),
            };
            assert!(cpu.hit_count() > 20, "{name} {method:?}: in view");
            assert_no_nan(&cpu, name);
            if let Some(g) = on_gpu(&ctx, &spline, &active, s, &cam) {
                assert_no_nan(&g, name);
                let d = compare(&cpu, &g);
                assert_eq!(d.interior, 0, "{name} {method:?}: {d:?}");
                assert!(d.p99_depth < 1e-3 * grid.h.x, "{name} {method:?}: {d:?}");
            }
        }
    }
}

#[test]
fn a_camera_on_a_cell_face_looking_along_an_axis_sees_the_same_everywhere() {
    let ctx = gpu();
    let grid = Grid::cubic(16, DVec3::splat(-1.0), DVec3::splat(1.0)).unwrap();
    let ball = Ball {
        centre: DVec3::new(0.1, 0.05, 0.0),
        radius: 0.5,
    };
    let (spline, active) = fitted(&ball, grid);
    // x = 0.125 and y = 0 are cell faces (edge 0.125); the eye is inside the domain.
    let cam = Camera {
        eye: DVec3::new(0.125, 0.0, 0.875),
        target: DVec3::new(0.125, 0.0, 0.0),
        up: DVec3::Y,
        fov_degrees: 70.0,
        width: 48,
        height: 48,
        host: None,
    };
    let cpu = render_cpu(&CpuScene::Active(&active), &cam, &exact());
    let sparse = render_sparse(&SparseCells::new(&active), &cam, &exact());
    assert!(cpu.hit_count() > 500, "the ball fills the view");
    let d = compare(&cpu, &sparse);
    assert_eq!(d.interior + d.silhouette, 0, "{d:?}");
    if let Some(g) = on_gpu(&ctx, &spline, &active, exact(), &cam) {
        let d = compare(&cpu, &g);
        assert_eq!(d.interior, 0, "{d:?}");
        assert!(d.max_depth < 1e-3 * grid.h.x, "{d:?}");
    }
}

#[test]
fn a_field_over_the_device_limits_is_a_typed_error_and_the_device_still_works() {
    let Some(ctx) = gpu() else { return };
    // 27 f32 per cell in at most four storage bindings: more cells than that hold.
    let limit = ctx.max_binding().min(ctx.max_buffer()) / 108 * 4;
    let res = ((limit as f64).cbrt().ceil() as u32 + 1).max(8);
    let grid = Grid::cubic(res, DVec3::splat(-1.0), DVec3::splat(1.0)).unwrap();
    let (spline, active) = fitted(
        &Ball {
            centre: DVec3::ZERO,
            radius: 0.5,
        },
        grid,
    );
    let cam = Camera::framing(grid.min, grid.max(), 16, 16);
    let conventional = RenderSettings {
        method: Method::Conventional,
        ..Default::default()
    };
    match GpuRenderer::new(&ctx, &spline, &active, conventional, &cam) {
        Err(RenderError::TooLarge { needed, available, .. }) => {
            assert_eq!(needed, grid.cell_count() * 108);
            assert!(needed > available, "{needed} > {available}");
        }
        Err(e) => panic!("{res}^3: expected TooLarge, got {e}"),
        Ok(_) => panic!("{res}^3 cells fit the device's {limit}"),
    }
    // The failed upload left the device usable.
    let (out, _) = GpuRenderer::new(&ctx, &spline, &active, exact(), &cam)
        .unwrap()
        .render(&cam, 1)
        .unwrap();
    assert!(out.hit_count() > 0);
}
