//! `cargo bench --bench iso`: a new isovalue on a 256^3 volume (criterion):
//! re-selecting its active cells from the isovalue index and uploading them,
//! against rebuilding the active set from scratch (the field shifted to f - c,
//! the search over every cell) and uploading it; each part also alone.
//!
//! `CELLMARCH_ISO_RES` (default 256) cells a side; the upload rows need
//! `WGPU_BACKEND` (skipped with a note where no adapter is found).

use std::time::Instant;

use cellmarch::field::{ActiveSearch, Grid, IsoIndex, NoProgress, Spline, Volume, fit_volume};
use cellmarch::render::{Camera, GpuContext, GpuRenderer, RenderSettings};
use criterion::{Criterion, criterion_group};
use glam::DVec3;

/// The isovalues the bench cycles through, so that each iteration asks for
/// another level than the one before.
const LEVELS: [f64; 4] = [0.3, 0.45, 0.6, 0.75];

/// A CT-like volume of `n`^3 samples: a dozen overlapping blobs of densities
/// up to about 1.3 on a zero background, so that each level is a different surface.
fn blobs(n: u32) -> Spline {
    let grid = Grid::new([n; 3], DVec3::splat(-1.0), DVec3::splat(1.0)).expect("a grid");
    let centres: Vec<(DVec3, f64, f64)> = (0..12)
        .map(|m| {
            let t = f64::from(m);
            let c = DVec3::new((t * 1.7).sin(), (t * 2.3).cos(), (t * 0.9 + 1.0).sin()) * 0.55;
            (
                c,
                0.18 + 0.04 * (t * 1.3).cos().abs(),
                0.6 + 0.4 * (t * 0.7).sin().abs(),
            )
        })
        .collect();
    let mut data = Vec::with_capacity((n as usize).pow(3));
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                let x = grid.min + (DVec3::new(i.into(), j.into(), k.into()) + 0.5) * grid.h;
                let v: f64 = centres
                    .iter()
                    .map(|(c, r, a)| a * (-(x - *c).length_squared() / (r * r)).exp())
                    .sum();
                data.push(v as f32);
            }
        }
    }
    fit_volume(&Volume { dims: [n; 3], data }, grid).expect("the volume fits")
}

fn bench_iso(c: &mut Criterion) {
    let res: u32 = std::env::var("CELLMARCH_ISO_RES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(256);
    let spline = blobs(res);
    let started = Instant::now();
    let index = IsoIndex::new(&spline, &NoProgress);
    println!(
        "{res}^3 volume: index of {} bricks built in {:.0} ms, {:.1} MB on the host",
        index.brick_count(),
        started.elapsed().as_secs_f64() * 1e3,
        index.bytes() as f64 / 1e6
    );
    for level in LEVELS {
        let cells = index
            .active_cells(&spline, level, ActiveSearch::Exact)
            .expect("indexed");
        println!(
            "  c = {level}: {} active cells, {:.1} MB of keys and coefficients",
            cells.len(),
            cells.memory().total() as f64 / 1e6
        );
    }
    let mut next = {
        let mut n = 0;
        move || {
            n += 1;
            LEVELS[n % LEVELS.len()]
        }
    };
    let mut group = c.benchmark_group(format!("isovalue_{res}"));
    group.sample_size(10);
    group.bench_function("reselect", |b| {
        b.iter(|| {
            index
                .active_cells(&spline, next(), ActiveSearch::Exact)
                .expect("indexed")
        })
    });
    group.bench_function("rebuild", |b| {
        b.iter(|| spline.level_set(next()).active_cells(ActiveSearch::Exact, &NoProgress))
    });
    let Some(ctx) = GpuContext::from_env().map_err(|e| println!("no upload rows: {e}")).ok() else {
        return;
    };
    let camera = Camera::framing(spline.grid().min, spline.grid().max(), 256, 256);
    let first = index
        .active_cells(&spline, LEVELS[0], ActiveSearch::Exact)
        .expect("indexed");
    let mut renderer = GpuRenderer::new(&ctx, &spline, &first, RenderSettings::default(), &camera).expect("a renderer");
    println!("adapter: {}", ctx.adapter.name);
    group.bench_function("reselect_and_upload", |b| {
        b.iter(|| {
            let cells = index
                .active_cells(&spline, next(), ActiveSearch::Exact)
                .expect("indexed");
            renderer.set_active_cells(&cells, &camera).expect("uploaded");
        })
    });
    group.bench_function("rebuild_and_upload", |b| {
        b.iter(|| {
            let cells = spline.level_set(next()).active_cells(ActiveSearch::Exact, &NoProgress);
            renderer.set_active_cells(&cells, &camera).expect("uploaded");
        })
    });
    group.finish();
}

criterion_group!(benches, bench_iso);

fn main() {
    cellmarch_testkit::criterion_main("iso", benches);
}
