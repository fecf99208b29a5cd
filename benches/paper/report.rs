//! The report: Markdown tables (stdout and `report.md`), `runs.csv`,
//! `settings.json` and the trade plots, in the report directory.

use std::fmt::Write as _;
use std::path::Path;

use cellmarch::field::io::write_atomically;

use crate::config::{BISECTION, Config, TABLE_STEPS};
use crate::measure::{Case, FINE_STEPS_PER_CELL, METHODS, MethodRun, Point, REFERENCE_TOLERANCE};
use crate::{paper_figures, pareto};

/// What the report says about where it was made.
pub struct Machine {
    pub adapter: wgpu::AdapterInfo,
    pub timing: String,
    pub cores: usize,
    pub memory_gib: f64,
    pub date: String,
    pub total_s: f64,
}

/// A Markdown table's header row and its separator.
fn header(out: &mut String, columns: &[String]) {
    let _ = writeln!(out, "| {} |", columns.join(" | "));
    let _ = writeln!(out, "|{}", "---|".repeat(columns.len()));
}

/// The columns of `fixed`, then one per method named by `per_method`, then `tail`.
fn columns(fixed: &[&str], per_method: impl Fn(&str) -> String, tail: &[&str]) -> Vec<String> {
    let fixed = fixed.iter().map(|c| c.to_string());
    let methods = METHODS.iter().map(|m| per_method(m.label));
    fixed.chain(methods).chain(tail.iter().map(|c| c.to_string())).collect()
}

fn mb(bytes: u64) -> String {
    format!("{:.1} MB", bytes as f64 / 1e6)
}

fn percent(share: f64) -> String {
    format!("{:.2} %", share * 100.0)
}

/// `12.3 ms (81 FPS, 7.9x)`, the speed-up against `base` ms where given.
fn speed(ms: f64, base: Option<f64>) -> String {
    let fps = 1e3 / ms;
    let fps = if fps >= 100.0 {
        format!("{fps:.0}")
    } else {
        format!("{fps:.1}")
    };
    match base {
        Some(b) => format!("{ms:.1} ms ({fps} FPS, {:.1}x)", b / ms),
        None => format!("{ms:.1} ms ({fps} FPS)"),
    }
}

/// Why a method has no figure: the paper's blank cell, with the reason.
fn blank(run: &MethodRun) -> String {
    format!("— ({})", run.blank.as_deref().unwrap_or("not measured"))
}

fn point_at(run: &MethodRun, steps: u32) -> Option<&Point> {
    run.points.iter().find(|p| p.steps.is_none_or(|m| m == steps))
}

fn conventional_ms(case: &Case, steps: u32) -> Option<f64> {
    point_at(case.run("conventional")?, steps).map(Point::median_ms)
}

/// Table 1 of one scene: rows grid x M, a column per method, and the paper's FPS.
fn table_1(out: &mut String, cases: &[&Case]) {
    let cols = columns(
        &["grid", "M"],
        str::to_string,
        &["paper: conventional", "paper: proposed"],
    );
    header(out, &cols);
    for case in cases {
        for steps in TABLE_STEPS {
            let base = conventional_ms(case, steps);
            let cells: Vec<String> = case
                .runs
                .iter()
                .map(|run| match point_at(run, steps) {
                    Some(p) if run.method.key == "conventional" => speed(p.median_ms(), None),
                    Some(p) => speed(p.median_ms(), base),
                    None => blank(run),
                })
                .collect();
            let paper = paper_figures::table_1(&case.scene, case.res, steps);
            let paper_conventional = paper.map_or("".to_string(), |f| match f.conventional {
                Some(c) => format!("{c:.0} FPS"),
                None => "— (over its device's memory)".to_string(),
            });
            let paper_proposed = paper.map_or("".to_string(), |f| match f.conventional {
                Some(c) => format!("{:.0} FPS ({:.1}x)", f.proposed, f.proposed / c),
                None => format!("{:.0} FPS", f.proposed),
            });
            let _ = writeln!(
                out,
                "| {}^3 | {steps} | {} | {paper_conventional} | {paper_proposed} |",
                case.res,
                cells.join(" | ")
            );
        }
    }
}

/// Table 2: active cells and device memory per method.
fn table_2(out: &mut String, cases: &[Case]) {
    let fixed = ["scene", "grid", "active cells (share)", "paper's active cells (share)"];
    header(out, &columns(&fixed, |m| format!("{m} bytes (saved)"), &[]));
    for case in cases {
        let conventional = case.run("conventional").and_then(|r| r.bytes.or(r.needed));
        let share = |n: u64| percent(n as f64 / case.cells as f64);
        let paper =
            paper_figures::table_2(&case.scene, case.res).map_or("".to_string(), |n| format!("{n} ({})", share(n)));
        let bytes: Vec<String> = case
            .runs
            .iter()
            .map(|run| match (run.bytes, run.needed, conventional) {
                (Some(b), _, Some(c)) if run.method.key != "conventional" => {
                    format!("{} ({})", mb(b), percent(1.0 - b as f64 / c as f64))
                }
                (Some(b), _, _) => mb(b),
                (None, Some(n), _) => format!("— (would need {})", mb(n)),
                (None, None, _) => blank(run),
            })
            .collect();
        let _ = writeln!(
            out,
            "| {} | {}^3 | {} ({}) | {paper} | {} |",
            case.scene,
            case.res,
            case.active,
            share(case.active as u64),
            bytes.join(" | ")
        );
    }
}

