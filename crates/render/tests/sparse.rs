//! The fast CPU renderer (`render_sparse`) against the per-cell oracle
//! (`render_cpu`) and the GPU, on every built-in scene.

mod common;

use cellmarch_field::Scene;
use cellmarch_render::{Camera, CpuScene, GpuRenderer, Method, RenderSettings, SparseCells, render_cpu, render_sparse};
use common::{camera, cameras, compare, gpu, scene};
use glam::DVec3;

const SCENES: [(Scene, u32); 4] = [
    (Scene::HoleySphere, 32),
    (Scene::Sphere, 24),
    (Scene::Torus, 24),
    (Scene::Gyroid, 24),
];

fn settings(method: Method) -> RenderSettings {
    RenderSettings {
        method,
        steps: 400,
        bisection: 20,
        ..Default::default()
    }
}

#[test]
fn sparse_traversal_matches_the_oracle_on_every_scene() {
    for (kind, res) in SCENES {
        let (spline, active) = scene(kind, res);
        let sparse = SparseCells::new(&active).unwrap();
        for method in [Method::Exact, Method::Proposed] {
            let s = settings(method);
            for (n, cam) in cameras(&spline).iter().enumerate() {
                let oracle = render_cpu(&CpuScene::Active(&active), cam, &s);
                let fast = render_sparse(&sparse, cam, &s);
                let d = compare(&oracle, &fast);
                assert!(oracle.hit_count() > 50, "{kind:?} camera {n}: the surface is in view");
                assert_eq!(d.interior + d.silhouette, 0, "{kind:?} {method:?} camera {n}: {d:?}");
                let h = spline.grid().h.min_element();
                assert!(
                    d.max_depth < 1e-6 * h.max(1.0) + 1e-9,
                    "{kind:?} {method:?} camera {n}: {d:?}"
                );
            }
        }
    }
}

#[test]
fn sparse_exact_matches_the_gpu_exact() {
    let Some(ctx) = gpu() else { return };
    for (kind, res) in SCENES {
        let (spline, active) = scene(kind, res);
        let sparse = SparseCells::new(&active).unwrap();
        let s = settings(Method::Exact);
        let cam = camera(&spline, 96, 80);
        let fast = render_sparse(&sparse, &cam, &s);
        let (gpu, _) = GpuRenderer::new(&ctx, &spline, &active, s, &cam)
            .unwrap()
            .render(&cam, 1)
            .unwrap();
        let d = compare(&fast, &gpu);
        assert_eq!(d.interior, 0, "{kind:?}: {d:?}");
        assert!(d.silhouette <= 2, "{kind:?}: {d:?}");
        let tolerance = 1e-4 * spline.grid().h.min_element();
        assert!(d.p99_depth < tolerance, "{kind:?}: {d:?}");
    }
}

/// A ball far from the eye in a grid of several groups of bricks (more than 64
/// cells a side), seen from inside the domain and from outside: the traversal
/// crosses empty groups, empty bricks and empty cells before it.
#[test]
fn sparse_traversal_crosses_empty_groups_as_the_oracle_does() {
    use cellmarch_field::{ActiveSearch, Closure, Grid, NoProgress, fit_closure};
    struct Ball(DVec3, f64);
    impl Closure for Ball {
        fn eval(&self, x: DVec3) -> f64 {
            self.1 - (x - self.0).length()
        }
        fn lipschitz(&self) -> f64 {
            1.0
        }
    }
    let grid = Grid::new([150, 70, 140], DVec3::ZERO, DVec3::new(150.0, 70.0, 140.0)).unwrap();
    let centre = DVec3::new(120.0, 50.0, 115.0);
    let spline = fit_closure(&Ball(centre, 9.5), grid, &NoProgress).unwrap();
    let active = spline.active_cells(ActiveSearch::Exact, &NoProgress);
    let sparse = SparseCells::new(&active).unwrap();
    let inside = Camera {
        eye: DVec3::new(4.5, 3.0, 6.0),
        target: centre,
        up: DVec3::Y,
        fov_degrees: 12.0,
        width: 48,
        height: 40,
        host: None,
        pixel_offset: [0.0; 2],
    };
    let outside = Camera {
        eye: DVec3::new(-60.0, -20.0, -50.0),
        ..inside
    };
    for (name, cam) in [("inside", inside), ("outside", outside)] {
        for method in [Method::Exact, Method::Proposed] {
            let s = settings(method);
            let oracle = render_cpu(&CpuScene::Active(&active), &cam, &s);
            let fast = render_sparse(&sparse, &cam, &s);
            assert!(
                oracle.hit_count() > 100,
                "{name}: the ball is in view ({})",
                oracle.hit_count()
            );
            let d = compare(&oracle, &fast);
            assert_eq!(d.interior + d.silhouette, 0, "{name} {method:?}: {d:?}");
            assert!(d.max_depth < 1e-6 * 150.0, "{name} {method:?}: {d:?}");
        }
    }
}
