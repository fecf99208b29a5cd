//! The checks behind cellmarch's fuzz targets, one function per target.
//!
//! Each takes the fuzzer's bytes, runs them through one reader (or the
//! command-line parser) and asserts what must hold for every input: no panic,
//! an error that names the file, and, where the input is accepted, a value the
//! rest of cellmarch can use (finite samples, faces within the vertices, a
//! field whose active cells can be searched). `cargo +nightly fuzz run TARGET
//! --features libfuzzer` runs a target (see `fuzz/README.md`); the tests in
//! `tests/regressions.rs` run every seed and every input a fuzzer ever
//! crashed on through the same checks, on stable Rust, in CI.

use std::ffi::OsString;
use std::os::unix::ffi::OsStringExt;
use std::path::Path;

use cellmarch_field::{ActiveSearch, FieldError, Grid, NoProgress, Scan, fit_volume, io};
use clap::Parser;

/// The command line of the `cellmarch` binary: its own crate, so that fuzzing
/// it needs neither eframe nor wgpu.
pub use cellmarch_cli as cli;

/// Fields of up to this many cells are also fitted or searched for their active cells.
const SMALL_FIELD_CELLS: u64 = 1 << 12;

/// Faces up to which a scan's holes are also traced.
const SMALL_SCAN_FACES: usize = 1 << 12;

/// Asserts that a refusal names the file it refuses.
fn names_the_file(result: Result<(), FieldError>, name: &str) {
    if let Err(e) = result {
        let message = e.to_string();
        assert!(message.contains(name), "the message does not name {name}: {message}");
    }
}

/// `.npy` volumes: an accepted volume has one finite sample per cell, and a small
/// one fits into a spline whose active cells can be searched.
pub fn npy(data: &[u8]) {
    let read = io::read_volume_npy_bytes(data, Path::new("fuzz.npy")).map(|volume| {
        let samples: u64 = volume.dims.iter().map(|&d| u64::from(d)).product();
        assert_eq!(volume.data.len() as u64, samples);
        assert!(volume.data.iter().all(|v| v.is_finite()), "a sample is not finite");
        if samples <= SMALL_FIELD_CELLS {
            let d = volume.dims;
            let grid = Grid::new(
                d,
                glam::DVec3::ZERO,
                glam::DVec3::new(d[0] as f64, d[1] as f64, d[2] as f64),
            )
            .expect("a grid of the volume's shape");
            let spline = fit_volume(&volume, grid).expect("a finite volume fits");
            spline.active_cells(ActiveSearch::Exact, &NoProgress);
        }
    });
    names_the_file(read, "fuzz.npy");
}

/// `.cmf` fields: an accepted field evaluates finite (or outside its stored
/// band) and a small one can be searched for its active cells. Each input is
/// also tried with its checksum made right, so that mutations reach the bricks
/// behind it.
pub fn cmf(data: &[u8]) {
    check_cmf(data);
    if let Some(body) = data.len().checked_sub(4) {
        let mut fixed = data.to_vec();
        let crc = crc32fast::hash(&fixed[..body]);
        fixed[body..].copy_from_slice(&crc.to_le_bytes());
        check_cmf(&fixed);
    }
}

fn check_cmf(data: &[u8]) {
    let read = io::load_cmf_bytes(data, Path::new("fuzz.cmf")).map(|spline| {
        let grid = *spline.grid();
        let centre = grid.min + grid.h * grid.dims_f64() * 0.5;
        if let Some(v) = spline.eval(centre) {
            assert!(v.is_finite(), "f at the centre is {v}");
        }
        if grid.cell_count() <= SMALL_FIELD_CELLS {
            spline.active_cells(ActiveSearch::Exact, &NoProgress);
            spline.active_cells(ActiveSearch::Sampled { samples: 2 }, &NoProgress);
        }
    });
    names_the_file(read, "fuzz.cmf");
}

/// What must hold for every accepted scan: faces within the vertices, a domain
/// for a grid, normals or a reason, and (for small scans) its holes traced.
fn check_scan(scan: &Scan) {
    let count = scan.positions().len();
    assert!(scan.triangles().iter().flatten().all(|&i| (i as usize) < count));
    assert!(scan.positions().iter().all(|p| p.is_finite()));
    let _ = scan.domain(16);
    let _ = scan.vertex_normals();
    if scan.triangles().len() <= SMALL_SCAN_FACES {
        scan.holes();
    }
}

/// `.obj` scans through `tobj`.
pub fn obj(data: &[u8]) {
    names_the_file(
        io::read_obj_bytes(data, Path::new("fuzz.obj")).map(|s| check_scan(&s)),
        "fuzz.obj",
    );
}

/// `.ply` scans through `ply-rs-bw`.
pub fn ply(data: &[u8]) {
    names_the_file(
        io::read_ply_bytes(data, Path::new("fuzz.ply")).map(|s| check_scan(&s)),
        "fuzz.ply",
    );
}

/// The words of a command line in fuzzer bytes: split at NUL bytes (any other
/// byte, invalid UTF-8 included, belongs to a word), after the program's name.
pub fn command_words(data: &[u8]) -> Vec<OsString> {
    std::iter::once(OsString::from("cellmarch"))
        .chain(data.split(|&b| b == 0).map(|w| OsString::from_vec(w.to_vec())))
        .collect()
}

/// The command-line parser (clap with cellmarch's value parsers): any words give
/// a command or an error message, never a panic.
pub fn cli(data: &[u8]) {
    if let Err(e) = cli::Cli::try_parse_from(command_words(data)) {
        assert!(!e.to_string().is_empty());
    }
}