/// Pareto membership of every point of a case, in `case.points()` order.
pub fn pareto_flags(case: &Case) -> Vec<bool> {
    let pts: Vec<(f64, f64)> = case.points().map(|p| (p.median_ms(), p.accuracy.p99_pixel)).collect();
    let mut flags = vec![false; pts.len()];
    for n in pareto::front(&pts) {
        flags[n] = true;
    }
    flags
}

/// Every point with its accuracy.
fn detail(out: &mut String, cases: &[Case]) {
    let cols = [
        "scene",
        "grid",
        "method",
        "M",
        "frame ms: median [min–max] (frames)",
        "FPS",
        "speed-up",
        "missed",
        "extra",
        "depth error median / p99 (cells)",
        "p99 pixel error (cells)",
        "Pareto",
    ];
    header(out, &cols.map(String::from));
    for case in cases {
        for (p, front) in case.points().zip(pareto_flags(case)) {
            let ms = p.median_ms();
            let up = match (p.steps.and_then(|m| conventional_ms(case, m)), p.method.key) {
                (Some(b), key) if key != "conventional" => format!("{:.1}x", b / ms),
                _ => "".to_string(),
            };
            let a = &p.accuracy;
            let _ = writeln!(
                out,
                "| {} | {}^3 | {} | {} | {ms:.2} [{:.2}–{:.2}] ({}) | {:.1} | {up} | {} | {} | {:.1e} / {:.1e} | {:.1e} | {} |",
                case.scene,
                case.res,
                p.method.label,
                p.steps.map_or("-".to_string(), |m| m.to_string()),
                p.min_ms(),
                p.max_ms(),
                p.frames_ms.len(),
                1e3 / ms,
                percent(a.missed_share()),
                percent(a.extra_share()),
                a.median_depth,
                a.p99_depth,
                a.p99_pixel,
                if front { "yes" } else { "" }
            );
        }
        for run in case.runs.iter().filter(|r| r.blank.is_some()) {
            let _ = writeln!(
                out,
                "| {} | {}^3 | {} | | {} | | | | | | | |",
                case.scene,
                case.res,
                run.method.label,
                blank(run)
            );
        }
    }
}

fn reference_checks(out: &mut String, cases: &[Case]) {
    let cols = [
        "scene",
        "grid",
        "fit s",
        "search s",
        "reference hit pixels",
        "reference ms (CPU)",
        "fine march M",
        "its missed / extra pixels",
        "its depth error p99 / max (cells)",
        "f32 depth step (cells)",
        "confirmed",
    ];
    header(out, &cols.map(String::from));
    for c in cases {
        let r = &c.reference;
        let _ = writeln!(
            out,
            "| {} | {}^3 | {:.1} | {:.2} | {} | {:.0} | {} | {} / {} | {:.1e} / {:.1e} | {:.1e} | {} |",
            c.scene,
            c.res,
            c.fit_s,
            c.search_s,
            r.hits,
            r.ms,
            r.fine_steps,
            r.fine.missed,
            r.fine.extra,
            r.fine.p99_depth,
            r.fine.max_depth,
            r.depth_ulp,
            if r.agrees() { "yes" } else { "**no**" }
        );
    }
}

