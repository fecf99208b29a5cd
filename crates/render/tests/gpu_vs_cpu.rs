//! The GPU methods against the CPU reference and against each other (lavapipe in CI).

mod common;

use cellmarch_field::{ActiveSearch, NoProgress, Scene};
use cellmarch_render::{
    Camera, CpuScene, DrawOrder, GpuPath, GpuRenderer, Layout, Method, RenderError, RenderSettings, dense_cells,
    render_cpu,
};
use common::{camera, compare, gpu, gpu_with_binding_size, outline, scene};

fn settings(method: Method, layout: Layout, steps: u32) -> RenderSettings {
    RenderSettings {
        method,
        layout,
        steps,
        bisection: 12,
        // The raster passes; `tests/traversal.rs` checks the traversal.
        gpu_path: GpuPath::Raster,
        ..Default::default()
    }
}

#[test]
fn gpu_proposed_matches_the_cpu_reference() {
    let Some(ctx) = gpu() else { return };
    let (spline, active) = scene(Scene::HoleySphere, 32);
    let cam = camera(&spline, 96, 72);
    let cell = spline.grid().h.x;
    for layout in [Layout::Compact, Layout::Paper] {
        let s = settings(Method::Proposed, layout, 2000);
        let mut gpu = GpuRenderer::new(&ctx, &spline, &active, s, &cam).unwrap();
        let (g, _) = gpu.render(&cam, 1).unwrap();
        let c = render_cpu(&CpuScene::Active(&active), &cam, &s);
        let d = compare(&g, &c);
        println!("{layout:?}: {d:?}, cpu hits {}", c.hit_count());
        assert!(c.hit_count() > 300, "the scene is visible");
        assert_eq!(d.interior, 0, "{layout:?}: masks differ away from silhouettes");
        assert!(
            d.silhouette < c.hit_count() / 50,
            "{layout:?}: {} silhouette pixels differ",
            d.silhouette
        );
        assert!(
            d.p99_depth < 0.02 * cell,
            "{layout:?}: depth p99 {} vs cell {cell}",
            d.p99_depth
        );
    }
}

#[test]
fn proposed_sees_a_crossing_on_a_cell_face_as_the_cpu_does() {
    let Some(ctx) = gpu() else { return };
    // The README's main job: the holey sphere at 128^3, 512x512, M = 500. One
    // pixel on the sphere's front (214, 213) crossed f = 0 on a cell face, where
    // each of the two cells' f32 values rounded to the other side: the GPU
    // marched past it to the shell's back (1.1 units deeper) until each cell's
    // march began and ended a little past its faces, as exact's segments do.
    let (spline, active) = scene(Scene::HoleySphere, 128);
    let cam = camera(&spline, 512, 512);
    let s = RenderSettings::default();
    let (g, _) = GpuRenderer::new(&ctx, &spline, &active, s, &cam)
        .unwrap()
        .render(&cam, 1)
        .unwrap();
    let c = cellmarch_render::render_sparse(&cellmarch_render::SparseCells::new(&active).unwrap(), &cam, &s);
    let d = compare(&c, &g);
    assert_eq!(d.interior + d.silhouette, 0, "{d:?}");
    assert!(d.max_depth < 1e-3, "a pixel's depth differs: {d:?}");
}

