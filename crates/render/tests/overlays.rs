//! The viewer's two debug views on the GPU: the work view and the active cells'
//! outlines change the colour only, and show what they claim to.

mod common;

use cellmarch_field::Scene;
use cellmarch_render::{ColorBy, GpuRenderer, Method, RenderOutput, RenderSettings};
use common::{camera, gpu, scene};

fn settings(method: Method, steps: u32, color_by: ColorBy) -> RenderSettings {
    let mut s = RenderSettings {
        method,
        steps,
        ..RenderSettings::default()
    };
    s.shading.color_by = color_by;
    s
}

fn luminance(out: &RenderOutput, pixels: impl Iterator<Item = usize>) -> f64 {
    let (sum, n) = pixels.fold((0.0, 0usize), |(s, n), i| {
        let c = out.color[i];
        (s + f64::from(c[0]) + f64::from(c[1]) + f64::from(c[2]), n + 1)
    });
    sum / n.max(1) as f64
}

#[test]
fn the_work_view_keeps_the_hits_and_grows_with_the_steps() {
    let Some(ctx) = gpu() else { return };
    let (spline, active) = scene(Scene::HoleySphere, 24);
    let cam = camera(&spline, 64, 64);
    let render = |s: RenderSettings| {
        GpuRenderer::new(&ctx, &spline, &active, s, &cam)
            .unwrap()
            .render(&cam, 1)
            .unwrap()
            .0
    };
    for method in [Method::Proposed, Method::Exact, Method::Conventional] {
        let shaded = render(settings(method, 500, ColorBy::Surface));
        let work = render(settings(method, 500, ColorBy::Work));
        assert_eq!(shaded.depth, work.depth, "{method:?}: the same hits");
        assert_eq!(shaded.normals, work.normals, "{method:?}");
        assert_ne!(shaded.color, work.color, "{method:?}: the colour shows the work");
    }
    // More steps per cell: more work at the same hits, so brighter.
    let hits: Vec<usize> = {
        let s = render(settings(Method::Proposed, 50, ColorBy::Work));
        (0..s.depth.len()).filter(|&i| s.depth[i].is_finite()).collect()
    };
    let few = render(settings(Method::Proposed, 50, ColorBy::Work));
    let many = render(settings(Method::Proposed, 5000, ColorBy::Work));
    assert!(
        luminance(&many, hits.iter().copied()) > luminance(&few, hits.iter().copied()) + 10.0,
        "{} vs {}",
        luminance(&many, hits.iter().copied()),
        luminance(&few, hits.iter().copied())
    );
    // `conventional` colours its misses inside the domain: they cost the most.
    let conventional = render(settings(Method::Conventional, 500, ColorBy::Work));
    let background = render(settings(Method::Conventional, 500, ColorBy::Surface)).color[0];
    let misses_coloured = (0..conventional.depth.len())
        .filter(|&i| !conventional.depth[i].is_finite() && conventional.color[i] != background)
        .count();
    assert!(misses_coloured > 100, "{misses_coloured} coloured misses");
}

#[test]
fn outlines_change_only_the_colour_and_only_near_the_active_cells() {
    let Some(ctx) = gpu() else { return };
    let (spline, active) = scene(Scene::Sphere, 16);
    let cam = camera(&spline, 96, 96);
    for method in [Method::Proposed, Method::Conventional] {
        let s = settings(method, 500, ColorBy::Surface);
        let mut renderer = GpuRenderer::new(&ctx, &spline, &active, s, &cam).unwrap();
        let (plain, _) = renderer.render(&cam, 1).unwrap();
        renderer.set_outlines(Some(&active)).unwrap();
        let (outlined, _) = renderer.render(&cam, 1).unwrap();
        assert!(
            renderer
                .buffer_bytes()
                .iter()
                .any(|b| b.name == "outline cells" && b.bytes == active.len() as u64 * 4)
        );
        assert_eq!(plain.depth, outlined.depth, "{method:?}");
        let changed: Vec<usize> = (0..plain.color.len())
            .filter(|&i| plain.color[i] != outlined.color[i])
            .collect();
        assert!(changed.len() > 50, "{method:?}: {} pixels outlined", changed.len());
        // The image's corners see no active cell: no line there.
        let w = cam.width as usize;
        for corner in [0, w - 1, w * (w - 1), w * w - 1] {
            assert!(!changed.contains(&corner), "{method:?}: corner {corner}");
        }
        renderer.set_outlines(None).unwrap();
        assert_eq!(renderer.render(&cam, 1).unwrap().0, plain, "{method:?}: removed");
    }
}
