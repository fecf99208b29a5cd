//! `cargo bench --bench paper`: the experiment of Ren & Nakata 2024 (Tables 1
//! and 2) on this machine, with accuracy, and the trade between speed and error.
//!
//! For each scene (the holey sphere, and the Venus and Armadillo scans of
//! `../shared/data` where it is found) and grid (32^3, 128^3, 512^3), every
//! method (`conventional`; `proposed` in the paper's layout and the compact
//! one; `exact`, which has no M) renders the default framing at M = 50, 500
//! and 5000, and on the swept scenes at every M of the sweep (10 to 20000).
//! Each point is timed (median and range over repeated frames, GPU timestamps
//! where the adapter has them) and compared with a CPU `exact` reference at a
//! tight tolerance, itself checked against a fine CPU march. The tables go to
//! stdout and, with `runs.csv`, `settings.json` and a trade plot per scene, to
//! the report directory (`target/cellmarch-bench/`).
//!
//! Variables: `CELLMARCH_BENCH` (`quick`, the default on a CPU adapter:
//! 256x256, 3 frames per point, the sweep on the first scene only; `full`, the
//! default elsewhere: 1440x1440, 10 frames, every scene swept),
//! `CELLMARCH_BENCH_SCENES` (built-in scene names, `venus`, `armadillo`, or
//! paths of `.obj`/`.ply` files, comma-separated), `CELLMARCH_BENCH_RES`,
//! `CELLMARCH_BENCH_SIZE`, `CELLMARCH_BENCH_SWEEP` (M values),
//! `CELLMARCH_BENCH_SWEEP_SCENES` (how many of the scenes, from the first, are
//! swept), `CELLMARCH_BENCH_FRAMES`, `CELLMARCH_BENCH_BUDGET` (seconds after
//! which a point stops repeating frames), `CELLMARCH_BENCH_OUT` (the report
//! directory).

mod config;
mod measure;
mod paper_figures;
mod pareto;
mod plot;
mod report;

use std::time::Instant;

use cellmarch::render::GpuContext;

fn main() {
    if !cellmarch_testkit::bench_requested("paper") {
        return;
    }
    let started = Instant::now();
    let ctx = GpuContext::from_env().unwrap_or_else(|e| {
        eprintln!("bench paper: {e}; install mesa-vulkan-drivers or set WGPU_BACKEND");
        std::process::exit(1)
    });
    let config = config::Config::from_env(ctx.adapter.device_type == wgpu::DeviceType::Cpu);
    eprintln!(
        "bench paper: profile {}, {} scenes, grids {:?}, {}x{} on {}; report in {}",
        config.profile.name(),
        config.scenes.len(),
        config.grids,
        config.size,
        config.size,
        ctx.adapter.name,
        config.out.display()
    );
    let mut cases = Vec::new();
    for (n, scene) in config.scenes.iter().enumerate() {
        let steps = config.steps_of(n);
        for &res in &config.grids {
            match measure::case(&ctx, &config, scene, res, &steps) {
                Ok(case) => cases.push(case),
                Err(e) => {
                    eprintln!("bench paper: {} at {res}^3: {e}", scene.name());
                    std::process::exit(1)
                }
            }
        }
    }
    let machine = report::Machine {
        adapter: ctx.adapter.clone(),
        timing: if ctx.timestamps {
            "GPU timestamps".into()
        } else {
            "the wall clock (the adapter has no timestamps)".into()
        },
        cores: std::thread::available_parallelism().map_or(1, |n| n.get()),
        memory_gib: memory_gib(),
        date: today(),
        total_s: started.elapsed().as_secs_f64(),
    };
    if let Err(e) = write_report(&config, &machine, &cases) {
        eprintln!("bench paper: {}: {e}", config.out.display());
        std::process::exit(1)
    }
}

/// Prints the tables and writes the report directory.
fn write_report(config: &config::Config, machine: &report::Machine, cases: &[measure::Case]) -> Result<(), String> {
    let markdown = report::markdown(config, machine, cases);
    println!("{markdown}");
    std::fs::create_dir_all(&config.out).map_err(|e| e.to_string())?;
    report::write(&config.out, "report.md", &markdown)?;
    report::write(&config.out, "runs.csv", &report::csv(cases))?;
    report::write(&config.out, "settings.json", &report::settings_json(config, machine))?;
    let mut scenes: Vec<&str> = cases.iter().map(|c| c.scene.as_str()).collect();
    scenes.dedup();
    for scene in scenes {
        let of: Vec<&measure::Case> = cases.iter().filter(|c| c.scene == scene).collect();
        report::write(&config.out, &format!("trade-{scene}.svg"), &plot::trade(scene, &of)?)?;
    }
    eprintln!("bench paper: report written to {}", config.out.display());
    Ok(())
}

/// Total memory from `/proc/meminfo`, GiB (0 where it cannot be read).
fn memory_gib() -> f64 {
    let text = std::fs::read_to_string("/proc/meminfo").unwrap_or_default();
    let kib = text
        .lines()
        .find_map(|l| l.strip_prefix("MemTotal:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
        .unwrap_or(0.0);
    kib / (1024.0 * 1024.0)
}

/// Today's date (UTC) from the system clock, as YYYY-MM-DD.
fn today() -> String {
    let days = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs() / 86_400) as i64;
    // Howard Hinnant's civil-from-days.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02}")
}
