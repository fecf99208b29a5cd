//! Helpers of the render tests: the device, scenes, and image comparison.

#![allow(dead_code, reason = "each test file uses a different part")]

use cellmarch_field::{ActiveCells, ActiveSearch, Closure, NoProgress, Scene, Spline, fit_scene};
use cellmarch_render::{Camera, RenderOutput};
#[allow(unused_imports, reason = "each test file uses a different part")]
pub use cellmarch_testkit::{gpu, gpu_with_binding_size};
use glam::DVec3;

/// A spherical shell of mid radius 0.7 and thickness `thickness`, positive inside the shell.
pub struct Shell {
    /// Its thickness.
    pub thickness: f64,
}

impl Closure for Shell {
    fn eval(&self, x: DVec3) -> f64 {
        0.5 * self.thickness - (x.length() - 0.7).abs()
    }
    fn lipschitz(&self) -> f64 {
        1.0
    }
}

/// A built-in scene fitted at `res`, and its exact active cells.
pub fn scene(scene: Scene, res: u32) -> (Spline, ActiveCells) {
    let spline = fit_scene(scene, res, &NoProgress).unwrap();
    let active = spline.active_cells(ActiveSearch::Exact, &NoProgress);
    (spline, active)
}

/// The default framing of the scene's domain at `w` x `h`.
pub fn camera(spline: &Spline, w: u32, h: u32) -> Camera {
    Camera::framing(spline.grid().min, spline.grid().max(), w, h)
}

/// Cameras of the sparse traversal tests: the default framing, one on an axis, and one inside the domain.
pub fn cameras(spline: &Spline) -> Vec<Camera> {
    let framing = camera(spline, 96, 80);
    let g = spline.grid();
    let centre = (g.min + g.max()) * 0.5;
    let on_axis = Camera {
        eye: centre + DVec3::new(0.0, 0.0, 3.0 * g.diagonal()),
        up: DVec3::Y,
        ..framing
    };
    let inside = Camera {
        eye: g.min + (g.max() - g.min) * DVec3::new(0.93, 0.9, 0.95),
        fov_degrees: 80.0,
        ..framing
    };
    vec![framing, on_axis, inside]
}

/// How two renders differ.
#[derive(Debug)]
pub struct Difference {
    /// Pixels hit in one image only, each next to a pixel whose hit status differs (silhouette).
    pub silhouette: usize,
    /// Pixels hit in one image only, away from any silhouette.
    pub interior: usize,
    /// The largest |Z_a - Z_b| over pixels hit in both.
    pub max_depth: f64,
    /// The 99th percentile of |Z_a - Z_b|.
    pub p99_depth: f64,
    /// Pixels hit in both.
    pub both: usize,
}

/// Compares hit masks (allowing a one-pixel silhouette band) and depths.
pub fn compare(a: &RenderOutput, b: &RenderOutput) -> Difference {
    let (w, h) = (a.width as usize, a.height as usize);
    let mut diff = Difference {
        silhouette: 0,
        interior: 0,
        max_depth: 0.0,
        p99_depth: 0.0,
        both: 0,
    };
    let mut depths = Vec::new();
    for y in 0..h {
        for x in 0..w {
            let n = y * w + x;
            match (a.is_hit(n), b.is_hit(n)) {
                (true, true) => {
                    let d = f64::from((a.depth[n] - b.depth[n]).abs());
                    depths.push(d);
                    diff.max_depth = diff.max_depth.max(d);
                    diff.both += 1;
                }
                (false, false) => {}
                _ => {
                    let edge = neighbours(x, y, w, h).any(|m| a.is_hit(m) != a.is_hit(n) || b.is_hit(m) != b.is_hit(n));
                    if edge { diff.silhouette += 1 } else { diff.interior += 1 }
                }
            }
        }
    }
    depths.sort_by(f64::total_cmp);
    if !depths.is_empty() {
        diff.p99_depth = depths[(depths.len() - 1) * 99 / 100];
    }
    diff
}

/// The pixels of `a` on its outline: hit, next to a pixel not hit (or to the
/// image's edge). A ray that grazes the surface is hit or missed as rounding
/// goes, and only such rays lie there.
pub fn outline(a: &RenderOutput) -> usize {
    let (w, h) = (a.width as usize, a.height as usize);
    (0..w * h)
        .filter(|&n| a.is_hit(n))
        .filter(|&n| {
            let (x, y) = (n % w, n / w);
            neighbours(x, y, w, h).count() < 9 || neighbours(x, y, w, h).any(|m| !a.is_hit(m))
        })
        .count()
}

fn neighbours(x: usize, y: usize, w: usize, h: usize) -> impl Iterator<Item = usize> {
    let (x, y) = (x as i64, y as i64);
    (-1..=1i64)
        .flat_map(move |dy| (-1..=1i64).map(move |dx| (x + dx, y + dy)))
        .filter(move |&(px, py)| px >= 0 && py >= 0 && px < w as i64 && py < h as i64)
        .map(move |(px, py)| py as usize * w + px as usize)
}
