//! `cargo bench --bench seeing`: what looking into the data costs, as ratios to
//! a plain frame in one run. The holey sphere at `CELLMARCH_BENCH_SEEING_RES`
//! cells (default 128), `exact`, `CELLMARCH_BENCH_SEEING_SIZE` pixels square
//! (default 512), on the CPU sparse traversal and, where a device runs, the GPU
//! traversal; each figure the median of `CELLMARCH_BENCH_FRAMES` runs (default
//! 3) after a warm-up. Rows: the plain frame (read back); colouring its hits by
//! curvature and by a second field (the host's pass alone, and its share of the
//! frame); the anti-aliased picture at N = 2, 3, 4 (N^2 frames, and one more
//! for even N, with their read-backs).

use std::time::Instant;

use cellmarch::field::{NoProgress, Scene, Spline, fit_scene};
use cellmarch::render::{
    Camera, ColorBy, Curvature, GpuContext, GpuRenderer, HitFields, Method, RenderError, RenderOutput, RenderSettings,
    SparseCells, color_hits, render_antialiased, render_sparse,
};

fn var(name: &str, default: u32) -> u32 {
    std::env::var(name).ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}

/// The median of `runs` timings of `f`, milliseconds, after one warm-up.
fn median_ms(runs: u32, mut f: impl FnMut()) -> f64 {
    f();
    let mut t: Vec<f64> = (0..runs.max(1))
        .map(|_| {
            let started = Instant::now();
            f();
            started.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[t.len() / 2]
}

type Draw<'a> = Box<dyn FnMut(&Camera) -> RenderOutput + 'a>;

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
    let sparse = SparseCells::new(&active).expect("the cells fit");
    let mut renderers: Vec<(String, Draw)> = vec![(
        "CPU sparse".into(),
        Box::new(|c: &Camera| render_sparse(&sparse, c, &settings)),
    )];
    match GpuContext::from_env() {
        Ok(ctx) => {
            let label = format!("GPU traversal ({})", ctx.adapter.name);
            let mut r = GpuRenderer::new(&ctx, &spline, &active, settings, &camera).expect("the renderer");
            renderers.push((label, Box::new(move |c: &Camera| r.render(c, 1).expect("a frame").0)));
        }
        Err(e) => eprintln!("bench seeing: no GPU rows: {e}"),
    }
    println!("holey sphere {res}^3, exact, {size}x{size}; median of {runs} runs");
    println!();
    println!("| renderer | plain frame | curvature colouring | field colouring | --aa 2 | --aa 3 | --aa 4 |");
    println!("|---|---|---|---|---|---|---|");
    for (name, draw) in &mut renderers {
        row(name, draw, &camera, &settings, &spline, &values, runs);
    }
}

fn row(
    name: &str,
    draw: &mut Draw,
    camera: &Camera,
    settings: &RenderSettings,
    spline: &Spline,
    values: &Spline,
    runs: u32,
) {
    let plain = median_ms(runs, || {
        draw(camera);
    });
    let frame = draw(camera);
    let fields = HitFields {
        shape: spline,
        values: Some(values),
    };
    let colouring = |color_by| {
        let s = RenderSettings {
            shading: cellmarch::render::Shading {
                color_by,
                ..settings.shading
            },
            ..*settings
        };
        median_ms(runs, || {
            let mut out = frame.clone();
            color_hits(&mut out, camera, &s, fields).expect("coloured");
        })
    };
    let curvature = colouring(ColorBy::Curvature(Curvature::Mean));
    let field = colouring(ColorBy::Field);
    let mut aa = |n| {
        let s = RenderSettings { aa: n, ..*settings };
        median_ms(runs, || {
            render_antialiased::<RenderError>(camera, &s, fields, |c| Ok(draw(c))).expect("a picture");
        })
    };
    let share = |ms: f64| format!("{ms:.1} ms ({:.0} %)", 100.0 * ms / plain);
    let times = |ms: f64| format!("{ms:.0} ms ({:.1}x)", ms / plain);
    println!(
        "| {name} | {plain:.1} ms | {} | {} | {} | {} | {} |",
        share(curvature),
        share(field),
        times(aa(2)),
        times(aa(3)),
        times(aa(4))
    );
}
