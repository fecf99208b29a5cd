//! Several isosurfaces composited front to back, against the compositing
//! formula on closed-form geometry, on the CPU and the GPU.

mod common;

use cellmarch_field::{ActiveSearch, Grid, NoProgress, Spline, Volume, fit_volume};
use cellmarch_render::{
    Camera, GpuRenderer, Method, RenderOutput, RenderSettings, Shading, SparseCells, composite_levels, from_srgb8,
    render_sparse, to_srgb8,
};
use common::gpu;
use glam::DVec3;

/// The volume 0.8 - |x| sampled at the cell centres of 48^3 cells over
/// [-1, 1]^3 and fitted: every level of it is there (a volume stores every
/// coefficient), level c the sphere of radius 0.8 - c.
fn nested_spheres() -> Spline {
    let grid = Grid::cubic(48, DVec3::splat(-1.0), DVec3::ONE).unwrap();
    let mut data = Vec::new();
    for i in 0..48 {
        for j in 0..48 {
            for k in 0..48 {
                data.push((0.8 - grid.cell_centre([i, j, k]).length()) as f32);
            }
        }
    }
    fit_volume(&Volume::new([48; 3], data).unwrap(), grid).unwrap()
}

/// Unlit (ambient 1): each level's pixels show its colour exactly.
fn flat(color: [f64; 3]) -> RenderSettings {
    RenderSettings {
        method: Method::Exact,
        shading: Shading {
            ambient: 1.0,
            color,
            background: BACKGROUND,
            ..Shading::default()
        },
        ..Default::default()
    }
}

const OUTER: [f64; 3] = [0.9, 0.5, 0.1];
const BACKGROUND: [f64; 3] = [0.0, 0.0, 0.1];
const INNER: [f64; 3] = [0.1, 0.3, 0.8];

/// Each level's frame, drawn by `draw` on its shifted field.
fn frames(
    base: &Spline,
    mut draw: impl FnMut(&Spline, &cellmarch_field::ActiveCells, &RenderSettings) -> RenderOutput,
) -> Vec<(RenderOutput, f64)> {
    [(0.0, OUTER, 0.5), (0.3, INNER, 1.0)]
        .into_iter()
        .map(|(iso, color, opacity)| {
            let spline = base.level_set(iso);
            let active = spline.active_cells(ActiveSearch::Exact, &NoProgress);
            (draw(&spline, &active, &flat(color)), opacity)
        })
        .collect()
}

/// Where pixel (px, py)'s ray meets the sphere of radius r about the origin
/// (its distance from the centre line), as the share of r it passes from it:
/// below 1 it meets the sphere.
fn passes(cam: &Camera, px: u32, py: u32, r: f64) -> f64 {
    let d = cam.ray(px, py);
    let closest = cam.eye - d * cam.eye.dot(d);
    closest.length() / r
}

/// The outer sphere (r = 0.8) at opacity 0.5 over the inner one (r = 0.5),
/// opaque: inside the inner one's outline every pixel is 0.5 outer + 0.5
/// inner in linear light, between the outlines 0.5 outer + 0.5 background,
/// outside the background, each within 1/255 (away from the outlines, within
/// two pixels of which the fit's sphere may differ from the closed form's);
/// the CPU's and the GPU's pictures agree within 1/255 everywhere.
#[test]
fn two_nested_spheres_composite_by_the_formula() {
    let base = nested_spheres();
    let g = base.grid();
    let cam = Camera::framing(g.min, g.max(), 96, 96);
    let cpu = frames(&base, |_, a, settings| {
        render_sparse(&SparseCells::new(a).unwrap(), &cam, settings)
    });
    let picture = composite_levels(&cpu, BACKGROUND).unwrap();
    check_formula("CPU", &cam, &picture);
    let Some(ctx) = gpu() else { return };
    let on_gpu = frames(&base, |s, a, settings| {
        let mut r = GpuRenderer::new(&ctx, s, a, *settings, &cam).unwrap();
        r.render(&cam, 1).unwrap().0
    });
    let gpu_picture = composite_levels(&on_gpu, BACKGROUND).unwrap();
    check_formula("GPU", &cam, &gpu_picture);
    let worst = (picture.color.iter().zip(&gpu_picture.color))
        .flat_map(|(a, b)| (0..3).map(move |k| a[k].abs_diff(b[k])))
        .max()
        .unwrap();
    println!("CPU and GPU pictures differ by at most {worst} codes");
    assert!(worst <= 1);
}

fn check_formula(name: &str, cam: &Camera, picture: &RenderOutput) {
    let background = BACKGROUND;
    let mix = |a: [f64; 3], b: [f64; 3]| [0, 1, 2].map(|k| 0.5 * a[k] + 0.5 * b[k]);
    // The width of two pixels at the spheres, as a share of their radii.
    let pixel = 2.0 * (cam.fov_degrees.to_radians() / 2.0).tan() / f64::from(cam.height);
    let edge = |r: f64| 2.0 * pixel * cam.eye.length() / r;
    let (mut checked, mut worst) = ([0usize; 3], 0.0f64);
    for py in 0..cam.height {
        for px in 0..cam.width {
            let (inner, outer) = (passes(cam, px, py, 0.5), passes(cam, px, py, 0.8));
            if (inner - 1.0).abs() < edge(0.5) || (outer - 1.0).abs() < edge(0.8) {
                continue;
            }
            let (kind, want) = match (inner < 1.0, outer < 1.0) {
                (true, _) => (0, mix(OUTER, INNER)),
                (false, true) => (1, mix(OUTER, background)),
                _ => (2, background),
            };
            let got = picture.color[(py * cam.width + px) as usize];
            for k in 0..3 {
                let e = (from_srgb8(got[k]) - want[k]).abs();
                let code = (i32::from(to_srgb8(want[k])) - i32::from(got[k])).abs();
                assert!(code <= 1, "{name} ({px}, {py}): {got:?} for {want:?}");
                worst = worst.max(e);
            }
            checked[kind] += 1;
        }
    }
    println!("{name}: {checked:?} pixels (both levels, the outer only, neither) by the formula; worst {worst:.4}");
    assert!(checked.iter().all(|&n| n > 300), "{checked:?}");
}
