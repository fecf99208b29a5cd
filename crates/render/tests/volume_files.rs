//! The shared volume files (`../shared/data/volumes`) rendered: the OpenVDB
//! sphere and the NRRD ball against closed-form spheres of the radii their
//! samples give, the NIfTI head at its default level.

mod common;

use std::path::PathBuf;

use cellmarch_field::io::{self, DenseVolumeFile};
use cellmarch_field::{ActiveSearch, NoProgress, Spline, band_grid, fit_band, fit_volume_in_place};
use cellmarch_render::{Camera, Method, RenderOutput, RenderSettings, SparseCells, render_sparse};
use common::camera;
use glam::DVec3;
use rayon::prelude::*;

/// A shared volume file, or `None` (the test passes by skipping) where the
/// shared folder is not beside the checkout and `CELLMARCH_REQUIRE_SHARED` is unset.
fn shared(name: &str) -> Option<PathBuf> {
    Some(cellmarch_testkit::shared_dir()?.join("data/volumes").join(name))
}

fn render(spline: &Spline, cam: &Camera) -> RenderOutput {
    let active = spline.active_cells(ActiveSearch::Exact, &NoProgress);
    let settings = RenderSettings {
        method: Method::Exact,
        ..Default::default()
    };
    render_sparse(&SparseCells::new(&active).unwrap(), cam, &settings)
}

/// The worst depth error over pixels both hit whose rays meet the sphere at
/// more than 17 degrees from grazing (near the silhouette a depth error is a
/// radius error magnified many times), and the pixels hit by one only.
fn against_sphere(
    out: &RenderOutput,
    cam: &Camera,
    centre: DVec3,
    radius: f64,
    inside: (DVec3, DVec3),
) -> (f64, usize) {
    let forward = cam.frame().forward;
    let (mut worst, mut differing) = (0.0f64, 0);
    for py in 0..cam.height {
        for px in 0..cam.width {
            let d = cam.ray(px, py);
            let o = cam.eye - centre;
            let b = o.dot(d);
            let disc = b * b - (o.length_squared() - radius * radius);
            let t = -b - disc.max(0.0).sqrt();
            let kept = (cam.eye + d * t).clamp(inside.0, inside.1) == cam.eye + d * t;
            if disc >= 0.0 && !kept {
                // The sphere is cut by the volume's box there.
                continue;
            }
            let want = (disc >= 0.0).then(|| t * d.dot(forward));
            let n = (py * cam.width + px) as usize;
            match (want, out.is_hit(n)) {
                (Some(z), true) if disc > (0.3 * radius).powi(2) => {
                    worst = worst.max((f64::from(out.depth[n]) - z).abs())
                }
                (Some(_), true) | (None, false) => {}
                _ => differing += 1,
            }
        }
    }
    (worst, differing)
}

/// How far the hit points lie from the sphere, radially: the largest and the
/// mean over the hits inside `inside`.
fn radial_errors(out: &RenderOutput, cam: &Camera, centre: DVec3, radius: f64, inside: (DVec3, DVec3)) -> (f64, f64) {
    let forward = cam.frame().forward;
    let (mut worst, mut sum, mut count) = (0.0f64, 0.0, 0.0);
    for py in 0..cam.height {
        for px in 0..cam.width {
            let n = (py * cam.width + px) as usize;
            if !out.is_hit(n) {
                continue;
            }
            let d = cam.ray(px, py);
            let p = cam.eye + d * (f64::from(out.depth[n]) / d.dot(forward));
            if p.clamp(inside.0, inside.1) == p {
                let e = ((p - centre).length() - radius).abs();
                worst = worst.max(e);
                sum += e;
                count += 1.0;
            }
        }
    }
    (worst, sum / count)
}

/// The radius of the file's own zero crossings (linear between band voxels of opposite sign).
fn crossing_radius(vdb: &io::VdbVolume) -> f64 {
    let voxel = DVec3::from_array(vdb.frame.spacing());
    let crossings = vdb.band.zero_crossings();
    crossings
        .iter()
        .map(|&p| (vdb.frame.origin + p * voxel).length())
        .sum::<f64>()
        / crossings.len() as f64
}