/// The whole report as Markdown.
pub fn markdown(config: &Config, machine: &Machine, cases: &[Case]) -> String {
    let mut out = String::new();
    let a = &machine.adapter;
    let _ = writeln!(out, "# cellmarch paper bench\n");
    let _ = writeln!(
        out,
        "`cargo bench --bench paper`, profile `{}`, {}, {} s in all. Adapter: {} ({:?}, {:?}, driver {} {}); \
         machine: {} cores, {:.0} GiB. Image {}x{}, the default framing of each domain; {BISECTION} bisections; \
         up to {} frames per point after one warm-up frame per renderer (fewer once a point has taken {} s); \
         frame times from {}.\n",
        config.profile.name(),
        machine.date,
        machine.total_s.round(),
        a.name,
        a.backend,
        a.device_type,
        a.driver,
        a.driver_info,
        machine.cores,
        machine.memory_gib,
        config.size,
        config.size,
        config.frames,
        config.budget_s,
        machine.timing
    );
    for note in &config.notes {
        let _ = writeln!(out, "Note: {note}.\n");
    }
    let _ = writeln!(
        out,
        "## Table 1: frame time, FPS and the speed-up over `conventional` at the same M\n\n\
         `exact` has no M: its one time is repeated on each row, with its speed-up over `conventional` at that row's M. \
         The paper's columns are its Table 1 (RTX 3090, 1440x1440).\n"
    );
    let mut scenes: Vec<&str> = cases.iter().map(|c| c.scene.as_str()).collect();
    scenes.dedup();
    for scene in &scenes {
        let _ = writeln!(out, "### {scene}\n");
        let of: Vec<&Case> = cases.iter().filter(|c| c.scene == *scene).collect();
        table_1(&mut out, &of);
        out.push('\n');
    }
    let _ = writeln!(
        out,
        "## Table 2: active cells and device memory\n\n\
         Saved: against `conventional`'s dense cells (what it would need where it does not fit).\n"
    );
    table_2(&mut out, cases);
    let _ = writeln!(
        out,
        "\n## Accuracy and every measured point\n\n\
         Against a reference render: `exact` on the CPU at a tolerance of {REFERENCE_TOLERANCE:e} cells. Missed: \
         pixels the reference hits and the run does not; extra: the other way round; both as a share of the \
         reference's hit pixels. Depth error: |Z - Z_ref| over pixels both hit, in cells. p99 pixel error: the \
         99th percentile over pixels either hits of that error up to 1 cell, a missed or extra pixel counting 1 cell; \
         Pareto: no other point of the same scene and grid is both faster and at most as wrong by this measure.\n"
    );
    detail(&mut out, cases);
    let _ = writeln!(
        out,
        "\n## The reference, checked\n\n\
         Each reference is compared with a CPU march of {FINE_STEPS_PER_CELL} steps per cell edge and 40 bisections \
         over the same active cells. Depths are stored as f32: errors below the f32 depth step (the largest gap \
         between neighbouring f32 values at the reference's depths, in cells) are rounding, not method error. \
         Confirmed: at most one pixel in a thousand differs, and the p99 depth error is below 1e-3 cells or four \
         f32 depth steps.\n"
    );
    reference_checks(&mut out, cases);
    let _ = writeln!(
        out,
        "\n## The trade\n\nFrame time against p99 pixel error, one curve per method, one panel per grid, the Pareto front in black (`runs.csv` has every point):\n"
    );
    for scene in &scenes {
        let _ = writeln!(out, "![{scene}](trade-{scene}.svg)\n");
    }
    out
}

/// Every point as CSV.
pub fn csv(cases: &[Case]) -> String {
    let mut out = String::from(
        "scene,grid,method,steps,frames,median_ms,min_ms,max_ms,fps,hit_pixels,reference_hits,missed,extra,\
         missed_share,extra_share,median_depth_cells,p99_depth_cells,max_depth_cells,p99_pixel_error_cells,pareto,device_bytes\n",
    );
    for case in cases {
        for (p, front) in case.points().zip(pareto_flags(case)) {
            let a = &p.accuracy;
            let bytes = case.run(p.method.key).and_then(|r| r.bytes).unwrap_or(0);
            let _ = writeln!(
                out,
                "{},{},{},{},{},{:.4},{:.4},{:.4},{:.3},{},{},{},{},{:.6},{:.6},{:e},{:e},{:e},{:e},{},{}",
                case.scene,
                case.res,
                p.method.key,
                p.steps.map_or(String::new(), |m| m.to_string()),
                p.frames_ms.len(),
                p.median_ms(),
                p.min_ms(),
                p.max_ms(),
                1e3 / p.median_ms(),
                p.hits,
                a.reference_hits,
                a.missed,
                a.extra,
                a.missed_share(),
                a.extra_share(),
                a.median_depth,
                a.p99_depth,
                a.max_depth,
                a.p99_pixel,
                front,
                bytes
            );
        }
    }
    out
}

/// The settings and adapter, for attaching to a question.
pub fn settings_json(config: &Config, machine: &Machine) -> String {
    let a = &machine.adapter;
    let value = serde_json::json!({
        "command": "cargo bench --bench paper",
        "profile": config.profile.name(),
        "date": machine.date,
        "scenes": config.scenes.iter().map(|s| s.name().to_string()).collect::<Vec<_>>(),
        "swept_scenes": config.sweep_scenes,
        "grids": config.grids,
        "image": [config.size, config.size],
        "table_steps": TABLE_STEPS,
        "sweep_steps": config.sweep,
        "bisection": BISECTION,
        "exact_tolerance_cells": cellmarch::render::exact::DEFAULT_TOLERANCE,
        "reference_tolerance_cells": REFERENCE_TOLERANCE,
        "frames_per_point": config.frames,
        "budget_s_per_point": config.budget_s,
        "timing": machine.timing,
        "adapter": {
            "name": a.name, "backend": format!("{:?}", a.backend), "device_type": format!("{:?}", a.device_type),
            "driver": a.driver, "driver_info": a.driver_info, "vendor": a.vendor, "device": a.device,
        },
        "machine": { "cores": machine.cores, "memory_gib": machine.memory_gib },
        "notes": config.notes,
    });
    serde_json::to_string_pretty(&value).expect("plain values") + "\n"
}

/// Writes `text` to `dir/name` atomically.
pub fn write(dir: &Path, name: &str, text: &str) -> Result<(), String> {
    let path = dir.join(name);
    write_atomically(&path, |w| w.write_all(text.as_bytes())).map_err(|e| e.to_string())
}
