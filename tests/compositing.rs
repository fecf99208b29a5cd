//! A host's mesh and cellmarch's surface in one render pass with one depth
//! buffer, through the public API only (`examples/support` is the host): a box
//! that pierces the implicit sphere, checked per pixel against which of the
//! two a ray meets first. The hit depth (`DepthMode::Hit`) is right there; the
//! paper's cell-face depth (`DepthMode::Face`) is right only where the mesh
//! stays out of the cells' cubes, and wrong where it pierces the surface.

#[path = "../examples/support/mod.rs"]
mod support;

use cellmarch::field::{ActiveCells, ActiveSearch, NoProgress, Scene, Spline, fit_scene};
use cellmarch::render::{
    Camera, DepthMode, GpuContext, GpuPath, GpuRenderer, HostTarget, Method, RenderSettings, SparseCells, render_sparse,
};
use cellmarch_testkit::gpu;
use glam::{DMat4, DVec3, Mat4, Vec3};
use support::{BoxPlacement, MeshBox, OFFSCREEN_FORMAT, Offscreen};

const SIZE: u32 = 96;
const BOX_RED: [u8; 4] = [255, 0, 0, 255];

/// The host's matrices and the camera cellmarch reads from them.
fn host_camera() -> (DMat4, Camera) {
    let view = DMat4::look_at_rh(DVec3::new(0.9, 0.7, 2.4), DVec3::ZERO, DVec3::Y);
    let projection = DMat4::perspective_rh(40f64.to_radians(), 1.0, 0.1, 10.0);
    let camera = Camera::from_matrices(view, projection, SIZE, SIZE).expect("a perspective");
    (projection * view, camera)
}

/// Which of the two a pixel shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Front {
    Mesh,
    Other,
    /// Too close to call (depths within `margin`), or next to a change.
    Either,
}

/// Per pixel, which is in front: the box's slab intersection against the
/// CPU renderer's depth of the surface.
fn expected(camera: &Camera, active: &ActiveCells, placement: &BoxPlacement, margin: f64) -> Vec<Front> {
    let exact = RenderSettings {
        method: Method::Exact,
        ..RenderSettings::default()
    };
    let surface = render_sparse(&SparseCells::new(active).unwrap(), camera, &exact);
    let forward = camera.frame().forward;
    let (lo, hi) = (placement.lo.as_dvec3(), placement.hi.as_dvec3());
    let front: Vec<Front> = (0..SIZE * SIZE)
        .map(|n| {
            let d = camera.ray(n % SIZE, n / SIZE);
            let box_z = slab(camera.eye, d, lo, hi).map_or(f64::INFINITY, |t| t * d.dot(forward));
            let surface_z = f64::from(surface.depth[n as usize]);
            let surface_z = if surface_z.is_finite() {
                surface_z
            } else {
                f64::INFINITY
            };
            if box_z.is_infinite() && surface_z.is_infinite() || (box_z - surface_z).abs() < margin {
                Front::Either
            } else if box_z < surface_z {
                Front::Mesh
            } else {
                Front::Other
            }
        })
        .collect();
    // Pixels next to a change of the answer are the rasterizers' to decide.
    (0..SIZE * SIZE)
        .map(|n| {
            let (x, y) = ((n % SIZE) as i64, (n / SIZE) as i64);
            let here = front[n as usize];
            let steady = (-1..=1).all(|dy| {
                (-1..=1).all(|dx| {
                    let (u, v) = (x + dx, y + dy);
                    !(0..SIZE as i64).contains(&u)
                        || !(0..SIZE as i64).contains(&v)
                        || front[(v * SIZE as i64 + u) as usize] == here
                })
            });
            if steady { here } else { Front::Either }
        })
        .collect()
}

/// The ray's entry into the box lo..hi, if it meets it in front of the eye.
fn slab(o: DVec3, d: DVec3, lo: DVec3, hi: DVec3) -> Option<f64> {
    let (mut near, mut far) = (0.0f64, f64::INFINITY);
    for a in 0..3 {
        let (t0, t1) = ((lo[a] - o[a]) / d[a], (hi[a] - o[a]) / d[a]);
        near = near.max(t0.min(t1));
        far = far.min(t0.max(t1));
    }
    (near <= far).then_some(near)
}

/// The host's frame: its box, then cellmarch's cells, into one pass.
fn composite(
    ctx: &GpuContext,
    spline: &Spline,
    active: &ActiveCells,
    settings: RenderSettings,
    placement: &BoxPlacement,
) -> Vec<[u8; 4]> {
    let (view_proj, camera) = host_camera();
    let mut renderer = GpuRenderer::new(ctx, spline, active, settings, &camera).unwrap();
    let drawing = renderer.host_drawing(HostTarget::new(OFFSCREEN_FORMAT)).unwrap();
    renderer.prepare(&camera).unwrap();
    let target = Offscreen::new(&ctx.device, SIZE, SIZE);
    let mesh = MeshBox::new(&ctx.device, OFFSCREEN_FORMAT, support::DEPTH_FORMAT);
    mesh.update(&ctx.queue, view_proj.as_mat4(), placement);
    let mut encoder = ctx.device.create_command_encoder(&Default::default());
    {
        let mut pass = target.begin(&mut encoder, [0.02, 0.02, 0.03]);
        mesh.draw(&mut pass);
        renderer.draw_into(&drawing, &mut pass);
    }
    ctx.queue.submit([encoder.finish()]);
    target.read(&ctx.device, &ctx.queue)
}