#[test]
fn gpu_conventional_matches_the_cpu_reference_and_proposed_at_high_m() {
    let Some(ctx) = gpu() else { return };
    let (spline, active) = scene(Scene::Torus, 24);
    let cam = camera(&spline, 80, 60);
    let cell = spline.grid().h.x;
    let conv = settings(Method::Conventional, Layout::Compact, 4000);
    let (g, _) = GpuRenderer::new(&ctx, &spline, &active, conv, &cam)
        .unwrap()
        .render(&cam, 1)
        .unwrap();
    let cells = dense_cells(&spline);
    let c = render_cpu(
        &CpuScene::Dense {
            grid: *spline.grid(),
            cells: &cells,
        },
        &cam,
        &conv,
    );
    // Both sides march the same steps and bisect 12 times (to step / 4096), so
    // they refine the same crossing and part only by f32 against f64: in the
    // sample positions (depths near 2, rounding ~1e-7 of that) and in f, over
    // the slope of f along grazing rays. On lavapipe (2026-12) the largest
    // difference is 1.7e-5 (2.1e-5 against proposed) of a step of 8.7e-4: a
    // tenth of a step leaves 4x margin, and a crossing found a step away (a
    // march that skips or repeats a sample) fails. Which pixels are hit can
    // differ only on rays that graze the surface within rounding, on the
    // outline: lavapipe differs on none of its 84 outline pixels; a tenth of
    // them is left to other GPUs' rounding, while a silhouette moved by one
    // pixel changes about all of them.
    let step = spline.grid().diagonal() / f64::from(conv.steps);
    let d = compare(&g, &c);
    println!("conventional gpu vs cpu: {d:?}, outline {}, step {step}", outline(&c));
    assert_eq!(d.interior, 0);
    assert!(d.silhouette <= outline(&c) / 10, "{d:?}, outline {}", outline(&c));
    assert!(d.p99_depth < 0.02 * cell, "depth p99 {}", d.p99_depth);
    assert!(d.max_depth < 0.1 * step, "{d:?} vs step {step}");
    let prop = settings(Method::Proposed, Layout::Compact, 4000);
    let (p, _) = GpuRenderer::new(&ctx, &spline, &active, prop, &cam)
        .unwrap()
        .render(&cam, 1)
        .unwrap();
    let d = compare(&g, &p);
    println!("conventional vs proposed: {d:?}, outline {}", outline(&p));
    assert_eq!(d.interior, 0);
    assert!(d.silhouette <= outline(&p) / 10, "{d:?}, outline {}", outline(&p));
    assert!(d.p99_depth < 0.02 * cell, "depth p99 {}", d.p99_depth);
    assert!(d.max_depth < 0.1 * step, "{d:?} vs step {step}");
}

#[test]
fn draw_order_does_not_change_the_picture() {
    let Some(ctx) = gpu() else { return };
    let (spline, active) = scene(Scene::Gyroid, 24);
    let cam = camera(&spline, 64, 64);
    let mut s = settings(Method::Proposed, Layout::Compact, 1000);
    let (a, _) = GpuRenderer::new(&ctx, &spline, &active, s, &cam)
        .unwrap()
        .render(&cam, 1)
        .unwrap();
    s.order = DrawOrder::Index;
    let (b, _) = GpuRenderer::new(&ctx, &spline, &active, s, &cam)
        .unwrap()
        .render(&cam, 1)
        .unwrap();
    let d = compare(&a, &b);
    assert_eq!(d.interior + d.silhouette, 0, "{d:?}");
    assert!(d.max_depth < 1e-5, "{d:?}");
}

#[test]
fn changed_per_frame_settings_render_as_a_new_renderer_would() {
    let Some(ctx) = gpu() else { return };
    let (spline, active) = scene(Scene::HoleySphere, 24);
    let cam = camera(&spline, 64, 64);
    for method in [Method::Proposed, Method::Conventional, Method::Exact] {
        let first = settings(method, Layout::Compact, 40);
        let mut reused = GpuRenderer::new(&ctx, &spline, &active, first, &cam).unwrap();
        let (coarse, _) = reused.render(&cam, 1).unwrap();
        let mut second = settings(method, Layout::Compact, 3000);
        second.bisection = 20;
        second.tolerance = 1e-3;
        second.shading.color = [0.2, 0.9, 0.4];
        reused.set_settings(second).unwrap();
        let (changed, _) = reused.render(&cam, 1).unwrap();
        let (fresh, _) = GpuRenderer::new(&ctx, &spline, &active, second, &cam)
            .unwrap()
            .render(&cam, 1)
            .unwrap();
        assert_eq!(changed, fresh, "{method:?}");
        assert_ne!(coarse.color, changed.color, "{method:?}: the change is visible");
        let mut other = second;
        other.order = DrawOrder::Index;
        assert!(
            reused.set_settings(other).is_err(),
            "{method:?}: a new draw order needs a new renderer"
        );
        assert_eq!(reused.settings(), &second);
    }
}

