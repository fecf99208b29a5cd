//! Seeing into the data against closed forms: curvature and a second field's
//! colouring, and anti-aliasing, on the CPU and the GPU alike.

mod common;

use cellmarch_field::{ActiveCells, Scene, Spline};
use cellmarch_render::{
    Camera, ColorBy, Curvature, GpuRenderer, HitFields, Method, RenderOutput, RenderSettings, Shading, SparseCells,
    hit_values, render_antialiased, render_sparse,
};
use common::{camera, gpu, scene};
use glam::DVec3;

fn exact() -> RenderSettings {
    RenderSettings {
        method: Method::Exact,
        ..Default::default()
    }
}

fn on_cpu(active: &ActiveCells, cam: &Camera, settings: &RenderSettings) -> RenderOutput {
    render_sparse(&SparseCells::new(active).unwrap(), cam, settings)
}

/// The frame on the GPU (the default path, the traversal), where a device runs.
fn on_gpu(spline: &Spline, active: &ActiveCells, cam: &Camera, settings: &RenderSettings) -> Option<RenderOutput> {
    let ctx = gpu()?;
    let mut r = GpuRenderer::new(&ctx, spline, active, *settings, cam).unwrap();
    Some(r.render(cam, 1).unwrap().0)
}

/// `exact`, coloured by the curvature `kind`.
fn by_curvature(kind: Curvature) -> RenderSettings {
    RenderSettings {
        shading: Shading {
            color_by: ColorBy::Curvature(kind),
            ..Default::default()
        },
        ..exact()
    }
}

/// The frame on the CPU traversal and, where a device runs, the GPU's, named.
fn cpu_and_gpu(
    spline: &Spline,
    active: &ActiveCells,
    cam: &Camera,
    settings: &RenderSettings,
) -> Vec<(&'static str, RenderOutput)> {
    let mut frames = vec![("CPU", on_cpu(active, cam, settings))];
    frames.extend(on_gpu(spline, active, cam, settings).map(|f| ("GPU", f)));
    frames
}

/// The frame of the CPU traversal holding the second field `values`.
fn on_cpu_holding(active: &ActiveCells, values: &Spline, cam: &Camera, settings: &RenderSettings) -> RenderOutput {
    let mut cells = SparseCells::new(active).unwrap();
    cells.keep_values(values).unwrap();
    render_sparse(&cells, cam, settings)
}

/// The frame of the GPU traversal holding the second field `values`, where a device runs.
fn on_gpu_holding(
    spline: &Spline,
    active: &ActiveCells,
    values: &Spline,
    cam: &Camera,
    settings: &RenderSettings,
) -> Option<RenderOutput> {
    let ctx = gpu()?;
    let mut r = GpuRenderer::holding(&ctx, spline, active, Some(values), *settings, cam).unwrap();
    let frame = r.render(cam, 1).unwrap().0;
    // The field uploaded later gives the same frame.
    let mut later = GpuRenderer::new(&ctx, spline, active, *settings, cam).unwrap();
    later.keep_values(active, values).unwrap();
    let l = later.render(cam, 1).unwrap().0;
    // Bit for bit: the values' NaN compare unequal.
    let bits = |f: &RenderOutput| {
        f.quantities
            .as_ref()
            .map(|q| q.values().iter().map(|v| v.to_bits()).collect::<Vec<_>>())
    };
    assert!(l.color == frame.color && l.depth == frame.depth && l.normals == frame.normals && l.caps == frame.caps);
    assert_eq!(bits(&l), bits(&frame), "keep_values as holding");
    Some(frame)
}

/// The world point of pixel `n`'s hit: its ray at its view-axis depth.
fn hit_world(cam: &Camera, out: &RenderOutput, n: usize) -> DVec3 {
    let w = cam.width as usize;
    let d = cam.ray((n % w) as u32, (n / w) as u32);
    cam.eye + d * (f64::from(out.depth[n]) / d.dot(cam.frame().forward))
}

