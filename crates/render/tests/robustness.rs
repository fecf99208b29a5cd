//! Numerical extremes and device limits. Each case renders on the GPU
//! (lavapipe in CI) and on the CPU and checks that they agree and that no pixel
//! holds a NaN; where a closed form exists, against it. The whole table of
//! robustness cases, with the tests elsewhere, is `tests/README.md`.
//!
//! | case | test | checks |
//! |---|---|---|
//! | domains at scale 1, 1e-6, 1e6, 1e-3 and offsets 1e5, -1e4 | `depth_errors_in_cell_units_do_not_depend_on_scale_or_offset` | GPU against CPU depth error in cells below 1e-3 and within 10x of unit scale; sparse CPU = oracle |
//! | M = 1, 10, 100, 1000, 10000 and the largest M | `step_counts_from_one_to_the_largest_render_and_converge` | a 0.6-cell shell: pixels missed never grow with M, none at M = 10000, some at M = 10; the largest M renders (bounded per fragment) with exactly the exact method's hits |
//! | grids of 1^3, 2^3 and 1 x 64 x 3 cells | `grids_of_one_two_and_flat_cells_render_alike_everywhere` | exact, proposed and conventional, GPU against CPU |
//! | a camera inside the domain on two cell faces, looking along an axis | `a_camera_on_a_cell_face_looking_along_an_axis_sees_the_same_everywhere` | exact on the GPU, the CPU oracle and the sparse CPU renderer agree |
//! | planes through cell edges and corners | `planes_through_cell_edges_and_corners_leave_no_cracks` | no pixel missed against the closed form, exact and proposed |
//! | zero on whole cells, zero everywhere, all positive, all negative | `constant_and_one_signed_fields_give_an_empty_image_and_zero_fields_no_nan` | the zero cells seen; nothing active gives an empty image |
//! | tangential and nearly tangential roots | `tangential_and_nearly_tangential_roots` | roots 0.2 and 0.02 cells apart found at every pixel; a double root found in place where rounding leaves it |
//! | a camera in a cavity and inside the solid | `a_camera_inside_a_cavity_sees_its_walls_and_inside_the_solid_sees_nothing` | the walls all around at the closed-form depth; nothing from inside the solid |
//! | fov 0.01 and 179.9 degrees, 1x1 images | `fields_of_view_near_0_and_180_degrees_and_one_pixel_images_render` | the closed form on the CPU renderers; the GPU where a pixel spans at most its depth, else refused naming `--fov` |
//! | 8192 x 8192, and one pixel over the device's limit | `an_image_of_8192_pixels_a_side_renders_and_one_over_the_device_limit_is_refused` | the closed form; `--size` and the limit named |
//! | `conventional` on a grid over the device's storage (172^3 cells on lavapipe: more than four 128 MiB bindings) | `a_field_over_the_device_limits_is_a_typed_error_and_the_device_still_works` | `TooLarge` with the bytes needed and offered, no wgpu panic; the same context renders next |

mod common;

