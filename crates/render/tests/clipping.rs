//! Clipping against closed forms, on every renderer: a ball cut by a plane
//! shows a cap disc of radius sqrt(r^2 - d^2) at the plane's depth, a shell's
//! cap is a ring, and every other hit lies on the kept side of the plane.

mod common;

use cellmarch_field::{ActiveCells, ActiveSearch, NoProgress, Scene, Spline, fit_closure};
use cellmarch_render::{
    Camera, CapState, Clip, ClipPlane, CpuScene, GpuPath, GpuRenderer, HitFields, Layout, Method, RenderError,
    RenderOutput, RenderSettings, SparseCells, cap_cuts, dense_cells, render_antialiased, render_cpu, render_sparse,
};
use common::{Shell, camera, compare, gpu, scene};
use glam::DVec3;

/// The plane z = D, keeping z <= D, seen from above along -z.
const D: f64 = 0.2;

fn clipped(method: Method, layout: Layout, gpu_path: GpuPath) -> RenderSettings {
    RenderSettings {
        method,
        layout,
        gpu_path,
        steps: 2000,
        clip: Clip::new(
            &[ClipPlane {
                normal: DVec3::new(0.0, 0.0, 2.0),
                offset: 2.0 * D,
            }],
            None,
        )
        .unwrap(),
        ..Default::default()
    }
}

fn from_above(spline: &Spline) -> Camera {
    Camera {
        eye: DVec3::new(0.0, 0.0, 3.0),
        target: DVec3::ZERO,
        up: DVec3::Y,
        ..camera(spline, 96, 96)
    }
}

/// Every renderer's clipped frame, capped on the host as the front ends do:
/// the CPU's sparse traversal and per-cell oracle and conventional march,
/// and where a device runs, each GPU method.
fn frames(spline: &Spline, active: &ActiveCells, cam: &Camera) -> Vec<(String, RenderOutput)> {
    let fields = HitFields {
        shape: spline,
        values: None,
    };
    let finish = |settings: &RenderSettings, render: &mut dyn FnMut(&Camera) -> RenderOutput| {
        render_antialiased::<RenderError>(cam, settings, fields, |c| Ok(render(c)))
            .unwrap()
            .0
    };
    let proposed = clipped(Method::Proposed, Layout::Compact, GpuPath::Traversal);
    let exact = clipped(Method::Exact, Layout::Compact, GpuPath::Traversal);
    let conventional = clipped(Method::Conventional, Layout::Paper, GpuPath::Raster);
    let sparse = SparseCells::new(active).unwrap();
    let dense = dense_cells(spline);
    let mut out = vec![
        (
            "CPU sparse, exact".to_string(),
            finish(&exact, &mut |c| render_sparse(&sparse, c, &exact)),
        ),
        (
            "CPU per cell, proposed".to_string(),
            finish(&proposed, &mut |c| render_cpu(&CpuScene::Active(active), c, &proposed)),
        ),
        (
            "CPU conventional".to_string(),
            finish(&conventional, &mut |c| {
                let scene = CpuScene::Dense {
                    grid: *spline.grid(),
                    cells: &dense,
                };
                render_cpu(&scene, c, &conventional)
            }),
        ),
    ];
    let Some(ctx) = gpu() else { return out };
    let gpu_methods = [
        ("GPU traversal, proposed", proposed),
        ("GPU traversal, exact", exact),
        (
            "GPU raster, proposed",
            clipped(Method::Proposed, Layout::Compact, GpuPath::Raster),
        ),
        (
            "GPU raster, exact",
            clipped(Method::Exact, Layout::Compact, GpuPath::Raster),
        ),
        (
            "GPU paper layout",
            clipped(Method::Proposed, Layout::Paper, GpuPath::Raster),
        ),
        ("GPU conventional", conventional),
    ];
    for (name, settings) in gpu_methods {
        let mut r = GpuRenderer::new(&ctx, spline, active, settings, cam).unwrap();
        out.push((name.to_string(), finish(&settings, &mut |c| r.render(c, 1).unwrap().0)));
    }
    out
}

/// What each pixel shows, from its depth and normal.
#[derive(Debug, PartialEq)]
enum Seen {
    Cap,
    Surface(DVec3),
    Nothing,
}

fn seen(cam: &Camera, out: &RenderOutput, px: u32, py: u32) -> Seen {
    let n = (py * cam.width + px) as usize;
    if !out.is_hit(n) {
        return Seen::Nothing;
    }
    let d = cam.ray(px, py);
    let x = cam.eye + d * (f64::from(out.depth[n]) / d.dot(cam.frame().forward));
    // A cap: the plane's normal, at the plane's depth.
    if out.normals[n] == [0.0, 0.0, 1.0] && (x.z - D).abs() < 1e-5 {
        return Seen::Cap;
    }
    Seen::Surface(x)
}