fn curvatures(out: &RenderOutput, cam: &Camera, spline: &Spline, kind: Curvature) -> Vec<Option<f64>> {
    let fields = HitFields {
        shape: spline,
        values: None,
    };
    hit_values(out, cam, ColorBy::Curvature(kind), fields).unwrap()
}

/// Relative errors of the ball's mean curvature against 1/r over the hit pixels.
fn ball_errors(out: &RenderOutput, cam: &Camera, spline: &Spline) -> Vec<f64> {
    let r = 0.8;
    let mut e: Vec<f64> = curvatures(out, cam, spline, Curvature::Mean)
        .into_iter()
        .flatten()
        .map(|k| (k * r - 1.0).abs())
        .collect();
    e.sort_by(f64::total_cmp);
    e
}

/// The ball of radius 0.8 fitted at 64^3: its mean curvature is 1/r on average
/// over the hit pixels within 0.1 %, within 1 % on 90 % of them and within
/// 2.5 % on every one (the quadratic pieces' second derivatives are constant
/// along each axis of a cell, so the curvature of the fit varies from cell to
/// cell by about 2 % at 64^3); its Gaussian curvature is 1/r^2 as closely.
/// The GPU's hits give the same curvatures as the CPU's.
#[test]
fn a_fitted_ball_has_mean_curvature_one_over_r() {
    let (spline, active) = scene(Scene::Sphere, 64);
    let cam = camera(&spline, 128, 128);
    let cpu = on_cpu(&active, &cam, &exact());
    let e = ball_errors(&cpu, &cam, &spline);
    let n = e.len();
    assert!(n > 2000, "{n} hit pixels");
    let signed_mean: f64 = curvatures(&cpu, &cam, &spline, Curvature::Mean)
        .into_iter()
        .flatten()
        .map(|k| k * 0.8 - 1.0)
        .sum::<f64>()
        / n as f64;
    println!(
        "mean curvature: mean error {signed_mean:.2e}, p90 {:.2e}, max {:.2e}",
        e[n * 9 / 10],
        e[n - 1]
    );
    assert!(signed_mean.abs() < 1e-3, "{signed_mean}");
    assert!(
        e[n * 9 / 10] < 0.01 && e[n - 1] < 0.025,
        "p90 {} max {}",
        e[n * 9 / 10],
        e[n - 1]
    );
    let gauss: Vec<f64> = curvatures(&cpu, &cam, &spline, Curvature::Gaussian)
        .into_iter()
        .flatten()
        .collect();
    let gauss_mean = gauss.iter().sum::<f64>() / gauss.len() as f64;
    assert!((gauss_mean * 0.64 - 1.0).abs() < 2e-3, "{gauss_mean}");
    let Some(gpu) = on_gpu(&spline, &active, &cam, &exact()) else {
        return;
    };
    let (a, b) = (
        curvatures(&cpu, &cam, &spline, Curvature::Mean),
        curvatures(&gpu, &cam, &spline, Curvature::Mean),
    );
    let mut both = 0;
    let mut differ = 0;
    for (x, y) in a.iter().zip(&b) {
        if let (Some(x), Some(y)) = (x, y) {
            both += 1;
            // A hit on a cell face may be located in either cell.
            differ += usize::from((x - y).abs() > 1e-6 * x.abs());
        }
    }
    println!("GPU: {differ} of {both} pixels' curvatures differ from the CPU's by over 1e-6");
    assert!(both > n * 99 / 100 && differ * 100 <= both, "{differ} of {both}");
    let g = ball_errors(&gpu, &cam, &spline);
    assert!(g[g.len() - 1] < 0.025);
}

/// The quadric r^2 - |x|^2, which the tri-quadratic spline holds exactly (the
/// quasi-interpolant reproduces quadratics), fitted at 64^3.
struct QuadricBall;

impl cellmarch_field::Closure for QuadricBall {
    fn eval(&self, x: DVec3) -> f64 {
        0.64 - x.length_squared()
    }
    fn lipschitz(&self) -> f64 {
        // |grad f| = 2 |x| over [-1, 1]^3.
        2.0 * 3f64.sqrt()
    }
}

