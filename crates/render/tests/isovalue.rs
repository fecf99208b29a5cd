//! A new isovalue on the device: the index's cells, swapped into a renderer,
//! draw what a new renderer over them draws, and what the shifted field draws.

mod common;

use cellmarch_field::{ActiveSearch, Grid, IsoIndex, NoProgress, Spline, Volume, fit_volume};
use cellmarch_render::{GpuRenderer, Layout, Method, RenderOutput, RenderSettings};
use common::{camera, compare, gpu};
use glam::DVec3;

/// A smooth 24^3 volume: a sum of two blobs, so that its levels are nested surfaces.
fn blobs() -> Spline {
    let n = 24u32;
    let grid = Grid::new([n; 3], DVec3::splat(-1.0), DVec3::splat(1.0)).unwrap();
    let mut data = Vec::new();
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                let x = grid.min + (DVec3::new(i.into(), j.into(), k.into()) + 0.5) * grid.h;
                let blob = |c: DVec3, r: f64| (-(x - c).length_squared() / (r * r)).exp();
                data.push((blob(DVec3::new(-0.3, 0.0, 0.1), 0.5) + 0.8 * blob(DVec3::new(0.4, 0.2, -0.1), 0.4)) as f32);
            }
        }
    }
    fit_volume(&Volume { dims: [n; 3], data }, grid).unwrap()
}

fn settings(method: Method, layout: Layout) -> RenderSettings {
    RenderSettings {
        method,
        layout,
        steps: 200,
        ..RenderSettings::default()
    }
}

fn same_frame(a: &RenderOutput, b: &RenderOutput) -> bool {
    a.color == b.color && a.depth.iter().zip(&b.depth).all(|(x, y)| x.to_bits() == y.to_bits())
}

#[test]
fn swapped_cells_draw_what_a_new_renderer_draws() {
    let Some(ctx) = gpu() else { return };
    let spline = blobs();
    let index = IsoIndex::new(&spline, &NoProgress);
    let cam = camera(&spline, 64, 64);
    let (low, high) = (0.3, 0.6);
    let cells_low = index.active_cells(&spline, low, ActiveSearch::Exact).unwrap();
    let cells_high = index.active_cells(&spline, high, ActiveSearch::Exact).unwrap();
    assert!(cells_high.len() < cells_low.len() && !cells_high.is_empty());
    for (method, layout) in [
        (Method::Proposed, Layout::Compact),
        (Method::Proposed, Layout::Paper),
        (Method::Exact, Layout::Compact),
    ] {
        let s = settings(method, layout);
        let mut swapped = GpuRenderer::new(&ctx, &spline, &cells_low, s, &cam).unwrap();
        let (at_low, _) = swapped.render(&cam, 1).unwrap();
        swapped.set_active_cells(&cells_high, &cam).unwrap();
        let (at_high, _) = swapped.render(&cam, 1).unwrap();
        let (fresh, _) = GpuRenderer::new(&ctx, &spline, &cells_high, s, &cam)
            .unwrap()
            .render(&cam, 1)
            .unwrap();
        assert!(same_frame(&at_high, &fresh), "{method:?} {layout:?}");
        // The inner level is a smaller surface.
        assert!(
            at_high.hit_count() < at_low.hit_count(),
            "{method:?}: {} vs {}",
            at_high.hit_count(),
            at_low.hit_count()
        );
        // And it is the zero set of the shifted field, within the shift's rounding.
        let level = spline.level_set(high);
        let shifted_cells = level.active_cells(ActiveSearch::Exact, &NoProgress);
        let (shifted, _) = GpuRenderer::new(&ctx, &level, &shifted_cells, s, &cam)
            .unwrap()
            .render(&cam, 1)
            .unwrap();
        let d = compare(&at_high, &shifted);
        assert!(
            d.interior == 0 && d.silhouette <= 4 && d.max_depth < 1e-3,
            "{method:?}: {d:?}"
        );
    }
}

#[test]
fn conventional_and_another_grid_are_refused() {
    let Some(ctx) = gpu() else { return };
    let spline = blobs();
    let index = IsoIndex::new(&spline, &NoProgress);
    let cam = camera(&spline, 32, 32);
    let cells = index.active_cells(&spline, 0.4, ActiveSearch::Exact).unwrap();
    let mut conventional = GpuRenderer::new(
        &ctx,
        &spline,
        &cells,
        settings(Method::Conventional, Layout::Compact),
        &cam,
    )
    .unwrap();
    let err = conventional.set_active_cells(&cells, &cam).unwrap_err();
    assert!(err.to_string().contains("conventional"), "{err}");
    let other = common::scene(cellmarch_field::Scene::Sphere, 16).1;
    let mut proposed =
        GpuRenderer::new(&ctx, &spline, &cells, settings(Method::Proposed, Layout::Compact), &cam).unwrap();
    let err = proposed.set_active_cells(&other, &cam).unwrap_err();
    assert!(err.to_string().contains("not the renderer's"), "{err}");
}