/// The distance from the z axis where pixel (px, py)'s ray meets the plane.
fn radius_on_plane(cam: &Camera, px: u32, py: u32) -> f64 {
    let d = cam.ray(px, py);
    let x = cam.eye + d * ((D - cam.eye.z) / d.z);
    x.truncate().length()
}

/// Checks a frame against the cap between radii `inner` and `outer` on the
/// plane (each pixel more than `edge` from both radii), and every other hit
/// below the plane; returns the cap's pixel count and the closed form's.
fn check_cap(name: &str, cam: &Camera, out: &RenderOutput, inner: f64, outer: f64, edge: f64) -> (usize, usize) {
    let (mut caps, mut expected) = (0, 0);
    for py in 0..cam.height {
        for px in 0..cam.width {
            let rho = radius_on_plane(cam, px, py);
            let want = rho > inner && rho < outer;
            let s = seen(cam, out, px, py);
            caps += usize::from(s == Seen::Cap);
            expected += usize::from(want);
            if let Seen::Surface(x) = s {
                assert!(
                    x.z <= D + 1e-4,
                    "{name}: a hit above the plane at z = {} ({px}, {py})",
                    x.z
                );
            }
            if (rho - inner).abs() > edge && (rho - outer).abs() > edge {
                assert_eq!(s == Seen::Cap, want, "{name}: ({px}, {py}) at radius {rho} shows {s:?}");
            }
        }
    }
    println!("{name}: {caps} cap pixels, {expected} by the closed form");
    (caps, expected)
}

/// Every renderer's frame against the CPU's sparse traversal: the same pixels
/// hit but for silhouette pixels, depths within 2e-3 (the march's step and
/// f32 on the device).
fn agree_with_the_cpu(frames: &[(String, RenderOutput)]) {
    let (_, cpu) = &frames[0];
    for (name, out) in &frames[1..] {
        let d = compare(cpu, out);
        println!("{name} against the CPU: {d:?}");
        assert!(d.interior == 0 && d.max_depth < 2e-3, "{name}: {d:?}");
    }
}

/// The caps the sparse traversals (the CPU's, and the GPU's where a device
/// runs) settle themselves, from the side of f where each ray first meets an
/// active cell (or, on the CPU with the sides kept, where it enters the kept
/// region), are the pixels where the host's pass caps the per-cell CPU
/// renderer's frame, but for at most `rim` pixels along the rim, lit as the
/// host lights them within a code; the host's pass then adds none. With the
/// sides kept the CPU leaves fewer pixels open. With the sampled search's
/// cells, which may miss a crossing, they settle nothing.
fn the_traversals_settle_the_caps(spline: &Spline, active: &ActiveCells, cam: &Camera, rim: usize) {
    let exact = clipped(Method::Exact, Layout::Compact, GpuPath::Traversal);
    let mut host = render_cpu(&CpuScene::Active(active), cam, &exact);
    assert!(
        host.caps.is_empty(),
        "the per-cell renderer leaves the caps to the host"
    );
    cap_cuts(&mut host, cam, &exact, spline);
    let host_caps: Vec<bool> = (0..host.depth.len())
        .map(|n| seen(cam, &host, n as u32 % cam.width, n as u32 / cam.width) == Seen::Cap)
        .collect();
    let mut with_sides = SparseCells::new(active).unwrap();
    assert!(with_sides.keep_sides(spline).unwrap(), "the sides are kept");
    let mut raw = vec![
        (
            "CPU sparse",
            render_sparse(&SparseCells::new(active).unwrap(), cam, &exact),
        ),
        ("CPU sparse, sides kept", render_sparse(&with_sides, cam, &exact)),
    ];
    let open = |f: &RenderOutput| f.caps.iter().filter(|&&c| c == CapState::Open).count();
    let (before, after) = (open(&raw[0].1), open(&raw[1].1));
    println!("open pixels: {before} at the first active cell, {after} with the sides kept");
    assert!(after < before, "{after} open with the sides, {before} without");
    if let Some(ctx) = gpu() {
        let mut r = GpuRenderer::new(&ctx, spline, active, exact, cam).unwrap();
        raw.push(("GPU traversal", r.render(cam, 1).unwrap().0));
    }
    for (name, mut frame) in raw {
        assert_eq!(frame.caps.len(), frame.depth.len(), "{name}: each pixel's cap recorded");
        let drawn = (0..frame.depth.len()).filter(|&n| frame.is_cap(n)).count();
        let differ = (0..frame.depth.len())
            .filter(|&n| frame.is_cap(n) != host_caps[n])
            .count();
        println!("{name}: drew {drawn} caps itself, {differ} pixels unlike the host's");
        assert!(
            drawn > 1000 && differ <= rim,
            "{name}: {differ} pixels' caps unlike the host's"
        );
        let off = (0..frame.depth.len())
            .filter(|&n| frame.is_cap(n) && host_caps[n])
            .flat_map(|n| frame.color[n].iter().zip(&host.color[n]).map(|(a, b)| a.abs_diff(*b)))
            .max();
        assert!(off <= Some(1), "{name}: cap colours {off:?} codes from the host's");
        assert_eq!(
            cap_cuts(&mut frame, cam, &exact, spline),
            0,
            "{name}: the host's pass adds no cap"
        );
    }
    let sampled = spline.active_cells(ActiveSearch::Sampled { samples: 4 }, &NoProgress);
    assert!(!sampled.is_complete());
    assert!(
        !SparseCells::new(&sampled).unwrap().keep_sides(spline).unwrap(),
        "no sides"
    );
    let frame = render_sparse(&SparseCells::new(&sampled).unwrap(), cam, &exact);
    assert!(frame.caps.is_empty(), "sampled cells settle no cap");
    if let Some(ctx) = gpu() {
        let mut r = GpuRenderer::new(&ctx, spline, &sampled, exact, cam).unwrap();
        assert!(r.render(cam, 1).unwrap().0.caps.is_empty(), "nor on the GPU");
    }
}