/// A ball whose fit is exact (the quadric [`QuadricBall`], radius 0.8 at
/// 64^3) has every hit pixel's mean curvature 1/r and Gaussian curvature
/// 1/r^2 within 1e-4, and its largest principal curvature 1/r within 3e-3:
/// the traversals' own values (single precision, at their hits) on the CPU
/// and the GPU, and the host's (double precision) within 1e-4 for all three.
/// The largest is |H| + sqrt(H^2 - K), and at a sphere's umbilic points H^2 -
/// K is 0: its square root is that of its single-precision rounding (about
/// 8e-4 here). What the distance-fitted ball above leaves to the fit, this
/// one pins on the curvature itself.
#[test]
fn an_exactly_fitted_ball_has_curvature_one_over_r_at_every_hit() {
    let grid = cellmarch_field::Grid::cubic(64, DVec3::splat(-1.0), DVec3::splat(1.0)).unwrap();
    let spline = cellmarch_field::fit_closure(&QuadricBall, grid, &cellmarch_field::NoProgress).unwrap();
    let active = spline.active_cells(cellmarch_field::ActiveSearch::Exact, &cellmarch_field::NoProgress);
    let cam = camera(&spline, 128, 128);
    let r = 0.8f64;
    for (kind, want, own_tolerance) in [
        (Curvature::Mean, 1.0 / r, 1e-4),
        (Curvature::Gaussian, 1.0 / (r * r), 1e-4),
        (Curvature::Max, 1.0 / r, 3e-3),
    ] {
        let settings = by_curvature(kind);
        let frames = cpu_and_gpu(&spline, &active, &cam, &settings);
        for (what, frame) in frames {
            let own = frame.quantities.as_ref().expect("the traversal's curvatures").values();
            let host = curvatures(&frame, &cam, &spline, kind);
            let hits = frame.depth.iter().filter(|d| d.is_finite()).count();
            assert!(hits > 2000, "{what}: {hits} hit pixels");
            let (mut worst_own, mut worst_host) = (0.0f64, 0.0f64);
            for (n, (&v, h)) in own.iter().zip(&host).enumerate() {
                if !frame.depth[n].is_finite() {
                    continue;
                }
                let h = h.unwrap_or_else(|| panic!("{what} {kind:?}: the host finds none at hit {n}"));
                assert!(v.is_finite(), "{what} {kind:?}: the traversal finds none at hit {n}");
                worst_own = worst_own.max((f64::from(v) / want - 1.0).abs());
                worst_host = worst_host.max((h / want - 1.0).abs());
            }
            println!(
                "{what} {kind:?}: worst relative error over {hits} hits: own {worst_own:.1e}, host's {worst_host:.1e}"
            );
            assert!(worst_own < own_tolerance, "{what} {kind:?}: own {worst_own}");
            assert!(worst_host < 1e-4, "{what} {kind:?}: host's {worst_host}");
        }
    }
}