#[test]
fn reported_bytes_follow_the_layouts_formulas() {
    let Some(ctx) = gpu() else { return };
    let (spline, active) = scene(Scene::Sphere, 16);
    let cam = camera(&spline, 8, 8);
    let n = active.len() as u64;
    let bytes = |method, layout| {
        let r = GpuRenderer::new(&ctx, &spline, &active, settings(method, layout, 50), &cam).unwrap();
        r.buffer_bytes()
            .iter()
            .filter(|b| b.name != "uniforms")
            .map(|b| b.bytes)
            .sum::<u64>()
    };
    assert_eq!(bytes(Method::Proposed, Layout::Paper), 1116 * n);
    // 24-bit cell indices: 4 per 3 words; the cube's 36 indices once.
    assert_eq!(
        bytes(Method::Proposed, Layout::Compact),
        108 * n + 4 * (3 * n).div_ceil(4) + 144
    );
    // `exact`: 8 bytes of surface box more per drawn cell; cells that clipping
    // shows to hold no zero are not uploaded.
    let exact = bytes(Method::Exact, Layout::Compact);
    assert!(exact <= 116 * n + 4 * (3 * n).div_ceil(4) + 144, "{exact}");
    assert!(exact >= 116 * (n - n / 10) + 144, "{exact}");
    assert!(bytes(Method::Proposed, Layout::Compact) * 10 <= bytes(Method::Proposed, Layout::Paper));
    assert_eq!(bytes(Method::Conventional, Layout::Compact), 108 * 16 * 16 * 16);
}

#[test]
fn gpu_exact_matches_the_cpu_exact_reference_on_every_scene() {
    let Some(ctx) = gpu() else { return };
    for (scene_kind, res) in [
        (Scene::HoleySphere, 32),
        (Scene::Sphere, 24),
        (Scene::Torus, 24),
        (Scene::Gyroid, 24),
    ] {
        let (spline, active) = scene(scene_kind, res);
        let cam = camera(&spline, 80, 60);
        let cell = spline.grid().h.x;
        let s = RenderSettings {
            method: Method::Exact,
            ..Default::default()
        };
        let (g, _) = GpuRenderer::new(&ctx, &spline, &active, s, &cam)
            .unwrap()
            .render(&cam, 1)
            .unwrap();
        let c = render_cpu(&CpuScene::Active(&active), &cam, &s);
        let d = compare(&g, &c);
        println!("exact {scene_kind:?}: {d:?}, cpu hits {}", c.hit_count());
        assert!(c.hit_count() > 200, "{scene_kind:?} is visible");
        assert_eq!(d.interior, 0, "{scene_kind:?}: masks differ away from silhouettes");
        assert!(d.silhouette <= c.hit_count() / 100, "{scene_kind:?}: {d:?}");
        assert!(
            d.p99_depth < 0.01 * cell,
            "{scene_kind:?}: depth p99 {} vs cell {cell}",
            d.p99_depth
        );
    }
}

#[test]
fn cells_split_over_several_bindings_render_as_in_one() {
    let Some(ctx) = gpu() else { return };
    let binding = 64 * 1024;
    let Some(small) = gpu_with_binding_size(binding) else {
        return;
    };
    let (spline, active) = scene(Scene::HoleySphere, 32);
    let cam = camera(&spline, 96, 80);
    for method in [Method::Proposed, Method::Exact] {
        let s = settings(method, Layout::Compact, 200);
        let mut whole = GpuRenderer::new(&ctx, &spline, &active, s, &cam).unwrap();
        let mut split = GpuRenderer::new(&small, &spline, &active, s, &cam).unwrap();
        let cells: Vec<u64> = split
            .buffer_bytes()
            .iter()
            .filter(|b| b.name.starts_with("cells"))
            .map(|b| b.bytes)
            .collect();
        assert!(cells.len() >= 5, "{method:?}: {cells:?}");
        assert!(cells.iter().all(|&b| b <= binding), "{method:?}: {cells:?}");
        let (a, _) = whole.render(&cam, 1).unwrap();
        let (b, _) = split.render(&cam, 1).unwrap();
        assert!(a.hit_count() > 300, "{}", a.hit_count());
        let d = compare(&a, &b);
        assert_eq!((d.silhouette, d.interior), (0, 0), "{method:?}: {d:?}");
        assert_eq!(d.max_depth, 0.0, "{method:?}: the same arithmetic on the same cells");
        assert_eq!(a.color, b.color, "{method:?}");
        if method == Method::Exact {
            let counts = (
                whole.count_fragments(&cam).unwrap(),
                split.count_fragments(&cam).unwrap(),
            );
            assert_eq!(counts.0, counts.1);
        }
        // A new isovalue's cells go into the same bindings.
        let fewer = spline.level_set(0.2).active_cells(ActiveSearch::Exact, &NoProgress);
        split.set_active_cells(&fewer, &cam).unwrap();
        let (c, _) = split.render(&cam, 1).unwrap();
        let reference = GpuRenderer::new(&ctx, &spline.level_set(0.2), &fewer, s, &cam)
            .unwrap()
            .render(&cam, 1)
            .unwrap()
            .0;
        assert_eq!(c.color, reference.color, "{method:?} after new cells");
        // Cells that need more bindings than the renderer holds: the pass is made anew.
        let mut grown = GpuRenderer::new(&small, &spline.level_set(0.2), &fewer, s, &cam).unwrap();
        let bindings = |r: &GpuRenderer| r.buffer_bytes().iter().filter(|b| b.name.starts_with("cells")).count();
        let before = bindings(&grown);
        grown.set_active_cells(&active, &cam).unwrap();
        assert!(
            bindings(&grown) > before,
            "{method:?}: {before} bindings, then {}",
            bindings(&grown)
        );
        let (g, _) = grown.render(&cam, 1).unwrap();
        assert_eq!(g.color, a.color, "{method:?} after more cells");
    }
    // Past the bindings a stage may hold: refused, naming the limit.
    let tiny = gpu_with_binding_size(4096).unwrap();
    let s = settings(Method::Proposed, Layout::Compact, 200);
    match GpuRenderer::new(&tiny, &spline, &active, s, &cam) {
        Err(RenderError::TooLarge { what, .. }) => assert!(what.contains("storage bindings"), "{what}"),
        Err(e) => panic!("{e}"),
        Ok(_) => panic!("{} cells fit in bindings of 4 KiB", active.len()),
    }
}

