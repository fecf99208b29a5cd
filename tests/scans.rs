//! Fitting the real scans of `../shared/data` (never copied here) and synthetic
//! meshes and point clouds with known surfaces.

use cellmarch::field::{
    FitMethod, NoProgress, PointsFitOptions, Scan, ScanFitOptions, SurfaceDistances, fit_points, fit_scan,
    surface_distances,
};
use cellmarch_testkit::shared_scan;
use glam::DVec3;

fn fit(scan: &Scan, res: u32, method: FitMethod) -> SurfaceDistances {
    let grid = scan.domain(res).unwrap();
    let options = ScanFitOptions {
        method: Some(method),
        ..Default::default()
    };
    let t = std::time::Instant::now();
    let (spline, report) = fit_scan(scan, grid, &options, &NoProgress).unwrap();
    let fitted = t.elapsed();
    let d = surface_distances(&spline, scan.positions(), 4.0);
    eprintln!("{method:?} at {res}: {d:?} {:?} in {fitted:?}", report.convergence);
    d
}

/// Every shared scan at 128^3: its vertices lie within `median` and `p99` cells of the fit.
fn real_scans_fit_within(method: FitMethod, median: f64, p99: f64) {
    for name in ["venus.ply", "armadillo.obj", "bunny.ply"] {
        let Some(scan) = shared_scan(name) else { return };
        let d = fit(&scan, 128, method);
        assert!(d.missed == 0 && d.median <= median && d.p99 <= p99, "{name}: {d:?}");
    }
}

#[test]
fn real_scans_fit_within_tolerance_with_the_distance_path() {
    real_scans_fit_within(FitMethod::Distance, 0.1, 0.5);
}

#[test]
fn real_scans_fit_within_tolerance_with_the_points_path() {
    real_scans_fit_within(FitMethod::Points, 0.25, 1.0);
}

#[test]
fn the_bunny_is_closed_where_its_base_has_holes() {
    let Some(scan) = shared_scan("bunny.ply") else { return };
    let holes = scan.holes();
    assert_eq!(holes.len(), 5, "{holes:?}");
    let grid = scan.domain(128).unwrap();
    let (spline, _) = fit_scan(&scan, grid, &ScanFitOptions::default(), &NoProgress).unwrap();
    let h = grid.h.x;
    for hole in &holes {
        // Along the line through the hole's centre, across its plane: the field is
        // stored everywhere (the cells exist) and changes sign (the cap is there).
        let values: Vec<f64> = (-30..=30)
            .map(|k| {
                let p = hole.centre + hole.normal * (f64::from(k) * 0.1 * h);
                spline
                    .eval(p)
                    .unwrap_or_else(|| panic!("no field at {p} by the hole at {}", hole.centre))
            })
            .collect();
        let (first, last) = (values[0], values[values.len() - 1]);
        assert!(
            first * last < 0.0,
            "the hole at {} stays open: {first} .. {last}",
            hole.centre
        );
    }
}

/// `n` points spread evenly over the sphere of radius `r`.
fn sphere_samples(r: f64, n: u32) -> Vec<DVec3> {
    (0..n)
        .map(|i| {
            let z = 1.0 - 2.0 * (f64::from(i) + 0.5) / f64::from(n);
            let phi = f64::from(i) * 2.399_963_229_728_653;
            let s = (1.0 - z * z).sqrt();
            DVec3::new(s * phi.cos(), z, s * phi.sin()) * r
        })
        .collect()
}

/// `n` points on the torus of [`Scan::torus`], spread by an irrational lattice.
fn torus_samples(major: f64, minor: f64, n: u32) -> Vec<DVec3> {
    (0..n)
        .map(|i| {
            let phi = std::f64::consts::TAU * (f64::from(i) * 0.618_033_988_749_895).fract();
            let theta = std::f64::consts::TAU * (f64::from(i) * 0.414_213_562_373_095).fract();
            let radial = DVec3::new(phi.cos(), 0.0, phi.sin());
            radial * (major + minor * theta.cos()) + DVec3::Y * (minor * theta.sin())
        })
        .collect()
}

#[test]
fn synthetic_meshes_and_clouds_recover_the_analytic_surface() {
    let cases = [
        ("sphere", Scan::uv_sphere(0.6, 96, 192), sphere_samples(0.6, 4000)),
        ("torus", Scan::torus(0.6, 0.25, 192, 96), torus_samples(0.6, 0.25, 4000)),
    ];
    for (name, mesh, truth) in cases {
        for (scan, method, median, p99) in [
            (mesh.clone(), FitMethod::Distance, 0.1, 0.5),
            (mesh.without_faces(), FitMethod::Points, 0.25, 1.0),
        ] {
            let grid = scan.domain(64).unwrap();
            let options = ScanFitOptions {
                method: Some(method),
                ..Default::default()
            };
            let (spline, _) = fit_scan(&scan, grid, &options, &NoProgress).unwrap();
            let d = surface_distances(&spline, &truth, 4.0);
            eprintln!("{name} {method:?}: {d:?}");
            assert!(
                d.missed == 0 && d.median <= median && d.p99 <= p99,
                "{name} {method:?}: {d:?}"
            );
        }
    }
}

/// A small deterministic generator of standard normal numbers (xorshift + Box-Muller).
struct Noise(u64);

impl Noise {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let (u, v) = (self.uniform().max(1e-300), self.uniform());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
    fn vector(&mut self) -> DVec3 {
        DVec3::new(self.normal(), self.normal(), self.normal())
    }
}

#[test]
fn noisy_points_and_normals_degrade_gracefully() {
    let clean = sphere_samples(0.6, 6000);
    let grid = Scan::new(clean.clone(), vec![], None).unwrap().domain(64).unwrap();
    let h = grid.h.x;
    let truth = sphere_samples(0.6, 3000);
    let mut noise = Noise(0x9e37_79b9_7f4a_7c15);
    eprintln!("| position noise (cells, sd per axis) | normal noise (sd per axis) | median | p99 |");
    let mut previous = 0.0;
    for (sigma, tilt) in [(0.0, 0.0), (0.1, 0.05), (0.25, 0.1), (0.5, 0.2), (1.0, 0.3)] {
        let points: Vec<DVec3> = clean.iter().map(|&p| p + noise.vector() * sigma * h).collect();
        let normals: Vec<DVec3> = clean
            .iter()
            .map(|p| (p.normalize() + noise.vector() * tilt).normalize())
            .collect();
        let (spline, _) = fit_points(&points, &normals, grid, &PointsFitOptions::default(), &NoProgress).unwrap();
        let d = surface_distances(&spline, &truth, 4.0);
        eprintln!("| {sigma} | {tilt} | {:.3} | {:.3} |", d.median, d.p99);
        assert_eq!(d.missed, 0, "{sigma}: {d:?}");
        assert!(d.median <= 0.25 + 0.5 * sigma && d.p99 <= 1.0 + sigma, "{sigma}: {d:?}");
        // More noise may not make the fit much better than less noise did: the error grows smoothly.
        assert!(d.median + 0.05 >= previous * 0.5, "{sigma}: {d:?} after {previous}");
        previous = d.median;
    }
}
