//! `cargo bench --bench seeing`: what looking into the data costs, as ratios to
//! a plain frame in one run. The holey sphere at `CELLMARCH_BENCH_SEEING_RES`
//! cells (default 128), `exact`, `CELLMARCH_BENCH_SEEING_SIZE` pixels square
//! (default 512), on the CPU sparse traversal and, where a device runs, the GPU
//! traversal; each figure the median of `CELLMARCH_BENCH_FRAMES` runs (default
//! 3) after a warm-up. Rows: the plain frame (read back); the frame clipped by
//! a plane through the centre facing the camera (the renderer's clipping); its
//! caps (the capped frame, drawn by the renderer where it can and finished by
//! the host's pass, less the clipped frame, and that as a share of the plain
//! frame); colouring by curvature and by a second field (the coloured frame,
//! the renderer's part and the host's, less the plain frame, and its share;
//! the renderers hold the second field, as `cellmarch render` has them);
//! these five timed in turn, run after run, so that the machine's drift falls
//! on all alike, each difference the median of the runs' differences; two
//! levels (0 and 0.02, a thinner shell inside the wall, at opacities 0.5 and
//! 1: both frames and their composite, against the plain frame); the
//! anti-aliased picture at N = 2, 3, 4 (N^2 frames, and one more for even N,
//! with their read-backs).

use std::time::Instant;

use cellmarch::field::{ActiveCells, NoProgress, Scene, Spline, fit_scene};
use cellmarch::render::{
    Camera, Clip, ClipPlane, ColorBy, Curvature, GpuContext, GpuRenderer, HitFields, Method, RenderError, RenderOutput,
    RenderSettings, SparseCells, cap_cuts, color_hits, composite_levels, render_antialiased, render_sparse,
};

fn var(name: &str, default: u32) -> u32 {
    std::env::var(name).ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}

/// The median of `runs` timings of `f`, milliseconds, after one warm-up.
fn median_ms(runs: u32, mut f: impl FnMut()) -> f64 {
    median(timings(runs, &mut [&mut f]).swap_remove(0))
}

/// The median of `v` (reordered).
fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The median over the runs of each run's `a` less its `b`: the difference
/// of two interleaved timings, run by run, so that the machine's slow drift
/// cancels.
fn median_difference(a: &[f64], b: &[f64]) -> f64 {
    median(a.iter().zip(b).map(|(a, b)| a - b).collect())
}

/// A renderer drawing a frame of a camera with settings.
type Draw<'a> = Box<dyn FnMut(&Camera, &RenderSettings) -> RenderOutput + 'a>;

fn main() {
    if !cellmarch_testkit::bench_requested("seeing") {
        return;
    }
    let res = var("CELLMARCH_BENCH_SEEING_RES", 128);
    let size = var("CELLMARCH_BENCH_SEEING_SIZE", 512);
    let runs = var("CELLMARCH_BENCH_FRAMES", 3);
    let spline = fit_scene(Scene::HoleySphere, res, &NoProgress).expect("the scene fits");
    let active = spline.active_cells(cellmarch::field::ActiveSearch::Exact, &NoProgress);
    // The second field: the shape's own, shifted (a field on the same grid).
    let values = spline.level_set(0.01);
    let g = spline.grid();
    let camera = Camera::framing(g.min, g.max(), size, size);
    let settings = RenderSettings {
        method: Method::Exact,
        ..Default::default()
    };
    // A second level inside the shell's wall (the field stores a band around 0).
    let inner = spline.level_set(0.02);
    let inner_active = inner.active_cells(cellmarch::field::ActiveSearch::Exact, &NoProgress);
    let gpu = GpuContext::from_env()
        .inspect_err(|e| eprintln!("bench seeing: no GPU rows: {e}"))
        .ok();
    let mut renderers = drawers(&spline, &active, Some(&values), &settings, &camera, gpu.as_ref());
    let seconds = drawers(&inner, &inner_active, None, &settings, &camera, gpu.as_ref());
    println!("holey sphere {res}^3, exact, {size}x{size}; median of {runs} runs");
    println!();
    println!(
        "| renderer | plain frame | clipped frame | caps | curvature colouring | field colouring | 2 levels | --aa 2 | --aa 3 | --aa 4 |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for ((name, draw), (_, second)) in renderers.iter_mut().zip(seconds) {
        let scene = Fields {
            spline: &spline,
            values: &values,
            second,
        };
        row(name, draw, scene, &camera, &settings, runs);
    }
}

