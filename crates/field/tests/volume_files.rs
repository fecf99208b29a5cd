//! Volume files read into the spline: the shared OpenVDB sphere and NIfTI
//! head (`../shared/data/volumes`), and NIfTI files of every scalar type and
//! byte order that the tests write themselves, against the same samples read
//! from `.npy`.

use std::path::{Path, PathBuf};

use cellmarch_field::io::{self, VolumeKind, VoxelFrame};
use cellmarch_field::{Grid, PaddedVolume, Spline, band_grid, fit_band, fit_volume_in_place};
use glam::DVec3;
use ndarray::Array3;
use nifti::writer::WriterOptions;
use nifti::{DataElement, Endianness, NiftiHeader};
use rayon::prelude::*;

/// A shared volume file, or `None` (the test passes by skipping) where the
/// shared folder is not beside the checkout and `CELLMARCH_REQUIRE_SHARED` is
/// unset (the field crate cannot use the testkit, which depends on it).
fn shared(name: &str) -> Option<PathBuf> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/volumes")
        .join(name);
    if path.is_file() {
        return Some(path);
    }
    assert!(
        std::env::var_os("CELLMARCH_REQUIRE_SHARED").is_none(),
        "{} is missing and CELLMARCH_REQUIRE_SHARED is set",
        path.display()
    );
    eprintln!("skipped: {} is missing", path.display());
    None
}

/// The radius between `near` (inside, f > 0) and `far` (outside) where f
/// changes sign along `dir` from the origin, by bisection.
fn radius_along(spline: &Spline, dir: DVec3, near: f64, far: f64) -> f64 {
    let (mut lo, mut hi) = (near, far);
    assert!(spline.eval(dir * lo).unwrap() > 0.0, "inside at {}", dir * lo);
    assert!(spline.eval(dir * hi).unwrap() < 0.0, "outside at {}", dir * hi);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        match spline.eval(dir * mid) {
            Some(v) if v > 0.0 => lo = mid,
            _ => hi = mid,
        }
    }
    0.5 * (lo + hi)
}

/// The radii of the file's own zero crossings: linear between neighbouring
/// band voxels of opposite sign (the trilinear interpolant's crossings on the
/// voxel edges).
fn file_radii(vdb: &io::VdbVolume) -> Vec<f64> {
    let voxel = DVec3::from_array(vdb.frame.spacing());
    let crossings = vdb.band.zero_crossings();
    crossings
        .iter()
        .map(|&p| (vdb.frame.origin + p * voxel).length())
        .collect()
}

#[test]
fn the_vdb_sphere_is_fitted_where_its_samples_cross_zero() {
    let vdb = {
        let Some(path) = shared("sphere.vdb") else { return };
        io::read_vdb(&path, None).unwrap()
    };
    assert_eq!(vdb.metadata.kind, VolumeKind::SignedDistance);
    assert_eq!(vdb.metadata.datatype, "half float");
    assert_eq!(vdb.band.voxel_count(), 270_638);
    let voxel = vdb.frame.spacing()[0];
    assert!((voxel - 0.05).abs() < 1e-8);
    let radii = file_radii(&vdb);
    let radius = radii.iter().sum::<f64>() / radii.len() as f64;
    let spread = radii.iter().map(|r| (r - radius).abs()).fold(0.0, f64::max);
    let (first, _) = vdb.band.index_bounds().unwrap();
    let grid = band_grid(&vdb.band, vdb.frame.origin, DVec3::splat(voxel)).unwrap();
    let spline = fit_band(&vdb.band, grid, first).unwrap();
    let mut worst: f64 = 0.0;
    for n in 0..400 {
        let z = 1.0 - 2.0 * (n as f64 + 0.5) / 400.0;
        let phi = n as f64 * 2.399963;
        let dir = DVec3::new((1.0 - z * z).sqrt() * phi.cos(), (1.0 - z * z).sqrt() * phi.sin(), z);
        let r = radius_along(&spline, dir, radius - voxel, radius + voxel);
        worst = worst.max((r - radius).abs());
    }
    println!(
        "sphere.vdb: the file's crossings at radius {radius:.6} (spread {:.2e} voxels); the fitted surface within {:.2e} voxels of it",
        spread / voxel,
        worst / voxel
    );
    assert!(worst < 0.01 * voxel, "the fitted radius is {worst} from the file's");
}