/// A ball of `radius` around `centre`, positive inside.
struct Ball {
    centre: glam::DVec3,
    radius: f64,
}

impl cellmarch_field::Closure for Ball {
    fn eval(&self, x: glam::DVec3) -> f64 {
        self.radius - (x - self.centre).length()
    }
    fn lipschitz(&self) -> f64 {
        1.0
    }
}

#[test]
fn a_grid_of_more_than_2_to_the_32_cells_stores_cell_coordinates_and_renders_as_the_cpu() {
    let Some(ctx) = gpu() else { return };
    // 4096 x 4096 x 300 cells of edge 1; the ball's cells have linear indices past 2^32.
    let grid = cellmarch_field::Grid::new(
        [4096, 4096, 300],
        glam::DVec3::ZERO,
        glam::DVec3::new(4096.0, 4096.0, 300.0),
    )
    .unwrap();
    assert!(grid.cell_count() > u64::from(u32::MAX));
    let centre = glam::DVec3::new(4000.3, 4001.7, 290.2);
    let ball = Ball { centre, radius: 4.2 };
    let spline = cellmarch_field::fit_closure(&ball, grid, &NoProgress).unwrap();
    let active = spline.active_cells(ActiveSearch::Exact, &NoProgress);
    assert!(!active.is_empty());
    let far = (0..active.len())
        .map(|n| cellmarch_render::linear_index(grid.dims, active.cell_index(n)))
        .max()
        .unwrap();
    assert!(far > u64::from(u32::MAX), "{far}");
    let mut cam = Camera::framing(centre - 6.0, centre + 6.0, 64, 48);
    cam.target = centre;
    for method in [Method::Proposed, Method::Exact] {
        let s = settings(method, Layout::Compact, 20000);
        let renderer = GpuRenderer::new(&ctx, &spline, &active, s, &cam).unwrap();
        let ids: u64 = renderer
            .buffer_bytes()
            .iter()
            .filter(|b| b.name.starts_with("cells"))
            .map(|b| b.bytes)
            .sum();
        assert!(
            ids >= 116 * active.len() as u64,
            "two words of (i, j, k) per cell: {ids}"
        );
        let (g, _) = { renderer }.render(&cam, 1).unwrap();
        let c = render_cpu(&CpuScene::Active(&active), &cam, &s);
        assert!(c.hit_count() > 200, "the ball is in view: {}", c.hit_count());
        let d = compare(&g, &c);
        assert_eq!(d.interior, 0, "{method:?}: {d:?}");
        assert!(d.silhouette <= c.hit_count() / 50, "{method:?}: {d:?}");
        assert!(d.p99_depth < 0.01, "{method:?}: {d:?}");
    }
}
