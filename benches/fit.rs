//! `cargo bench --bench fit`: fitting the scans of `../shared/data` with the
//! `distance` path (criterion), at `CELLMARCH_FIT_RES` cells (default
//! "64 128 256"; add 512 and 1024 for the scaling in docs/benchmarks.md, or use
//! `scripts/measure-fit.sh`, which also gives peak resident memory).
//!
//! Before timing each case the bench fits it once and prints the peak heap
//! bytes during the fit, counted by a wrapper around the system allocator.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use cellmarch::field::{FitMethod, NoProgress, Scan, ScanFitOptions, fit_scan, io};
use criterion::{Criterion, criterion_group};

/// The system allocator, counting live and peak bytes.
struct Counting;

static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

#[expect(unsafe_code, reason = "GlobalAlloc is an unsafe trait; this only forwards to System")]
// SAFETY: every call forwards to `System` with the caller's arguments unchanged.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // SAFETY: forwarded as is.
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            let live = LIVE.fetch_add(layout.size(), Ordering::Relaxed) + layout.size();
            PEAK.fetch_max(live, Ordering::Relaxed);
        }
        p
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        LIVE.fetch_sub(layout.size(), Ordering::Relaxed);
        // SAFETY: forwarded as is.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

fn resolutions() -> Vec<u32> {
    std::env::var("CELLMARCH_FIT_RES")
        .unwrap_or_else(|_| "64 128 256".into())
        .split_whitespace()
        .filter_map(|s| s.parse().ok())
        .collect()
}

fn fit(scan: &Scan, res: u32) -> usize {
    let grid = scan.domain(res).expect("a valid resolution");
    let options = ScanFitOptions {
        method: Some(FitMethod::Distance),
        ..Default::default()
    };
    let (spline, _) = fit_scan(scan, grid, &options, &NoProgress).expect("the scan fits");
    spline.coefficients().brick_count()
}

fn bench_fit(c: &mut Criterion) {
    let Some(shared) = cellmarch_testkit::shared_dir() else {
        return;
    };
    let mut group = c.benchmark_group("fit_distance");
    group.sample_size(10);
    for name in ["venus.ply", "armadillo.obj", "bunny.ply"] {
        let scan = io::read_scan(&shared.join("data").join(name)).expect("the shared scan reads");
        for res in resolutions() {
            let before = LIVE.load(Ordering::Relaxed);
            PEAK.store(before, Ordering::Relaxed);
            let bricks = fit(&scan, res);
            let peak = PEAK.load(Ordering::Relaxed) - before;
            println!(
                "{name} at {res}^3: {bricks} bricks, peak heap {:.1} MB during the fit",
                peak as f64 / 1e6
            );
            group.bench_function(format!("{name}/{res}"), |b| b.iter(|| fit(&scan, res)));
        }
    }
    group.finish();
}

criterion_group!(benches, bench_fit);

fn main() {
    cellmarch_testkit::criterion_main("fit", benches);
}