#[test]
fn the_band_fit_stores_only_the_bricks_near_the_band() {
    let vdb = {
        let Some(path) = shared("sphere.vdb") else { return };
        io::read_vdb(&path, None).unwrap()
    };
    let (first, _) = vdb.band.index_bounds().unwrap();
    let voxel = DVec3::from_array(vdb.frame.spacing());
    let grid = band_grid(&vdb.band, vdb.frame.origin, voxel).unwrap();
    let spline = fit_band(&vdb.band, grid, first).unwrap();
    let all_bricks = grid
        .dims
        .iter()
        .map(|&n| u64::from((n + 2).div_ceil(8)))
        .product::<u64>();
    let stored = spline.coefficients().brick_count() as u64;
    println!(
        "sphere.vdb: {stored} of {all_bricks} coefficient bricks stored, {} bytes (the box would need {}), leaves {} bytes",
        spline.coefficients().bytes(),
        all_bricks * 2048,
        vdb.band.bytes()
    );
    assert!(stored * 2 < all_bricks, "{stored} of {all_bricks} bricks");
    // Every cell of the surface has all its coefficients stored.
    let active = spline.active_cells(cellmarch_field::ActiveSearch::Exact, &cellmarch_field::NoProgress);
    assert!(active.len() > 50_000, "{} active cells", active.len());
}

/// A band fit of a closed form equals the dense fit of the same samples near the surface.
#[test]
fn the_band_fit_equals_the_dense_fit_near_the_surface() {
    let n = 40u32;
    let f = |p: DVec3| 0.3 - (p - DVec3::splat(20.0)).length() / 40.0;
    let mut band = cellmarch_field::BandVolume::new(cellmarch_field::OffBand::SignedDistance { background: 0.1 });
    let mut dense = PaddedVolume::zeroed([n; 3]).unwrap();
    for i in 0..n {
        for j in 0..n {
            let row = dense.row_mut(i, j);
            for (k, v) in row.iter_mut().enumerate() {
                let value = f(DVec3::new(i.into(), j.into(), k as f64)).clamp(-0.1, 0.1) as f32;
                *v = value;
                if value.abs() < 0.1 {
                    band.set([i as i32, j as i32, k as i32], value).unwrap();
                }
            }
        }
    }
    let (first, _) = band.index_bounds().unwrap();
    let band_spline = fit_band(&band, band_grid(&band, DVec3::ZERO, DVec3::ONE).unwrap(), first).unwrap();
    let grid = Grid::new([n; 3], DVec3::splat(-0.5), DVec3::splat(f64::from(n) - 0.5)).unwrap();
    let dense_spline = fit_volume_in_place(dense, grid).unwrap();
    let mut worst: f64 = 0.0;
    for s in 0..2000 {
        let t = s as f64 * 0.618034;
        let dir = DVec3::new(t.sin() * (t * 0.37).cos(), t.cos() * (t * 0.37).cos(), (t * 0.37).sin());
        let p = DVec3::splat(20.0) + dir * (12.0 + (s % 7) as f64 * 0.5 - 1.5);
        if let Some(b) = band_spline.eval(p) {
            worst = worst.max((b - dense_spline.eval(p).unwrap()).abs());
        }
    }
    println!("band against dense fit: {worst:.2e}");
    assert!(worst < 1e-5, "the band fit is {worst} from the dense fit");
}