/// Pixels showing the other than expected, and pixels where the box is expected in front.
fn wrong(pixels: &[[u8; 4]], expected: &[Front]) -> (usize, usize) {
    let mut wrong = 0;
    for (p, e) in pixels.iter().zip(expected) {
        let shows_mesh = *p == BOX_RED;
        wrong += usize::from(matches!((e, shows_mesh), (Front::Mesh, false) | (Front::Other, true)));
    }
    (wrong, expected.iter().filter(|e| **e == Front::Mesh).count())
}

fn red_box(lo: Vec3, hi: Vec3) -> BoxPlacement {
    BoxPlacement {
        lo,
        hi,
        model: Mat4::IDENTITY,
        color: [1.0, 0.0, 0.0],
        shade: false,
    }
}

fn settings(method: Method, depth: DepthMode) -> RenderSettings {
    RenderSettings {
        method,
        depth,
        steps: 1000,
        // A host's pass takes the rasterized cells.
        gpu_path: GpuPath::Raster,
        ..RenderSettings::default()
    }
}

#[test]
fn a_plate_through_the_sphere_is_in_front_exactly_where_it_is_nearer_with_hit_depth() {
    let Some(ctx) = gpu() else { return };
    let spline = fit_scene(Scene::Sphere, 24, &NoProgress).unwrap();
    let active = spline.active_cells(ActiveSearch::Exact, &NoProgress);
    let (_, camera) = host_camera();
    // A plate that cuts the sphere of radius 0.8 below its front cap: inside
    // the sphere near the axis, outside it (so in front) beyond a radius of 0.3.
    let plate = red_box(Vec3::new(-0.6, -0.6, 0.70), Vec3::new(0.6, 0.6, 0.74));
    let want = expected(&camera, &active, &plate, 0.02);
    for method in [Method::Exact, Method::Proposed] {
        let (hit_wrong, mesh_front) = wrong(
            &composite(&ctx, &spline, &active, settings(method, DepthMode::Hit), &plate),
            &want,
        );
        assert!(mesh_front > 300, "the plate shows: {mesh_front} pixels");
        assert!(hit_wrong <= 2, "{method:?}, hit depth: {hit_wrong} pixels wrong");
        // The cubes' (`exact`: surface boxes') faces lie in front of the
        // surface: where the plate leaves the sphere inside a cell, they hide it.
        let (face_wrong, _) = wrong(
            &composite(&ctx, &spline, &active, settings(method, DepthMode::Face), &plate),
            &want,
        );
        assert!(face_wrong > 20, "{method:?}, face depth: {face_wrong} pixels wrong");
    }
}

#[test]
fn a_box_clear_of_the_cells_is_right_in_both_depth_modes() {
    let Some(ctx) = gpu() else { return };
    let spline = fit_scene(Scene::Sphere, 24, &NoProgress).unwrap();
    let active = spline.active_cells(ActiveSearch::Exact, &NoProgress);
    let (_, camera) = host_camera();
    // A plate between the eye and the sphere, well clear of its cells
    // (one cell is 1/12), covering part of it.
    let plate = red_box(Vec3::new(0.05, -0.3, 1.15), Vec3::new(0.5, 0.35, 1.25));
    let want = expected(&camera, &active, &plate, 0.02);
    for depth in [DepthMode::Face, DepthMode::Hit] {
        let (bad, mesh_front) = wrong(
            &composite(&ctx, &spline, &active, settings(Method::Exact, depth), &plate),
            &want,
        );
        assert!(mesh_front > 100, "the plate shows: {mesh_front} pixels");
        assert!(bad <= 2, "{depth:?}: {bad} pixels wrong");
    }
}

#[test]
fn host_drawing_takes_the_compact_cells_only() {
    let Some(ctx) = gpu() else { return };
    let spline = fit_scene(Scene::Sphere, 16, &NoProgress).unwrap();
    let active = spline.active_cells(ActiveSearch::Exact, &NoProgress);
    let (_, camera) = host_camera();
    let conventional = RenderSettings {
        method: Method::Conventional,
        ..RenderSettings::default()
    };
    let renderer = GpuRenderer::new(&ctx, &spline, &active, conventional, &camera).unwrap();
    let err = renderer.host_drawing(HostTarget::new(OFFSCREEN_FORMAT)).unwrap_err();
    assert!(
        err.to_string()
            .contains("host's pass takes proposed (compact layout) or exact"),
        "{err}"
    );
    let err = settings(Method::Conventional, DepthMode::Hit).validate().unwrap_err();
    assert!(err.to_string().contains("hit depth needs"), "{err}");
}