/// The world size of a pixel on the plane, seen from above.
fn pixel_on_plane(cam: &Camera) -> f64 {
    let c = cam.width / 2;
    radius_on_plane(cam, c + 1, c) - radius_on_plane(cam, c, c)
}

/// The ball of radius 0.8 cut at z = 0.2: a disc of radius sqrt(0.64 - 0.04)
/// at the plane's depth (1e-5) on every renderer, exact but for the pixels
/// within a pixel and a half of its rim; its pixel count within the rim's
/// pixels of the closed form's (each pixel's ray against the disc).
#[test]
fn a_ball_cut_by_a_plane_shows_a_cap_disc_of_radius_sqrt_r2_minus_d2() {
    let (spline, active) = scene(Scene::Sphere, 64);
    let cam = from_above(&spline);
    let rho = (0.8f64 * 0.8 - D * D).sqrt();
    let edge = 1.5 * pixel_on_plane(&cam);
    let rim = (2.0 * std::f64::consts::PI * rho / pixel_on_plane(&cam)) as usize;
    let all = frames(&spline, &active, &cam);
    agree_with_the_cpu(&all);
    for (name, out) in all {
        let (caps, expected) = check_cap(&name, &cam, &out, -1.0, rho, edge);
        assert!(caps.abs_diff(expected) < rim / 4, "{name}: {caps} against {expected}");
    }
    the_traversals_settle_the_caps(&spline, &active, &cam, rim / 8);
}

/// A shell between radii 0.55 and 0.85 cut at z = 0.2: its cap is the ring
/// between sqrt(r^2 - d^2) of each radius; inside the ring the ray falls
/// through the hollow to the inner wall below the plane.
#[test]
fn a_shell_cut_by_a_plane_shows_a_ring() {
    let grid = cellmarch_field::Grid::cubic(64, DVec3::splat(-1.0), DVec3::ONE).unwrap();
    let spline = fit_closure(&Shell { thickness: 0.3 }, grid, &NoProgress).unwrap();
    let active = spline.active_cells(ActiveSearch::Exact, &NoProgress);
    let cam = from_above(&spline);
    let (inner, outer) = ((0.55f64 * 0.55 - D * D).sqrt(), (0.85f64 * 0.85 - D * D).sqrt());
    let edge = 1.5 * pixel_on_plane(&cam);
    let rims = (2.0 * std::f64::consts::PI * (inner + outer) / pixel_on_plane(&cam)) as usize;
    let all = frames(&spline, &active, &cam);
    agree_with_the_cpu(&all);
    the_traversals_settle_the_caps(&spline, &active, &cam, rims / 8);
    for (name, out) in all {
        let (caps, expected) = check_cap(&name, &cam, &out, inner, outer, edge);
        assert!(caps.abs_diff(expected) < rims / 4, "{name}: {caps} against {expected}");
        let centre = seen(&cam, &out, cam.width / 2, cam.height / 2);
        assert!(
            matches!(centre, Seen::Surface(x) if (x.z + 0.55).abs() < 0.01),
            "{name}: the centre shows {centre:?}, not the inner wall's bottom at z = -0.55"
        );
    }
}