use cellmarch_field::{ActiveCells, ActiveSearch, Closure, CoefficientBricks, Grid, NoProgress, Spline, fit_closure};
use cellmarch_render::{
    Camera, CpuScene, GpuContext, GpuPath, GpuRenderer, MAX_PIXEL_SPAN, MAX_STEPS, Method, RenderError, RenderOutput,
    RenderSettings, SparseCells, dense_cells, render_cpu, render_sparse,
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

/// The GPU render of `settings`, or `None` without an adapter. Where the
/// method walks the sparse cells (the default path), the raster path renders
/// it too and must agree (`exact`): the same hits away from silhouettes but
/// for 1 % at most (double roots), no NaN, depths within 1e-3 cells.
fn on_gpu(
    ctx: &Option<GpuContext>,
    spline: &Spline,
    active: &ActiveCells,
    settings: RenderSettings,
    cam: &Camera,
) -> Option<RenderOutput> {
    let ctx = ctx.as_ref()?;
    let render = |s: RenderSettings| {
        let (out, _) = GpuRenderer::new(ctx, spline, active, s, cam)
            .unwrap()
            .render(cam, 1)
            .unwrap();
        assert_no_nan(&out, &format!("{:?}", s.gpu_path));
        out
    };
    let out = render(settings);
    // `exact` only: a coarse march may miss different crossings on the two
    // paths' slightly different segments (each test checks the march itself).
    if settings.traverses() && settings.method == Method::Exact {
        let raster = render(RenderSettings {
            gpu_path: GpuPath::Raster,
            ..settings
        });
        let d = compare(&raster, &out);
        // A double root's sign may round either way in f32: at most 1 % of the pixels.
        assert!(d.interior <= d.both / 100 + 1, "traversal against raster: {d:?}");
        let h = spline.grid().h.min_element();
        assert!(d.max_depth < 1e-3 * h, "traversal against raster: {d:?}, cells of {h}");
    }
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
        let sparse = render_sparse(&SparseCells::new(&active).unwrap(), &cam, &exact());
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
    // The largest M allowed (above 10^7): bounded per fragment, no hang (a 4x4 image).
    const { assert!(MAX_STEPS >= 10_000_000) };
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
            pixel_offset: [0.0; 2],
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
        pixel_offset: [0.0; 2],
    };
    let cpu = render_cpu(&CpuScene::Active(&active), &cam, &exact());
    let sparse = render_sparse(&SparseCells::new(&active).unwrap(), &cam, &exact());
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

/// A ball as the quadratic r^2 - |x - c|^2, positive inside (or, as a cavity,
/// its negative: a hollow in a solid): the fit reproduces it exactly (the
/// quasi-interpolant is exact on quadratics), so the closed-form ray-sphere
/// intersection is the reference.
struct QuadraticBall {
    centre: DVec3,
    radius: f64,
    cavity: bool,
}

impl Closure for QuadraticBall {
    fn eval(&self, x: DVec3) -> f64 {
        let f = self.radius * self.radius - (x - self.centre).length_squared();
        if self.cavity { -f } else { f }
    }
    fn lipschitz(&self) -> f64 {
        // 2 |x - c| on the domain [-1, 1]^3 around a centre near the origin.
        8.0
    }
}

impl QuadraticBall {
    /// The view-axis depth of the first crossing along pixel (px, py)'s ray, and
    /// how far that ray is from grazing (the discriminant over r^2): `None` where it misses.
    fn depth(&self, cam: &Camera, px: u32, py: u32) -> (Option<f64>, f64) {
        let d = cam.ray(px, py);
        let o = cam.eye - self.centre;
        let (b, c) = (o.dot(d), o.length_squared() - self.radius * self.radius);
        let disc = b * b - c;
        let grazing = disc.abs() / (self.radius * self.radius);
        if disc < 0.0 {
            return (None, grazing);
        }
        let (near, far) = (-b - disc.sqrt(), -b + disc.sqrt());
        let t = if near > 0.0 { near } else { far };
        let depth = (t > 0.0).then(|| t * d.dot(cam.frame().forward));
        (depth, grazing)
    }
}

/// Pixels where `out` disagrees with the closed form of `ball` (hit or miss, away
/// from grazing rays), and the largest depth error over pixels both hit (away
/// from grazing rays, whose depth moves with the last bit of their direction).
fn against_closed_form(out: &RenderOutput, ball: &QuadraticBall, cam: &Camera) -> (usize, f64) {
    let (mut wrong, mut worst) = (0, 0.0f64);
    for py in 0..cam.height {
        for px in 0..cam.width {
            let n = (py * cam.width + px) as usize;
            let (expected, grazing) = ball.depth(cam, px, py);
            match (expected, out.is_hit(n)) {
                // Depth errors where the depth is well conditioned (not grazing).
                (Some(z), true) if grazing > 1e-3 => worst = worst.max((f64::from(out.depth[n]) - z).abs()),
                (Some(_), true) | (None, false) => {}
                _ if grazing < 1e-3 => {}
                _ => wrong += 1,
            }
        }
    }
    (wrong, worst)
}

fn unit_grid(res: u32) -> Grid {
    Grid::cubic(res, DVec3::splat(-1.0), DVec3::splat(1.0)).unwrap()
}

#[test]
fn a_camera_inside_a_cavity_sees_its_walls_and_inside_the_solid_sees_nothing() {
    let ctx = gpu();
    let grid = unit_grid(16);
    // Off-centre, looking along no axis.
    let cam = Camera {
        eye: DVec3::new(0.1, 0.05, 0.2),
        target: DVec3::new(0.3, -0.2, -1.0),
        up: DVec3::Y,
        fov_degrees: 90.0,
        width: 40,
        height: 32,
        host: None,
        pixel_offset: [0.0; 2],
    };
    let proposed = RenderSettings {
        steps: 4000,
        bisection: 30,
        ..Default::default()
    };
    for cavity in [true, false] {
        let ball = QuadraticBall {
            centre: DVec3::ZERO,
            radius: 0.7,
            cavity,
        };
        let spline = fit_closure(&ball, grid, &NoProgress).unwrap();
        let active = spline.active_cells(ActiveSearch::Exact, &NoProgress);
        for (name, s) in [("exact", exact()), ("proposed", proposed)] {
            let cpu = render_cpu(&CpuScene::Active(&active), &cam, &s);
            let mut renders = vec![("cpu", cpu)];
            renders.extend(on_gpu(&ctx, &spline, &active, s, &cam).map(|g| ("gpu", g)));
            for (on, out) in renders {
                assert_no_nan(&out, name);
                if !cavity {
                    // Rays start inside the solid (f > 0): the surface is drawn where a
                    // ray enters the solid from outside, and none does.
                    assert_eq!(out.hit_count(), 0, "{name} on {on}: inside the solid");
                    continue;
                }
                assert_eq!(out.hit_count(), 40 * 32, "{name} on {on}: every ray meets the wall");
                let (wrong, worst) = against_closed_form(&out, &ball, &cam);
                assert_eq!(wrong, 0, "{name} on {on}");
                assert!(worst < 1e-3 * grid.h.x, "{name} on {on}: depth error {worst}");
            }
        }
    }
}

#[test]
fn fields_of_view_near_0_and_180_degrees_and_one_pixel_images_render() {
    let ctx = gpu();
    let grid = unit_grid(16);
    let framed = Camera::framing(grid.min, grid.max(), 48, 48);
    // Inside a cavity, nearly the whole half-space in view.
    let inside = Camera {
        eye: DVec3::new(0.1, 0.0, 0.3),
        fov_degrees: 179.9,
        ..framed
    };
    let cases = [
        (
            "fov 0.01",
            false,
            Camera {
                fov_degrees: 0.01,
                ..framed
            },
        ),
        ("fov 179.9", true, inside),
        (
            "1x1",
            false,
            Camera {
                width: 1,
                height: 1,
                ..framed
            },
        ),
        (
            "1x1 at fov 179.9",
            true,
            Camera {
                width: 1,
                height: 1,
                ..inside
            },
        ),
    ];
    for (name, cavity, cam) in cases {
        let ball = QuadraticBall {
            centre: DVec3::new(0.05, -0.03, 0.02),
            radius: 0.6,
            cavity,
        };
        let spline = fit_closure(&ball, grid, &NoProgress).unwrap();
        let active = spline.active_cells(ActiveSearch::Exact, &NoProgress);
        let cpu = render_cpu(&CpuScene::Active(&active), &cam, &exact());
        let sparse = render_sparse(&SparseCells::new(&active).unwrap(), &cam, &exact());
        let mut renders = vec![("cpu", cpu), ("sparse", sparse)];
        if cam.pixel_span() <= MAX_PIXEL_SPAN {
            renders.extend(on_gpu(&ctx, &spline, &active, exact(), &cam).map(|g| ("gpu", g)));
        } else if let Some(ctx) = &ctx {
            // Pixels wider than their depth: the GPU refuses, naming --fov.
            let refused = GpuRenderer::new(ctx, &spline, &active, exact(), &cam).and_then(|mut r| r.render(&cam, 1));
            let err = refused.err().map(|e| e.to_string()).unwrap_or_default();
            assert!(err.contains("--fov") && err.contains("--cpu"), "{name}: {err}");
        }
        for (on, out) in &renders {
            assert_no_nan(out, name);
            assert!(out.hit_count() > 0, "{name} on {on}: the ball is in view");
            let (wrong, worst) = against_closed_form(out, &ball, &cam);
            assert_eq!(wrong, 0, "{name} on {on}");
            assert!(worst < 1e-3 * grid.h.x, "{name} on {on}: depth error {worst}");
        }
    }
}

#[test]
fn an_image_of_8192_pixels_a_side_renders_and_one_over_the_device_limit_is_refused() {
    let Some(ctx) = gpu() else { return };
    let grid = unit_grid(8);
    let ball = QuadraticBall {
        centre: DVec3::ZERO,
        radius: 0.6,
        cavity: false,
    };
    let spline = fit_closure(&ball, grid, &NoProgress).unwrap();
    let active = spline.active_cells(ActiveSearch::Exact, &NoProgress);
    let max = ctx.device.limits().max_texture_dimension_2d;
    let big = Camera::framing(grid.min, grid.max(), 8192, 8192);
    if max >= 8192 {
        let (out, _) = GpuRenderer::new(&ctx, &spline, &active, exact(), &big)
            .unwrap()
            .render(&big, 1)
            .unwrap();
        assert_no_nan(&out, "8192x8192");
        let (wrong, worst) = against_closed_form(&out, &ball, &big);
        assert_eq!(wrong, 0, "8192x8192");
        assert!(worst < 1e-3 * grid.h.x, "8192x8192: depth error {worst}");
    }
    let over = Camera {
        width: max + 1,
        height: 16,
        ..big
    };
    let err = match GpuRenderer::new(&ctx, &spline, &active, exact(), &over).and_then(|mut r| r.render(&over, 1)) {
        Err(e) => e.to_string(),
        Ok(_) => panic!("{}x16 is over the device's {max}", max + 1),
    };
    assert!(err.contains("--size") && err.contains(&max.to_string()), "{err}");
}

/// A spline of the dense coefficients `c(a, b, c)` on an n^3 grid over [-1, 1]^3.
fn from_coefficients(n: u32, c: impl Fn(u32, u32, u32) -> f32) -> (Spline, ActiveCells) {
    let e = n + 2;
    let dense: Vec<f32> = (0..e * e * e).map(|i| c(i / (e * e), i / e % e, i % e)).collect();
    let grid = unit_grid(n);
    let spline = Spline::new(grid, CoefficientBricks::from_dense([e; 3], &dense)).unwrap();
    let active = spline.active_cells(ActiveSearch::Exact, &NoProgress);
    (spline, active)
}

/// Renders on the CPU (oracle and sparse) and the GPU where there is one, checks
/// that none has a NaN, and that they agree.
fn renders_alike(name: &str, spline: &Spline, active: &ActiveCells, s: RenderSettings, cam: &Camera) -> RenderOutput {
    let ctx = gpu();
    let cpu = render_cpu(&CpuScene::Active(active), cam, &s);
    assert_no_nan(&cpu, name);
    if s.method == Method::Exact {
        let sparse = render_sparse(&SparseCells::new(active).unwrap(), cam, &s);
        assert_no_nan(&sparse, name);
        let d = compare(&cpu, &sparse);
        assert_eq!(d.interior + d.silhouette, 0, "{name}: sparse against the oracle {d:?}");
    }
    if let Some(g) = on_gpu(&ctx, spline, active, s, cam) {
        assert_no_nan(&g, name);
        let d = compare(&cpu, &g);
        assert_eq!(d.interior, 0, "{name}: gpu against cpu {d:?}");
        assert!(d.max_depth < 1e-3, "{name}: gpu against cpu {d:?}");
    }
    cpu
}

#[test]
fn constant_and_one_signed_fields_give_an_empty_image_and_zero_fields_no_nan() {
    let cam = Camera::framing(DVec3::splat(-1.0), DVec3::splat(1.0), 32, 32);
    for (name, value) in [("all positive", 1.0f32), ("all negative", -1.0)] {
        let (spline, active) = from_coefficients(6, |_, _, _| value);
        assert!(active.is_empty(), "{name}: nothing is active");
        for method in [Method::Exact, Method::Proposed] {
            let s = RenderSettings {
                method,
                ..Default::default()
            };
            let out = renders_alike(name, &spline, &active, s, &cam);
            assert_eq!(out.hit_count(), 0, "{name} {method:?}: an empty image");
        }
    }
    // Zero on the 2^3 cells whose coefficients all lie in a zero block, negative
    // (outside) around: rays enter f >= 0 where they reach the zero cells. Zero
    // everywhere: f >= 0 is the solid, every ray starts inside it and enters
    // nothing, as from inside any solid.
    let block = |a: u32| (3..=6).contains(&a);
    type Coefficients = Box<dyn Fn(u32, u32, u32) -> f32>;
    let cases: [(&str, Coefficients, bool); 2] = [
        (
            "zero on two cells a side",
            Box::new(move |a, b, c| if block(a) && block(b) && block(c) { 0.0 } else { -1.0 }),
            true,
        ),
        ("zero everywhere", Box::new(|_, _, _| 0.0), false),
    ];
    for (name, c, seen) in cases {
        let (spline, active) = from_coefficients(8, c);
        assert!(!active.is_empty(), "{name}");
        let out = renders_alike(name, &spline, &active, exact(), &cam);
        assert_eq!(out.hit_count() > 0, seen, "{name}: {} pixels", out.hit_count());
        // The march decides on values that are zero exactly, so f32 and f64
        // rounding may enter the zero cells at different depths: on the GPU
        // and the CPU alike it sees them, and every hit lies in them (where f
        // = 0), as exact's do.
        let proposed = RenderSettings {
            steps: 2000,
            ..Default::default()
        };
        let cpu = render_cpu(&CpuScene::Active(&active), &cam, &proposed);
        let mut renders = vec![("exact", out), ("proposed on cpu", cpu)];
        renders.extend(on_gpu(&gpu(), &spline, &active, proposed, &cam).map(|g| ("proposed on gpu", g)));
        for (on, render) in renders {
            assert_no_nan(&render, name);
            assert_eq!(render.hit_count() > 0, seen, "{name} {on}");
            for n in (0..render.depth.len()).filter(|&n| render.is_hit(n)) {
                let (px, py) = (n as u32 % cam.width, n as u32 / cam.width);
                let d = cam.ray(px, py);
                let hit = cam.eye + d * (f64::from(render.depth[n]) / d.dot(cam.frame().forward));
                // The zero cells, 3 and 4 of 8 along each axis: [-0.25, 0.25]^3.
                assert!(
                    hit.abs().max_element() < 0.25 + 1e-3,
                    "{name} {on}: pixel {n} hits {hit}"
                );
            }
        }
    }
}

/// The half-space n . x <= d (positive there) under the plane n . x = d.
struct Plane {
    normal: DVec3,
    offset: f64,
}

impl Closure for Plane {
    fn eval(&self, x: DVec3) -> f64 {
        self.offset - self.normal.dot(x)
    }
    fn lipschitz(&self) -> f64 {
        self.normal.length()
    }
}

/// Against the plane n . x = d, over the pixels whose ray meets it inside the
/// domain [-1, 1]^3, clear of its boundary (no field beyond it): those pixels,
/// how many `out` misses, and the largest depth error where it hits.
fn against_plane(out: &RenderOutput, cam: &Camera, normal: DVec3, offset: f64) -> (usize, usize, f64) {
    let (mut seen, mut missed, mut worst) = (0, 0, 0.0f64);
    for py in 0..cam.height {
        for px in 0..cam.width {
            let n = (py * cam.width + px) as usize;
            let d = cam.ray(px, py);
            let t = (offset - normal.dot(cam.eye)) / normal.dot(d);
            let hit = cam.eye + d * t;
            if !(t > 0.0 && hit.abs().max_element() < 1.0 - 1e-3) {
                continue;
            }
            seen += 1;
            if !out.is_hit(n) {
                missed += 1;
                continue;
            }
            worst = worst.max((f64::from(out.depth[n]) - t * d.dot(cam.frame().forward)).abs());
        }
    }
    (seen, missed, worst)
}

#[test]
fn planes_through_cell_edges_and_corners_leave_no_cracks() {
    // On a grid of 8 cells over [-1, 1] cell faces lie at multiples of 0.25: x + y
    // = 0.25 runs along cell edges, x + y + z = 0.25 through cell corners.
    let grid = unit_grid(8);
    let planes = [
        ("edges", DVec3::new(1.0, 1.0, 0.0)),
        ("corners", DVec3::new(1.0, 1.0, 1.0)),
    ];
    let cams = [
        Camera::framing(grid.min, grid.max(), 48, 48),
        // Head-on, along the plane's normal.
        Camera {
            eye: DVec3::splat(3.0),
            target: DVec3::ZERO,
            up: DVec3::Y,
            fov_degrees: 40.0,
            width: 48,
            height: 48,
            host: None,
            pixel_offset: [0.0; 2],
        },
    ];
    for (name, normal) in planes {
        let plane = Plane { normal, offset: 0.25 };
        let spline = fit_closure(&plane, grid, &NoProgress).unwrap();
        let active = spline.active_cells(ActiveSearch::Exact, &NoProgress);
        for cam in &cams {
            for method in [Method::Exact, Method::Proposed] {
                let s = RenderSettings {
                    method,
                    steps: 2000,
                    bisection: 30,
                    ..Default::default()
                };
                let out = renders_alike(name, &spline, &active, s, cam);
                let (seen, missed, worst) = against_plane(&out, cam, normal, plane.offset);
                assert!(seen > 300, "{name}: the plane is in view");
                assert_eq!(missed, 0, "{name} {method:?}: pixels missed of {seen}");
                assert!(worst < 1e-3 * grid.h.x, "{name} {method:?}: depth error {worst}");
            }
        }
    }
}

/// f = delta - (x - a)^2 on [-1, 1]^3 with a = 0.125, a cell centre of the
/// 8-cell grid: two roots 2 sqrt(delta) apart, a double root at delta = 0.
struct Touching {
    delta: f64,
}

impl Closure for Touching {
    fn eval(&self, x: DVec3) -> f64 {
        self.delta - (x.x - 0.125).powi(2)
    }
    fn lipschitz(&self) -> f64 {
        4.0
    }
}

#[test]
fn tangential_and_nearly_tangential_roots() {
    let grid = unit_grid(8);
    let cam = Camera {
        eye: DVec3::new(3.0, 0.4, 0.7),
        target: DVec3::new(0.125, 0.0, 0.0),
        up: DVec3::Y,
        fov_degrees: 30.0,
        width: 40,
        height: 40,
        host: None,
        pixel_offset: [0.0; 2],
    };
    let h2 = grid.h.x * grid.h.x;
    let mut found = Vec::new();
    for delta in [1e-2 * h2, 1e-4 * h2, 0.0] {
        let spline = fit_closure(&Touching { delta }, grid, &NoProgress).unwrap();
        let active = spline.active_cells(ActiveSearch::Exact, &NoProgress);
        let out = renders_alike("double root", &spline, &active, exact(), &cam);
        // The nearer root, at x = a + sqrt(delta) (the eye is at larger x).
        let (seen, missed, worst) = against_plane(&out, &cam, DVec3::X, 0.125 + delta.sqrt());
        assert!(seen > 300);
        found.push((delta / h2, seen - missed, seen, worst / grid.h.x));
    }
    println!("(delta / h^2, pixels hit, pixels on the plane, depth error in cells): {found:?}");
    // Roots 0.2 and 0.02 cells apart: every pixel, at the nearer root.
    for &(delta, hit, seen, error) in &found[..2] {
        assert_eq!(hit, seen, "delta = {delta} h^2: {found:?}");
        assert!(error < 1e-3, "delta = {delta} h^2: {found:?}");
    }
    // A double root: f32 rounding of the coefficients decides, pixel by pixel,
    // between a touching root and a hair's miss; where it is found it is in place.
    let (_, hit, _, error) = found[2];
    assert!(hit > 0 && error < 1e-2, "{found:?}");
}
