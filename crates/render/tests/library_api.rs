//! What a library user meets beyond the image: the hit depth
//! (`DepthMode::Hit`) changes only what the depth buffer holds (cellmarch's own
//! image is the one of the cell-face depth), and a lost device is a typed
//! error, not a panic.

mod common;

use cellmarch_field::Scene;
use cellmarch_render::{DepthMode, GpuRenderer, Layout, Method, RenderSettings};
use common::{camera, compare, gpu, scene};

#[test]
fn hit_depth_draws_the_same_image_as_face_depth() {
    let Some(ctx) = gpu() else { return };
    let (spline, active) = scene(Scene::HoleySphere, 32);
    let cam = camera(&spline, 96, 96);
    for method in [Method::Proposed, Method::Exact] {
        let render = |depth| {
            let s = RenderSettings {
                method,
                depth,
                ..RenderSettings::default()
            };
            GpuRenderer::new(&ctx, &spline, &active, s, &cam)
                .unwrap()
                .render(&cam, 1)
                .unwrap()
                .0
        };
        let (face, hit) = (render(DepthMode::Face), render(DepthMode::Hit));
        assert!(face.hit_count() > 1000);
        let d = compare(&face, &hit);
        assert!(
            d.interior == 0 && d.silhouette <= 4 && d.max_depth < 1e-5,
            "{method:?}: {d:?}"
        );
    }
    let paper = RenderSettings {
        layout: Layout::Paper,
        depth: DepthMode::Hit,
        ..RenderSettings::default()
    };
    let err = GpuRenderer::new(&ctx, &spline, &active, paper, &cam)
        .err()
        .expect("refused");
    assert!(err.to_string().contains("--depth-mode hit"), "{err}");
}

#[test]
fn a_lost_device_is_a_typed_error_not_a_panic() {
    let Some(ctx) = gpu() else { return };
    let (spline, active) = scene(Scene::Sphere, 16);
    let cam = camera(&spline, 32, 32);
    let mut renderer = GpuRenderer::new(&ctx, &spline, &active, RenderSettings::default(), &cam).unwrap();
    renderer.render(&cam, 1).unwrap();
    assert_eq!(ctx.lost(), None);
    // As a driver reset or an unplugged GPU would.
    ctx.device.destroy();
    let lost = |e: cellmarch_render::RenderError| matches!(e, cellmarch_render::RenderError::DeviceLost(_));
    let err = renderer.render(&cam, 1).unwrap_err();
    assert!(lost(err), "render after the loss");
    assert!(ctx.lost().is_some());
    let err = renderer.read_frame().unwrap_err();
    assert!(lost(err), "readback after the loss");
    let err = GpuRenderer::new(&ctx, &spline, &active, RenderSettings::default(), &cam)
        .err()
        .unwrap();
    assert!(err.to_string().contains("device was lost"), "{err}");
}
