//! The hit depth (`DepthMode::Hit`) changes only what the depth buffer holds:
//! cellmarch's own image is the one of the cell-face depth.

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
        assert!(d.interior == 0 && d.silhouette <= 4 && d.max_depth < 1e-5, "{method:?}: {d:?}");
    }
    let paper = RenderSettings {
        layout: Layout::Paper,
        depth: DepthMode::Hit,
        ..RenderSettings::default()
    };
    let err = GpuRenderer::new(&ctx, &spline, &active, paper, &cam).err().expect("refused");
    assert!(err.to_string().contains("--depth-mode hit"), "{err}");
}