#[test]
fn the_mri_head_is_placed_by_its_affine() {
    let file = {
        let Some(path) = shared("someones_anatomy.nii.gz") else {
            return;
        };
        io::read_nifti(&path, 0).unwrap()
    };
    let m = &file.metadata;
    assert_eq!(m.dims, [57, 67, 56]);
    assert_eq!(m.datatype, "uint8");
    assert_eq!(m.frame.origin, DVec3::new(-78.0, -91.0, -91.0));
    assert_eq!(m.frame.spacing(), [2.75; 3]);
    // Stored 0..=255, scaled by 0.352459 and 6.678364.
    assert!((m.value_range[0] - 6.678_363_8).abs() < 1e-5, "{:?}", m.value_range);
    assert!((m.value_range[1] - (255.0 * 0.352_459_04 + 6.678_363_8)).abs() < 1e-3);
    let level = io::default_level(file.samples.values.par_iter().copied(), m.value_range);
    let placed = io::place_samples(file.samples.clone(), &m.frame).unwrap();
    assert!(placed.note.is_none());
    let g = placed.grid;
    // Voxel centres from -78 in steps of 2.75: the cells reach half a voxel further.
    assert!((g.min - DVec3::new(-79.375, -92.375, -92.375)).abs().max_element() < 1e-9);
    assert!(
        (g.max() - DVec3::new(-78.0 + 56.5 * 2.75, -91.0 + 66.5 * 2.75, -91.0 + 55.5 * 2.75))
            .abs()
            .max_element()
            < 1e-9
    );
    // Otsu's level splits the head from the background: between the two modes.
    println!("the head's level: {level}");
    assert!(level > 15.0 && level < 70.0, "{level}");
    let spline = fit_volume_in_place(placed.volume, g).unwrap();
    let centre = g.cell_centre([28, 33, 28]);
    assert!(spline.eval(centre).unwrap() > level, "the head's middle is inside");
    assert!(
        spline.eval(g.cell_centre([0, 0, 0])).unwrap() < level,
        "the corner is outside"
    );
}

/// Samples (i, j, k) -> a value exact in every type below.
fn sample(i: usize, j: usize, k: usize) -> f64 {
    ((i * 7 + j * 3 + k * 5) % 23) as f64 + if (i + j + k).is_multiple_of(2) { 1.0 } else { 100.0 }
}

/// A `.npy` of f32 samples, C order.
fn write_npy(path: &Path, dims: [usize; 3], f: impl Fn(usize, usize, usize) -> f64) {
    let header = format!(
        "{{'descr': '<f4', 'fortran_order': False, 'shape': ({}, {}, {}), }}",
        dims[0], dims[1], dims[2]
    );
    let mut header = header.into_bytes();
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(b' ');
    }
    header.push(b'\n');
    let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
    bytes.extend((header.len() as u16).to_le_bytes());
    bytes.extend(header);
    for i in 0..dims[0] {
        for j in 0..dims[1] {
            for k in 0..dims[2] {
                bytes.extend((f(i, j, k) as f32).to_le_bytes());
            }
        }
    }
    std::fs::write(path, bytes).unwrap();
}

fn write_nifti<T: DataElement + bytemuck::Pod>(
    path: &Path,
    dims: [usize; 3],
    endianness: Endianness,
    convert: fn(f64) -> T,
) {
    let data = Array3::from_shape_fn(dims, |(i, j, k)| convert(sample(i, j, k)));
    let header = NiftiHeader {
        endianness,
        ..NiftiHeader::default()
    };
    WriterOptions::new(path)
        .reference_header(&header)
        .write_nifti(&data)
        .unwrap();
}

#[test]
fn nifti_files_of_every_type_and_byte_order_give_the_npy_field() {
    let dir = tempfile::tempdir().unwrap();
    let dims = [5, 4, 6];
    let npy = dir.path().join("same.npy");
    write_npy(&npy, dims, sample);
    let want = io::read_volume_npy_padded(&npy).unwrap();
    let grid = Grid::new([5, 4, 6], DVec3::splat(-0.5), DVec3::new(4.5, 3.5, 5.5)).unwrap();
    let want_field = fit_volume_in_place(want.clone(), grid).unwrap();
    type Writer = fn(&Path, [usize; 3], Endianness);
    let writers: [(&str, Writer); 6] = [
        ("uint8", |p, d, e| write_nifti(p, d, e, |v| v as u8)),
        ("int16", |p, d, e| write_nifti(p, d, e, |v| v as i16)),
        ("uint16", |p, d, e| write_nifti(p, d, e, |v| v as u16)),
        ("int32", |p, d, e| write_nifti(p, d, e, |v| v as i32)),
        ("float32", |p, d, e| write_nifti(p, d, e, |v| v as f32)),
        ("float64", |p, d, e| write_nifti(p, d, e, |v| v)),
    ];
    for (name, write) in writers {
        for (order, endianness) in [("le", Endianness::Little), ("be", Endianness::Big)] {
            for gz in [false, true] {
                let file = dir
                    .path()
                    .join(format!("v-{name}-{order}.nii{}", if gz { ".gz" } else { "" }));
                write(&file, dims, endianness);
                let read = io::read_nifti(&file, 0).unwrap_or_else(|e| panic!("{name} {order}: {e}"));
                assert_eq!(read.metadata.datatype, name);
                assert_eq!(read.metadata.frame, VoxelFrame::IDENTITY, "{name} {order}");
                let placed = io::place_samples(read.samples, &read.metadata.frame).unwrap();
                assert_eq!(placed.volume, want, "{name} {order} gz {gz}");
                assert_eq!(placed.grid, grid);
                let field = fit_volume_in_place(placed.volume, placed.grid).unwrap();
                assert_eq!(field.coefficients(), want_field.coefficients(), "{name} {order}");
            }
        }
    }
}

