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

use cellmarch_field::{ActiveSearch, FieldError, Grid, NoProgress, Scan, fit_volume, fit_volume_in_place, io};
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

/// NRRD volumes (`.nrrd`, `.nhdr`): an accepted volume has one finite sample
/// per voxel, all within its value range (both ends reached), and a small one
/// is placed on a grid (where its frame allows one), fitted and searched for
/// its active cells. A header may name a detached data file: it is looked for
/// relative to the working folder, and only a regular file is read.
pub fn nrrd(data: &[u8]) {
    let read = io::read_nrrd_bytes(data, Path::new("fuzz.nrrd")).map(check_dense_file);
    names_the_file(read, "fuzz.nrrd");
}

/// NIfTI-1 volumes (plain or gzipped): an accepted volume has one finite
/// sample per voxel within its value range, and a small one is placed by its
/// frame, fitted and searched.
pub fn nifti(data: &[u8]) {
    let read = io::read_nifti_bytes(data, Path::new("fuzz.nii"), 0).map(check_dense_file);
    names_the_file(read, "fuzz.nii");
}

/// The checks every accepted dense volume file passes.
fn check_dense_file(file: io::DenseVolumeFile) {
    let values = &file.samples.values;
    let samples: u64 = file.samples.dims.iter().map(|&d| u64::from(d)).product();
    assert_eq!(values.len() as u64, samples);
    assert!(values.iter().all(|v| v.is_finite()), "a sample is not finite");
    assert_eq!(file.metadata.dims, file.samples.dims);
    let [lo, hi] = file.metadata.value_range;
    assert!(
        values.iter().all(|&v| (lo..=hi).contains(&f64::from(v))),
        "a sample outside [{lo}, {hi}]"
    );
    assert!(values.iter().any(|&v| f64::from(v) == lo) && values.iter().any(|&v| f64::from(v) == hi));
    if samples <= SMALL_FIELD_CELLS
        && let Ok(placed) = io::place_samples(file.samples, &file.metadata.frame)
    {
        let spline = fit_volume_in_place(placed.volume, placed.grid).expect("placed finite samples fit");
        spline.active_cells(ActiveSearch::Exact, &NoProgress);
    }
}

/// OpenVDB files through vdb-rs: no panic escapes (vdb-rs's are caught), an
/// error names the file, an accepted grid has finite known voxels, and a small
/// one is fitted in its band and searched.
pub fn vdb(data: &[u8]) {
    let read = io::read_vdb_bytes(data, Path::new("fuzz.vdb"), None).map(|vdb| {
        let mut finite = true;
        vdb.band.for_each_known(|_, v| finite &= v.is_finite());
        assert!(finite, "a voxel is not finite");
        assert!(vdb.band.voxel_count() > 0);
        if vdb.band.voxel_count() <= SMALL_FIELD_CELLS {
            let (first, _) = vdb.band.index_bounds().expect("known voxels");
            let voxel = glam::DVec3::from_array(vdb.frame.spacing());
            if let Ok(grid) = cellmarch_field::band_grid(&vdb.band, vdb.frame.origin, voxel)
                && let Ok(spline) = cellmarch_field::fit_band(&vdb.band, grid, first)
            {
                spline.active_cells(ActiveSearch::Exact, &NoProgress);
            }
        }
    });
    names_the_file(read, "fuzz.vdb");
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
