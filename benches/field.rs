//! `cargo bench --bench field`: the CPU parts of the pipeline at several grid
//! resolutions (criterion), so that their growth with N shows: fitting a
//! built-in scene, extracting the active cells' polynomials (Bernstein and the
//! paper's monomials), the active-cell search (exact and sampled, s = 4), and
//! the root finding of one ray segment inside one cell (`proposed`'s march at
//! M = 500 and 5000 against `exact`'s isolation).
//!
//! `CELLMARCH_FIELD_RES` (default "32 64 128 256") grids of the holey sphere.

use cellmarch::field::{ActiveCells, ActiveSearch, NoProgress, Scene, Spline, fit_scene};
use cellmarch::render::exact::{DEFAULT_TOLERANCE, first_crossing, segment_bernstein};
use cellmarch::render::march_segment;
use criterion::{BenchmarkId, Criterion, criterion_group};
use glam::DVec3;

fn resolutions() -> Vec<u32> {
    std::env::var("CELLMARCH_FIELD_RES")
        .unwrap_or_else(|_| "32 64 128 256".into())
        .split_whitespace()
        .filter_map(|s| s.parse().ok())
        .collect()
}

/// Segments through active cells: (cell number, entry, exit) in cell-local
/// coordinates, along pseudo-random directions through pseudo-random points.
fn segments(active: &ActiveCells, count: usize) -> Vec<(usize, DVec3, DVec3)> {
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..count)
        .map(|n| {
            let cell = n * 7919 % active.len();
            let inside = DVec3::new(next(), next(), next());
            let d = DVec3::new(next() - 0.5, next() - 0.5, next() - 0.5).normalize();
            // Exit parameters of the unit cube along +d and -d from `inside`.
            let exit = |d: DVec3| {
                (0..3)
                    .map(|a| {
                        if d[a] > 0.0 {
                            (1.0 - inside[a]) / d[a]
                        } else {
                            -inside[a] / d[a]
                        }
                    })
                    .fold(f64::INFINITY, f64::min)
            };
            (cell, inside - d * exit(-d), inside + d * exit(d))
        })
        .collect()
}

fn bench_field(c: &mut Criterion) {
    let mut group = c.benchmark_group("field");
    group.sample_size(10);
    let fitted: Vec<(u32, Spline, ActiveCells)> = resolutions()
        .into_iter()
        .map(|res| {
            let spline = fit_scene(Scene::HoleySphere, res, &NoProgress).expect("the scene fits");
            let active = spline.active_cells(ActiveSearch::Exact, &NoProgress);
            println!("holey sphere at {res}^3: {} active cells", active.len());
            (res, spline, active)
        })
        .collect();
    for (res, spline, active) in &fitted {
        group.bench_with_input(BenchmarkId::new("fit", res), res, |b, &res| {
            b.iter(|| fit_scene(Scene::HoleySphere, res, &NoProgress).expect("fits"))
        });
        let cells: Vec<[u32; 3]> = (0..active.len()).map(|n| active.cell_index(n)).collect();
        group.bench_with_input(BenchmarkId::new("extract", res), &cells, |b, cells| {
            b.iter(|| {
                cells
                    .iter()
                    .filter_map(|&c| spline.cell_bernstein(c))
                    .map(|bern| bern.to_monomial().0[0])
                    .sum::<f32>()
            })
        });
        group.bench_with_input(BenchmarkId::new("search-exact", res), spline, |b, s| {
            b.iter(|| s.active_cells(ActiveSearch::Exact, &NoProgress).len())
        });
        group.bench_with_input(BenchmarkId::new("search-sampled-4", res), spline, |b, s| {
            b.iter(|| s.active_cells(ActiveSearch::Sampled { samples: 4 }, &NoProgress).len())
        });
        roots(&mut group, *res, active);
    }
    group.finish();
}

/// 4096 segments by each root finder; the march's step is the paper's
/// dd = diagonal / M, in cells sqrt(3) N / M.
fn roots(group: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>, res: u32, active: &ActiveCells) {
    let segs = segments(active, 4096);
    for steps in [500u32, 5000] {
        let dd = 3f64.sqrt() * f64::from(res) / f64::from(steps);
        group.bench_with_input(
            BenchmarkId::new(format!("root-march-{steps}"), res),
            &segs,
            |b, segs| {
                b.iter(|| {
                    segs.iter()
                        .filter_map(|&(n, p, q)| {
                            let cell = &active.cells()[n];
                            let length = (q - p).length();
                            let f = |t: f64| cell.eval(p + (q - p) * (t / length));
                            march_segment(f, 0.0, length, dd, 10)
                        })
                        .count()
                })
            },
        );
    }
    group.bench_with_input(BenchmarkId::new("root-exact", res), &segs, |b, segs| {
        b.iter(|| {
            segs.iter()
                .filter_map(|&(n, p, q)| {
                    let g = segment_bernstein(&active.cells()[n].to_f64(), p.to_array(), q.to_array());
                    first_crossing(&g, DEFAULT_TOLERANCE / (q - p).length())
                })
                .count()
        })
    });
}

criterion_group!(benches, bench_field);

fn main() {
    cellmarch_testkit::criterion_main("field", benches);
}