/// The torus (ring radius R = 0.6, tube r = 0.25, about the y axis), seen from
/// above: Gaussian curvature cos(phi) / (r (R + r cos phi)) is positive on the
/// outer side and negative on the inner side (away from the top circle where it
/// crosses zero), and everywhere within 10 % of its largest magnitude
/// 1 / (r (R - r)) of the formula (8 cells across the tube at 64^3).
#[test]
fn a_torus_has_positive_gaussian_curvature_outside_and_negative_inside() {
    let (spline, active) = scene(Scene::Torus, 64);
    let cam = Camera {
        eye: DVec3::new(0.0, 3.0, 0.3),
        target: DVec3::ZERO,
        ..camera(&spline, 128, 128)
    };
    let (big, small) = (0.6, 0.25);
    for (what, out) in [
        ("CPU", Some(on_cpu(&active, &cam, &exact()))),
        ("GPU", on_gpu(&spline, &active, &cam, &exact())),
    ] {
        let Some(out) = out else { continue };
        let k = curvatures(&out, &cam, &spline, Curvature::Gaussian);
        let (mut outer, mut inner, mut checked, mut worst) = (0, 0, 0, 0.0f64);
        for (n, value) in k.iter().enumerate() {
            let Some(value) = value else { continue };
            let p = hit_world(&cam, &out, n);
            let rho = (p.x * p.x + p.z * p.z).sqrt();
            let cos_phi = ((rho - big) / small).clamp(-1.0, 1.0);
            let want = cos_phi / (small * (big + small * cos_phi));
            if cos_phi > 0.2 {
                assert!(*value > 0.0, "{what}: outer side at {p}: {value}");
                outer += 1;
            } else if cos_phi < -0.2 {
                assert!(*value < 0.0, "{what}: inner side at {p}: {value}");
                inner += 1;
            }
            worst = worst.max((value - want).abs() * small * (big - small));
            checked += 1;
        }
        println!(
            "{what}: {outer} outer and {inner} inner pixels; worst error {worst:.3} of the largest |K| over {checked}"
        );
        assert!(worst < 0.1, "{what}: {worst}");
        assert!(outer > 500 && inner > 200, "{what}: {outer} outer, {inner} inner");
    }
}

/// Flat white on black: a pixel's linear value is the share of its rays that hit.
fn coverage_settings(aa: u32) -> RenderSettings {
    RenderSettings {
        aa,
        shading: Shading {
            ambient: 1.0,
            color: [1.0; 3],
            background: [0.0; 3],
            ..Shading::default()
        },
        ..exact()
    }
}

/// The area of pixel (px, py) (a unit square from (px, py)) inside the disc
/// of centre `c` and radius `r` (pixels), by the integral over x of the chord's
/// overlap with the pixel's rows (2000 strips: exact to about 1e-6).
fn disc_area(px: u32, py: u32, c: [f64; 2], r: f64) -> f64 {
    let strips = 2000;
    let (x0, y0) = (f64::from(px), f64::from(py));
    (0..strips)
        .map(|k| {
            let x = x0 + (k as f64 + 0.5) / strips as f64;
            let half = (r * r - (x - c[0]).powi(2)).max(0.0).sqrt();
            let (lo, hi) = ((c[1] - half).max(y0), (c[1] + half).min(y0 + 1.0));
            (hi - lo).max(0.0) / strips as f64
        })
        .sum()
}