#[test]
fn the_vdb_sphere_renders_the_sphere_of_its_samples() {
    let vdb = {
        let Some(path) = shared("sphere.vdb") else { return };
        io::read_vdb(&path, None).unwrap()
    };
    let radius = crossing_radius(&vdb);
    let voxel = vdb.frame.spacing()[0];
    let (first, _) = vdb.band.index_bounds().unwrap();
    let grid = band_grid(&vdb.band, vdb.frame.origin, DVec3::splat(voxel)).unwrap();
    let spline = fit_band(&vdb.band, grid, first).unwrap();
    let cam = camera(&spline, 96, 96);
    let out = render(&spline, &cam);
    let (worst, differing) = against_sphere(&out, &cam, DVec3::ZERO, radius, (grid.min, grid.max()));
    println!(
        "sphere.vdb: radius {radius:.5}, {} hits, depth within {:.2e} voxels, {differing} silhouette pixels differ",
        out.hit_count(),
        worst / voxel
    );
    assert!(out.hit_count() > 1000);
    assert!(worst < 5e-3 * voxel, "depth error {worst}");
    assert!(differing < 2 * cam.width as usize, "{differing} pixels differ");
}

/// A dense file placed by its frame and fitted.
fn fitted(file: DenseVolumeFile) -> Spline {
    let placed = io::place_samples(file.samples, &file.metadata.frame).unwrap();
    fit_volume_in_place(placed.volume, placed.grid).unwrap()
}

#[test]
fn the_nrrd_ball_at_half_renders_a_ball_of_the_phantoms_radius() {
    let file = {
        let Some(path) = shared("BallBinary30x30x30.nrrd") else {
            return;
        };
        io::read_nrrd(&path).unwrap()
    };
    let frame = file.metadata.frame;
    // The phantom's ball: its voxels' centre, and the radius half-way between
    // the farthest voxel in and the nearest voxel out.
    let [nx, ny, _] = file.samples.dims.map(|d| d as usize);
    let position = |n: usize| {
        let index = DVec3::new((n % nx) as f64, (n / nx % ny) as f64, (n / (nx * ny)) as f64);
        frame.origin + index.x * frame.axes[0] + index.y * frame.axes[1] + index.z * frame.axes[2]
    };
    let values = &file.samples.values;
    let inside: Vec<usize> = (0..values.len()).filter(|&n| values[n] > 128.0).collect();
    let centre = inside.iter().map(|&n| position(n)).sum::<DVec3>() / inside.len() as f64;
    let farthest_in = inside
        .iter()
        .map(|&n| (position(n) - centre).length())
        .fold(0.0, f64::max);
    let nearest_out = (0..values.len())
        .filter(|&n| values[n] <= 128.0)
        .map(|n| (position(n) - centre).length())
        .fold(f64::INFINITY, f64::min);
    let radius = 0.5 * (farthest_in + nearest_out);
    // The phantom stores 0 and 257 (both bytes 1), not 0 and 1: its level 0.5
    // is half-way between the two, which is where Otsu's threshold falls.
    let [lo, hi] = file.metadata.value_range;
    assert_eq!([lo, hi], [0.0, 257.0]);
    let level = io::default_level(file.samples.values.par_iter().copied(), file.metadata.value_range);
    assert!(
        (level - 0.5 * (lo + hi)).abs() < 1e-9,
        "Otsu's level of a binary phantom is {level}"
    );
    let spline = fitted(file).level_set(level);
    let cam = camera(&spline, 96, 96);
    let out = render(&spline, &cam);
    let g = spline.grid();
    // The ball reaches past the volume's faces: where it is within a voxel of
    // one, the fitted surface is cut open there, and those pixels are left out.
    let kept = (g.min + 1.0, g.max() - 1.0);
    let (_, differing) = against_sphere(&out, &cam, centre, radius, kept);
    let (worst, mean) = radial_errors(&out, &cam, centre, radius, kept);
    println!(
        "ball: centre {centre}, radius {radius:.3} voxels ({farthest_in:.3} in, {nearest_out:.3} out), {} hits, \
         hit points within {worst:.3} voxels of the sphere (mean {mean:.3}), {differing} pixels differ",
        out.hit_count()
    );
    assert!(out.hit_count() > 1000);
    assert!(
        worst < 0.75 && mean < 0.25,
        "hit points {worst} (mean {mean}) voxels from the sphere"
    );
    assert!(differing < 4 * cam.width as usize, "{differing} pixels differ");
}

#[test]
fn the_mri_head_renders_at_its_default_level() {
    let file = {
        let Some(path) = shared("someones_anatomy.nii.gz") else {
            return;
        };
        io::read_nifti(&path, 0).unwrap()
    };
    let level = io::default_level(file.samples.values.par_iter().copied(), file.metadata.value_range);
    let spline = fitted(file).level_set(level);
    let cam = camera(&spline, 64, 64);
    let out = render(&spline, &cam);
    let hits = out.hit_count();
    println!("head at level {level}: {hits} of {} pixels", 64 * 64);
    assert!(hits > 64 * 64 / 4 && hits < 64 * 64, "{hits} hits");
}