/// The CPU sparse traversal of `active`, and where there is a device its GPU
/// traversal, holding the second field `values` where given.
fn drawers<'a>(
    spline: &'a Spline,
    active: &'a ActiveCells,
    values: Option<&Spline>,
    settings: &RenderSettings,
    camera: &Camera,
    gpu: Option<&'a GpuContext>,
) -> Vec<(String, Draw<'a>)> {
    let mut sparse = SparseCells::new(active).expect("the cells fit");
    // As `cellmarch render --clip` keeps them: the caps settled at each ray's entry.
    sparse.keep_sides(spline).expect("the sides fit");
    if let Some(values) = values {
        sparse.keep_values(values).expect("the second field fits");
    }
    let mut out: Vec<(String, Draw)> = vec![(
        "CPU sparse".into(),
        Box::new(move |c: &Camera, s: &RenderSettings| render_sparse(&sparse, c, s)),
    )];
    if let Some(ctx) = gpu {
        let label = format!("GPU traversal ({})", ctx.adapter.name);
        let mut r = GpuRenderer::holding(ctx, spline, active, values, *settings, camera).expect("the renderer");
        let draw = move |c: &Camera, s: &RenderSettings| {
            r.set_settings(*s).expect("the settings");
            r.render(c, 1).expect("a frame").0
        };
        out.push((label, Box::new(draw)));
    }
    out
}

/// The fields of a row: the shape, the second field to colour by, and the
/// second level's renderer.
struct Fields<'a> {
    spline: &'a Spline,
    values: &'a Spline,
    second: Draw<'a>,
}

/// `runs` timings of each of `fs`, milliseconds, after one warm-up each, run
/// in turn so that the machine's drift falls on all alike.
fn timings(runs: u32, fs: &mut [&mut dyn FnMut()]) -> Vec<Vec<f64>> {
    let mut times = vec![Vec::new(); fs.len()];
    for f in fs.iter_mut() {
        f();
    }
    for _ in 0..runs.max(1) {
        for (f, t) in fs.iter_mut().zip(&mut times) {
            let started = Instant::now();
            f();
            t.push(started.elapsed().as_secs_f64() * 1e3);
        }
    }
    times
}

fn row(name: &str, draw: &mut Draw, fields_of: Fields<'_>, camera: &Camera, settings: &RenderSettings, runs: u32) {
    let Fields {
        spline,
        values,
        mut second,
    } = fields_of;
    // A plane through the domain's centre, facing the camera: the front half cut away.
    let g = spline.grid();
    let normal = -camera.frame().forward;
    let plane = ClipPlane {
        normal,
        offset: normal.dot((g.min + g.max()) * 0.5),
    };
    let clipped_settings = RenderSettings {
        clip: Clip::new(&[plane], None).expect("a plane"),
        ..*settings
    };
    let fields = HitFields {
        shape: spline,
        values: Some(values),
    };
    let coloured = |color_by| RenderSettings {
        shading: cellmarch::render::Shading {
            color_by,
            ..settings.shading
        },
        ..*settings
    };
    let (curvature_settings, field_settings) =
        (coloured(ColorBy::Curvature(Curvature::Mean)), coloured(ColorBy::Field));
    let draw = std::cell::RefCell::new(draw);
    let frame = |s: &RenderSettings| (draw.borrow_mut())(camera, s);
    let t = timings(
        runs,
        &mut [
            &mut || {
                frame(settings);
            },
            &mut || {
                frame(&clipped_settings);
            },
            &mut || {
                cap_cuts(&mut frame(&clipped_settings), camera, &clipped_settings, spline);
            },
            &mut || {
                color_hits(&mut frame(&curvature_settings), camera, &curvature_settings, fields).expect("coloured");
            },
            &mut || {
                color_hits(&mut frame(&field_settings), camera, &field_settings, fields).expect("coloured");
            },
        ],
    );
    let (plain, clipped) = (median(t[0].clone()), median(t[1].clone()));
    let [caps, curvature, field] = [(2, 1), (3, 0), (4, 0)].map(|(a, b)| median_difference(&t[a], &t[b]));
    let levels = median_ms(runs, || {
        let layers = [(frame(settings), 0.5), (second(camera, settings), 1.0)];
        composite_levels(&layers, settings.shading.background).expect("composited");
    });
    let aa = |n| {
        let s = RenderSettings { aa: n, ..*settings };
        median_ms(runs, || {
            render_antialiased::<RenderError>(camera, &s, fields, |c| Ok((draw.borrow_mut())(c, &s)))
                .expect("a picture");
        })
    };
    let share = |ms: f64| format!("{ms:.1} ms ({:.0} %)", 100.0 * ms / plain);
    let extra = |ms: f64| format!("{ms:+.1} ms ({:+.0} %)", 100.0 * ms / plain);
    let times = |ms: f64| format!("{ms:.0} ms ({:.1}x)", ms / plain);
    println!(
        "| {name} | {plain:.1} ms | {} | {} | {} | {} | {} | {} | {} | {} |",
        share(clipped),
        extra(caps),
        extra(curvature),
        extra(field),
        times(levels),
        times(aa(2)),
        times(aa(3)),
        times(aa(4))
    );
}