#[test]
fn bad_nifti_files_are_refused_naming_the_file_and_the_fault() {
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("good.nii");
    write_nifti(&good, [4, 4, 4], Endianness::Little, |v| v as f32);
    let bytes = std::fs::read(&good).unwrap();
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("empty.nii", Vec::new(), "truncated"),
        ("header-only.nii", bytes[..348].to_vec(), "truncated"),
        ("cut.nii", bytes[..bytes.len() - 10].to_vec(), "truncated"),
        ("garbage.nii", vec![0x55; 2000], "NIfTI"),
        (
            "nan.nii",
            {
                let mut b = bytes.clone();
                let at = b.len() - 4;
                b[at..].copy_from_slice(&f32::NAN.to_le_bytes());
                b
            },
            "finite",
        ),
        ("bad.nii.gz", vec![0x1f, 0x8b, 8, 0, 0, 0, 0, 0, 0, 3, 1, 2, 3], "gzip"),
    ];
    for (name, data, word) in cases {
        let path = dir.path().join(name);
        std::fs::write(&path, &data).unwrap();
        let err = io::read_nifti(&path, 0).unwrap_err().to_string();
        assert!(err.contains(name) && err.contains(word), "{name}: {err}");
    }
    let err = io::read_nifti(&good, 1).unwrap_err().to_string();
    assert!(err.contains("--volume 1"), "{err}");
}

/// Two small balls 1500 voxels apart: the band's box has 3.4e9 cells, which a
/// dense fit could not hold (13.6 GB of samples), while the band fit stores
/// the few bricks near the balls.
#[test]
fn memory_follows_the_band_not_its_box() {
    let mut band = cellmarch_field::BandVolume::new(cellmarch_field::OffBand::SignedDistance { background: 3.0 });
    for centre in [[0i32, 0, 0], [1500, 1500, 1500]] {
        for x in -14..=14 {
            for y in -14..=14 {
                for z in -14..=14 {
                    let d = 10.0 - f64::from(x * x + y * y + z * z).sqrt();
                    if d.abs() < 3.0 {
                        band.set([centre[0] + x, centre[1] + y, centre[2] + z], d as f32)
                            .unwrap();
                    }
                }
            }
        }
    }
    let (first, _) = band.index_bounds().unwrap();
    let grid = band_grid(&band, DVec3::ZERO, DVec3::ONE).unwrap();
    assert!(grid.cell_count() > 3_000_000_000, "{:?}", grid.dims);
    let spline = fit_band(&band, grid, first).unwrap();
    let bricks = spline.coefficients().brick_count();
    println!(
        "{:?} cells: {bricks} bricks, {} bytes of coefficients, {} bytes of leaves",
        grid.dims,
        spline.coefficients().bytes(),
        band.bytes()
    );
    assert!(bricks < 200, "{bricks} bricks");
    // Both balls are there, at radius 10 voxels.
    for centre in [DVec3::ZERO, DVec3::splat(1500.0)] {
        for dir in [DVec3::X, DVec3::NEG_Y, DVec3::new(0.6, 0.0, 0.8)] {
            let r = {
                let (mut lo, mut hi) = (8.0, 12.0);
                for _ in 0..50 {
                    let mid = 0.5 * (lo + hi);
                    if spline.eval(centre + dir * mid).unwrap() > 0.0 {
                        lo = mid
                    } else {
                        hi = mid
                    }
                }
                lo
            };
            assert!((r - 10.0).abs() < 0.05, "radius {r} at {centre} along {dir}");
        }
    }
}