fn linear(code: u8) -> f64 {
    let c = f64::from(code) / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// `--aa 4` on the ball seen along an axis (its silhouette a disc of radius
/// tan(asin(0.8 / D)) / tan(fov / 2) half-heights): each edge pixel's
/// coverage is the disc's area fraction within 0.1 on the CPU and on the GPU,
/// where without anti-aliasing it is 0 or 1; the two agree within 1/8.
#[test]
fn anti_aliasing_gives_each_edge_pixel_the_discs_area_fraction() {
    let (spline, active) = scene(Scene::Sphere, 64);
    let size = 64;
    let cam = Camera {
        eye: DVec3::new(0.0, 0.0, 3.0),
        target: DVec3::ZERO,
        fov_degrees: 40.0,
        ..camera(&spline, size, size)
    };
    let half = f64::from(size) / 2.0;
    let radius = (0.8f64 / 3.0).asin().tan() / (20f64.to_radians().tan()) * half;
    let fields = HitFields {
        shape: &spline,
        values: None,
    };
    let sparse = SparseCells::new(&active).unwrap();
    let cpu = |aa| {
        render_antialiased::<cellmarch_render::RenderError>(&cam, &coverage_settings(aa), fields, |c| {
            Ok(render_sparse(&sparse, c, &coverage_settings(aa)))
        })
        .unwrap()
        .0
    };
    let ctx = gpu();
    let gpu_frame = |aa| {
        let ctx = ctx.as_ref()?;
        let mut r = GpuRenderer::new(ctx, &spline, &active, coverage_settings(aa), &cam).unwrap();
        Some(
            render_antialiased::<cellmarch_render::RenderError>(&cam, &coverage_settings(aa), fields, |c| {
                Ok(r.render(c, 1)?.0)
            })
            .unwrap()
            .0,
        )
    };
    let (plain, smooth) = (cpu(1), cpu(4));
    let smooth_gpu = gpu_frame(4);
    let (mut edges, mut worst, mut worst_plain, mut worst_gpu_cpu) = (0, 0.0f64, 0.0f64, 0.0f64);
    for py in 0..size {
        for px in 0..size {
            let want = disc_area(px, py, [half, half], radius);
            let n = (py * size + px) as usize;
            if want > 0.02 && want < 0.98 {
                edges += 1;
                let got = linear(smooth.color[n][0]);
                worst = worst.max((got - want).abs());
                worst_plain = worst_plain.max((linear(plain.color[n][0]) - want).abs());
                if let Some(g) = &smooth_gpu {
                    worst_gpu_cpu = worst_gpu_cpu.max((linear(g.color[n][0]) - got).abs());
                    let on_gpu = linear(g.color[n][0]);
                    assert!(
                        (on_gpu - want).abs() < 0.1,
                        "GPU pixel ({px}, {py}): {on_gpu} against {want}, CPU {got}"
                    );
                }
            }
        }
    }
    println!(
        "{edges} edge pixels: worst coverage error {worst:.3} with --aa 4, {worst_plain:.3} without; GPU - CPU {worst_gpu_cpu:.3}"
    );
    assert!(edges > 100, "{edges}");
    assert!(worst < 0.1, "{worst}");
    assert!(
        worst_plain > 0.3,
        "without anti-aliasing the edge is stepped: {worst_plain}"
    );
    assert!(worst_gpu_cpu <= 0.125, "{worst_gpu_cpu}");
    // Depth stays the pixel centre's.
    assert_eq!(smooth.depth, plain.depth);
}

/// The ball coloured by a second field on its grid, x + y + z sampled at the
/// cell centres and fitted (the quadratic spline reproduces a linear function):
/// unlit (ambient 1), each hit pixel shows viridis at the value of x + y + z at
/// its hit, within 2 codes of 255, on the CPU and the GPU: the host's pass,
/// and the traversals holding the field (`keep_values`), whose values at the
/// hits are x + y + z within 1e-5 (the CPU's, from f32 Bernstein forms) and
/// 1e-4 (the GPU's, in f32 from the eye's cell).
#[test]
fn a_second_field_colours_each_hit_by_its_value_there() {
    use cellmarch_field::{Volume, fit_volume};
    use cellmarch_render::{ColorMap, color_hits};
    let (spline, active) = scene(Scene::Sphere, 64);
    let g = *spline.grid();
    let mut data = Vec::new();
    for i in 0..64 {
        for j in 0..64 {
            for k in 0..64 {
                data.push(g.cell_centre([i, j, k]).element_sum() as f32);
            }
        }
    }
    let values = fit_volume(&Volume::new([64; 3], data).unwrap(), g).unwrap();
    let cam = camera(&spline, 96, 96);
    let range = [-1.5, 1.5];
    let settings = RenderSettings {
        shading: Shading {
            ambient: 1.0,
            color_by: ColorBy::Field,
            color_map: Some(ColorMap::Viridis),
            color_range: Some(range),
            ..Shading::default()
        },
        ..exact()
    };
    let fields = HitFields {
        shape: &spline,
        values: Some(&values),
    };
    let kept = on_cpu_holding(&active, &values, &cam, &settings);
    values_are_the_fields("CPU traversal", &kept, &cam, 1e-5);
    let gpu_kept = on_gpu_holding(&spline, &active, &values, &cam, &settings);
    // From f16 coefficients of the shape too: the second field's are f32.
    let half = RenderSettings {
        precision: cellmarch_render::Precision::F16,
        ..settings
    };
    if let (Some(full), Some(halved)) = (&gpu_kept, on_gpu_holding(&spline, &active, &values, &cam, &half)) {
        values_are_the_fields("GPU traversal", full, &cam, 1e-4);
        values_are_the_fields("GPU traversal, f16 shape", &halved, &cam, 1e-4);
    }
    let frames = [
        Some(on_cpu(&active, &cam, &settings)),
        Some(kept),
        on_gpu(&spline, &active, &cam, &settings),
        gpu_kept,
    ];
    let names = ["CPU, host pass", "CPU traversal", "GPU, host pass", "GPU traversal"];
    for (what, frame) in names.iter().zip(frames) {
        let Some(mut out) = frame else { continue };
        let legend = color_hits(&mut out, &cam, &settings, fields)
            .unwrap()
            .expect("a legend");
        assert_eq!((legend.map, legend.range), (ColorMap::Viridis, range));
        let mut worst = 0;
        for n in (0..out.depth.len()).filter(|&n| out.is_hit(n)) {
            let p = hit_world(&cam, &out, n);
            let want = ColorMap::Viridis.srgb8((p.element_sum() - range[0]) / (range[1] - range[0]));
            for (got, want) in out.color[n].iter().zip(want) {
                worst = worst.max(got.abs_diff(want));
            }
        }
        println!(
            "{what}: {} hit pixels, worst colour difference {worst} codes",
            out.hit_count()
        );
        assert!(out.hit_count() > 1000 && worst <= 2, "{what}: {worst}");
    }
    let no_field = HitFields {
        shape: &spline,
        values: None,
    };
    let mut out = on_cpu(&active, &cam, &settings);
    assert!(matches!(
        color_hits(&mut out, &cam, &settings, no_field),
        Err(cellmarch_render::RenderError::BadSetting {
            what: "--color-by field",
            ..
        })
    ));
}

/// A second field fitted only in a band (the torus's, on the ball's grid)
/// has no value where it stores no coefficients: the traversals holding it
/// find none (NaN) at the hits where the host's pass finds none, and the
/// host's value where it finds one (within 1e-4 of the field's range), but
/// for 1 % of the hits (on a cell face, where the traversal takes the cell it
/// found the root in and the host the cell its rounded hit point falls in).
#[test]
fn a_band_limited_second_field_has_no_value_beyond_its_band() {
    let (spline, active) = scene(Scene::Sphere, 96);
    let (values, _) = scene(Scene::Torus, 96);
    assert_eq!(values.grid().dims, spline.grid().dims);
    let cam = camera(&spline, 96, 96);
    let settings = RenderSettings {
        shading: Shading {
            color_by: ColorBy::Field,
            ..Shading::default()
        },
        ..exact()
    };
    let fields = HitFields {
        shape: &spline,
        values: Some(&values),
    };
    let mut frames = vec![("CPU", on_cpu_holding(&active, &values, &cam, &settings))];
    frames.extend(on_gpu_holding(&spline, &active, &values, &cam, &settings).map(|f| ("GPU", f)));
    for (what, frame) in frames {
        let host = hit_values(&frame, &cam, ColorBy::Field, fields).unwrap();
        let found = &frame.quantities.as_ref().expect("the traversal's values").values();
        let scale = host.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
        let (mut none, mut some, mut differ) = (0, 0, 0);
        for (n, want) in host.iter().enumerate().filter(|&(n, _)| frame.is_hit(n)) {
            let got = found[n];
            match want {
                None if got.is_nan() => none += 1,
                Some(w) if (f64::from(got) - w).abs() <= 1e-4 * scale => some += 1,
                _ => differ += 1,
            }
        }
        println!("{what}: {none} hits without a value, {some} with the host's, {differ} differ");
        assert!(none > 100 && some > 100, "{what}: both kinds of hit");
        assert!(differ * 100 <= none + some, "{what}: {differ} differ");
    }
}

/// Checks that a traversal found the second field x + y + z at each hit of
/// `frame` within `tolerance`.
fn values_are_the_fields(what: &str, frame: &RenderOutput, cam: &Camera, tolerance: f64) {
    let found = frame.quantities.as_ref().expect("the traversal's values");
    assert_eq!(found.of, ColorBy::Field);
    let mut worst = 0.0f64;
    let hits: Vec<usize> = (0..frame.depth.len()).filter(|&n| frame.is_hit(n)).collect();
    for &n in &hits {
        let want = hit_world(cam, frame, n).element_sum();
        worst = worst.max((f64::from(found.values()[n]) - want).abs());
    }
    println!("{what}: {} hits, values within {worst:e} of x + y + z", hits.len());
    assert!(hits.len() > 1000 && worst < tolerance, "{what}: {worst}");
}

/// The sparse traversals (the CPU's, and the GPU's where a device runs) find
/// the curvature in the hit's cell itself (from its f32 Bernstein form) when
/// the frame is coloured by curvature: on
/// the torus, each kind within 1e-3 of the host's from the field (relative to
/// the kind's largest value) at 99 % of the hits, and the coloured pictures
/// within 2 codes of each other but for 1 % of them. The rest are hits on a
/// cell face, where the Hessian of the quadratic pieces jumps: the traversal
/// takes the cell it found the root in, the host the cell its rounded hit
/// point falls in. Not from the GPU's f16 coefficients, whose second
/// differences are too coarse.
#[test]
fn the_traversal_finds_the_hits_curvature_as_the_host_does() {
    let (spline, active) = scene(Scene::Torus, 48);
    let cam = camera(&spline, 128, 128);
    let fields = HitFields {
        shape: &spline,
        values: None,
    };
    for kind in [Curvature::Mean, Curvature::Gaussian, Curvature::Max] {
        let settings = by_curvature(kind);
        let frames = cpu_and_gpu(&spline, &active, &cam, &settings);
        // Not from f16 coefficients: the host finds it.
        let half = RenderSettings {
            precision: cellmarch_render::Precision::F16,
            ..settings
        };
        if let Some(f16) = on_gpu(&spline, &active, &cam, &half) {
            assert!(f16.quantities.is_none(), "no curvature from f16 coefficients");
        }
        for (name, frame) in frames {
            traversal_curvature_is_the_hosts(name, kind, frame, &cam, &settings, fields);
        }
    }
}

/// The CPU traversal colours its hits itself, from the frame's percentiles
/// or a range given, as `color_hits` colours the same values: `color_hits`
/// leaves such a frame as it is when asked for the same map and range, and
/// recolours it, to the same pixels the traversal gives with that range, when
/// asked for another (as later anti-aliasing samples are).
#[test]
fn the_cpu_traversal_colours_its_hits_as_color_hits_does() {
    let (spline, active) = scene(Scene::Torus, 32);
    let cam = camera(&spline, 96, 96);
    let fields = HitFields {
        shape: &spline,
        values: None,
    };
    let settings = RenderSettings {
        shading: Shading {
            color_by: ColorBy::Curvature(Curvature::Mean),
            ..Default::default()
        },
        ..exact()
    };
    let coloured = on_cpu(&active, &cam, &settings);
    let found = coloured.quantities.as_ref().expect("the traversal's curvature");
    let colored = found.colored.clone().expect("coloured by the traversal");
    assert_eq!(colored.shading, settings.shading);
    let legend = colored.legend;
    let hits = found.values().iter().filter(|v| !v.is_nan()).count();
    assert!(hits > 500, "{hits} hits");
    // The host's pass over the same values colours the same pixels.
    let mut by_host = coloured.clone();
    by_host.quantities.as_mut().unwrap().colored = None;
    by_host.color.fill([0, 0, 0, 0]);
    let host_legend = cellmarch_render::color_hits(&mut by_host, &cam, &settings, fields).unwrap();
    assert_eq!(host_legend.as_ref(), Some(&legend));
    let plain = on_cpu(&active, &cam, &exact());
    for (n, v) in found.values().iter().enumerate() {
        match v.is_nan() {
            true => assert_eq!(coloured.color[n], plain.color[n], "pixel {n} without a value"),
            false => assert_eq!(coloured.color[n], by_host.color[n], "pixel {n}"),
        }
    }
    // Asked again alike: left as it is.
    let mut again = coloured.clone();
    assert_eq!(
        cellmarch_render::color_hits(&mut again, &cam, &settings, fields).unwrap(),
        Some(legend.clone())
    );
    assert_eq!(again.color, coloured.color);
    // Asked for another range: recoloured as the traversal colours with it.
    let narrow = [legend.range[0] / 2.0, legend.range[1] / 2.0];
    let given = RenderSettings {
        shading: Shading {
            color_range: Some(narrow),
            ..settings.shading
        },
        ..settings
    };
    let mut recoloured = coloured.clone();
    let l = cellmarch_render::color_hits(&mut recoloured, &cam, &given, fields).unwrap();
    assert_eq!(l.map(|l| l.range), Some(narrow));
    let direct = on_cpu(&active, &cam, &given);
    assert_eq!(recoloured.color, direct.color);
    assert_ne!(recoloured.color, coloured.color, "the range changed the colours");
    // A frame coloured with a range given, asked for the frame's own: as the
    // traversal colours it with the frame's range.
    let mut own = direct.clone();
    let l = cellmarch_render::color_hits(&mut own, &cam, &settings, fields).unwrap();
    assert_eq!(l, Some(legend));
    assert_eq!(own.color, coloured.color);
    // Asked for the surface's colour: its hits shaded as the surface again,
    // from the frame's normals (within a code of the plain frame's).
    let surface = RenderSettings {
        shading: Shading {
            color_by: ColorBy::Surface,
            ..settings.shading
        },
        ..settings
    };
    let mut shaded = coloured.clone();
    assert_eq!(
        cellmarch_render::color_hits(&mut shaded, &cam, &surface, fields).unwrap(),
        None
    );
    let worst = (shaded.color.iter().zip(&plain.color))
        .flat_map(|(a, b)| a.iter().zip(b).map(|(x, y)| x.abs_diff(*y)))
        .max();
    assert!(worst <= Some(1), "{worst:?}");
}

/// The check of [`the_traversal_finds_the_hits_curvature_as_the_host_does`]
/// on one renderer's frame.
fn traversal_curvature_is_the_hosts(
    name: &str,
    kind: Curvature,
    frame: RenderOutput,
    cam: &Camera,
    settings: &RenderSettings,
    fields: HitFields<'_>,
) {
    let spline = fields.shape;
    let found = frame.quantities.as_ref().expect("the traversal's curvature");
    assert_eq!(found.of, ColorBy::Curvature(kind));
    let host = curvatures(&frame, cam, spline, kind);
    let scale = host.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    let (mut compared, mut close) = (0, 0);
    for (n, (&got, want)) in found.values().iter().zip(&host).enumerate() {
        match want {
            Some(w) => {
                compared += 1;
                close += usize::from((f64::from(got) - w).abs() < 1e-3 * scale);
            }
            None => assert!(
                got.is_nan() || !frame.is_hit(n),
                "{kind:?} pixel {n}: {got} without a hit"
            ),
        }
    }
    println!("{name} {kind:?}: {close} of {compared} hits within 1e-3 of {scale}");
    assert!(compared > 1000, "{compared} hits compared");
    assert!(close * 100 >= compared * 99, "{kind:?}: {close} of {compared} close");
    // The picture from the traversal's values and from the host's.
    let mut theirs = frame.clone();
    theirs.quantities = None;
    let (mut ours, mut host_coloured) = (frame, theirs);
    cellmarch_render::color_hits(&mut ours, cam, settings, fields).unwrap();
    cellmarch_render::color_hits(&mut host_coloured, cam, settings, fields).unwrap();
    let differing = ours
        .color
        .iter()
        .zip(&host_coloured.color)
        .filter(|(a, b)| a.iter().zip(b.iter()).any(|(x, y)| x.abs_diff(*y) > 2))
        .count();
    println!("{name} {kind:?}: {differing} pixels' colours differ by more than 2 codes");
    assert!(differing * 100 <= compared, "{kind:?}: {differing} pixels differ");
}
