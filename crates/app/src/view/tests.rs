//! UI tests of the viewer with egui_kittest on wgpu (lavapipe here): the panel
//! drives the renderer, the method shows in the picture, a bad file keeps the
//! scene, the window matches its snapshot, and the copied command line renders
//! the same pixels.

use std::time::Duration;

use clap::Parser;
use egui::accesskit::Role;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;

use cellmarch_render::{GpuContext, RenderOutput};
use glam::DVec3;

use super::Viewer;
use crate::cli::{Cli, Command, MethodArg, RenderArgs, RendererArg};
use crate::command_line::default_render_args;

const WINDOW: egui::Vec2 = egui::vec2(760.0, 480.0);

/// The holey sphere at 32^3 with M = `steps`, on the GPU (lavapipe here:
/// `auto` would draw on the CPU).
fn args(steps: u32) -> RenderArgs {
    let mut a = default_render_args();
    a.input.scene = Some("holey-sphere".into());
    a.input.res = 32;
    a.steps = steps;
    a.renderer = RendererArg::Gpu;
    a
}

fn harness(args: RenderArgs) -> Harness<'static, Viewer> {
    harness_of_size(args, WINDOW)
}

/// A harness whose window is `size` (a tall one shows the whole panel, so
/// that its lower controls can be clicked).
fn harness_of_size(args: RenderArgs, size: egui::Vec2) -> Harness<'static, Viewer> {
    Harness::builder()
        // Frames 1/60 s apart, as on screen (two clicks a frame apart make a double-click).
        .with_step_dt(1.0 / 60.0)
        .with_size(size)
        .wgpu_setup(super::wgpu_setup())
        .build_eframe(move |cc| Viewer::new(args, cc.wgpu_render_state.clone(), &cc.egui_ctx))
}

/// Steps until the scene job is done and the frame is drawn.
fn settle(h: &mut Harness<'_, Viewer>) {
    // A click lands in the next frame, and a new scene job starts in the one after.
    h.run_steps(2);
    let started = std::time::Instant::now();
    // A generous bound on a loaded machine; a job normally ends in seconds.
    while started.elapsed() < Duration::from_secs(300) {
        h.step();
        if h.state().is_idle() && !h.state().dirty && h.state().renderer.figures.source.is_some() {
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    assert!(h.state().is_idle(), "the scene job did not end");
    h.run_steps(3);
}

fn colors(h: &Harness<'_, Viewer>) -> Vec<[u8; 4]> {
    h.state().read_frame().expect("a frame").color
}

#[test]
fn the_panel_controls_change_the_renderer_settings() {
    let mut h = harness_of_size(args(500), egui::vec2(760.0, 1400.0));
    settle(&mut h);
    let (settings, _) = h.state().renderer.renderer_state().expect("a renderer");
    assert_eq!(settings.steps, 500);
    // Idle: with nothing changing, no frame asks for another.
    assert!(h.try_run().is_ok(), "the viewer repaints on its own");
    h.get_by_role_and_label(Role::Slider, "M (steps)")
        .set_value_accesskit(2000.0);
    h.get_by_role_and_label(Role::Slider, "bisection")
        .set_value_accesskit(4.0);
    h.get_by_label("outline the active cells").click();
    h.get_by_label("work (steps)").click();
    settle(&mut h);
    let (settings, buffers) = h.state().renderer.renderer_state().expect("a renderer");
    assert_eq!((settings.steps, settings.bisection), (2000, 4));
    assert_eq!(settings.shading.color_by, cellmarch_render::ColorBy::Work);
    assert!(buffers.iter().any(|b| b.name == "outline cells"), "{buffers:?}");
    h.get_by_label("exact").click();
    settle(&mut h);
    let (settings, _) = h.state().renderer.renderer_state().expect("a renderer");
    assert_eq!(settings.method, cellmarch_render::Method::Exact);
}

#[test]
fn the_gpu_path_and_precision_controls_rebuild_the_renderer_and_show_the_store() {
    let mut exact = args(500);
    exact.method = MethodArg::Exact;
    let mut h = harness(exact);
    settle(&mut h);
    let (settings, _) = h.state().renderer.renderer_state().expect("a renderer");
    assert_eq!(
        settings.gpu_path,
        cellmarch_render::GpuPath::Traversal,
        "the default path"
    );
    let store = h.state().renderer.figures.store.clone().expect("the traversal's store");
    // The figures show the store binding by binding.
    let _ = h.get_by_label_contains("bytes per active cell");
    let _ = h.get_by_label_contains("binding 0:");
    let traversal = colors(&h);
    h.get_by_label("f16").click();
    settle(&mut h);
    let half = h.state().renderer.figures.store.clone().expect("the traversal's store");
    assert_eq!(half.layout.precision, cellmarch_render::Precision::F16);
    assert!(half.coefficient_bytes * 2 <= store.coefficient_bytes + 4 * half.layout.sub_bricks);
    h.get_by_label("raster").click();
    settle(&mut h);
    let (settings, _) = h.state().renderer.renderer_state().expect("a renderer");
    assert_eq!(settings.gpu_path, cellmarch_render::GpuPath::Raster);
    assert!(
        h.state().renderer.figures.store.is_none(),
        "no store on the raster path"
    );
    // The same surface either way: the pictures differ on a few edge pixels at most.
    let raster = colors(&h);
    let changed = traversal.iter().zip(&raster).filter(|(a, b)| a != b).count();
    assert!(
        changed * 100 < traversal.len(),
        "{changed} of {} pixels",
        traversal.len()
    );
    assert!(h.state().args.gpu_path == crate::cli::GpuPathArg::Raster);
}

#[test]
fn toggling_the_method_changes_the_picture() {
    // At M = 20 a step spans several cells: the conventional march steps over
    // the thin shell where the proposed one, marching each cell, finds it.
    let mut h = harness(args(20));
    settle(&mut h);
    let proposed = colors(&h);
    let window_before = h.render().expect("the window renders");
    h.get_by_label("conventional").click();
    settle(&mut h);
    assert_eq!(h.state().args.method, MethodArg::Conventional);
    let conventional = colors(&h);
    let window_after = h.render().expect("the window renders");
    let changed = proposed.iter().zip(&conventional).filter(|(a, b)| a != b).count();
    assert!(
        changed * 50 > proposed.len(),
        "{changed} of {} pixels changed",
        proposed.len()
    );
    let shown = window_before
        .pixels()
        .zip(window_after.pixels())
        .filter(|(a, b)| a != b)
        .count();
    assert!(shown * 50 > changed, "{shown} window pixels changed");
}

#[test]
fn the_viewer_starts_on_auto_and_its_panel_says_what_auto_chose() {
    let mut a = args(500);
    a.renderer = default_render_args().renderer;
    assert_eq!(a.renderer, RendererArg::Auto);
    let mut h = harness(a);
    settle(&mut h);
    let v = h.state();
    let adapter = v
        .gpu()
        .map(|g| g.adapter.clone())
        .expect("eframe's device runs the passes");
    if cellmarch_render::is_software(&adapter) {
        let reason = v.cpu_reason().expect("auto draws on the CPU on a software adapter");
        assert_eq!(
            reason,
            super::renderer::CpuReason::Software(cellmarch_render::adapter_label(&adapter))
        );
        assert!(reason.to_string().contains("software rasterizer"), "{reason}");
        let _ = h.get_by_label(reason.short());
        assert!(v.adapter().starts_with("CPU"), "{}", v.adapter());
        assert!(v.read_frame().expect("the CPU's frame").hit_count() > 1000);
    } else {
        assert!(!v.on_cpu(), "auto draws on the GPU of a hardware adapter");
        let _ = h.get_by_label("the GPU");
    }
    // Work colours are the GPU's own: auto takes the device for them.
    h.get_by_label("work (steps)").click();
    settle(&mut h);
    assert!(!h.state().on_cpu(), "{:?}", h.state().cpu_reason());
    let _ = h.get_by_label("the GPU");
}

#[test]
fn the_cpu_renderer_draws_what_the_gpu_draws() {
    let mut a = args(500);
    a.method = MethodArg::Exact;
    let mut h = harness(a);
    settle(&mut h);
    let gpu = h.state().read_frame().expect("a frame");
    assert!(!h.state().on_cpu());
    h.get_by_label("CPU").click();
    settle(&mut h);
    let v = h.state();
    assert!(v.on_cpu() && v.adapter().starts_with("CPU"), "{}", v.adapter());
    assert_eq!(
        v.renderer.figures.source,
        Some(cellmarch_render::TimingSource::WallClock)
    );
    let _ = h.get_by_label("host bytes");
    let cpu = v.read_frame().expect("the CPU's frame");
    assert_eq!((cpu.width, cpu.height), (gpu.width, gpu.height));
    assert!(gpu.hit_count() > 1000, "the surface is in view");
    // Pixels at silhouettes and hole rims may go either way between the
    // GPU's f32 and the CPU's f64; everywhere else the same surface.
    let differ = (0..gpu.depth.len())
        .filter(|&n| match (gpu.is_hit(n), cpu.is_hit(n)) {
            (true, true) => (gpu.depth[n] - cpu.depth[n]).abs() > 1e-4 * gpu.depth[n],
            (a, b) => a != b,
        })
        .count();
    assert!(
        differ * 200 < gpu.hit_count(),
        "{differ} of {} pixels differ",
        gpu.hit_count()
    );
    h.get_by_label("GPU").click();
    settle(&mut h);
    assert!(!h.state().on_cpu() && h.state().renderer.renderer_state().is_some());
}

/// Window pixels that differ between two renders of the window.
fn differing(a: &image::RgbaImage, b: &image::RgbaImage) -> usize {
    a.pixels().zip(b.pixels()).filter(|(x, y)| x != y).count()
}

#[test]
fn switching_between_gpu_and_cpu_shows_each_renderers_frame() {
    // At M = 20 `conventional` steps over the thin shell that `proposed`
    // finds: the two pictures differ.
    let mut h = harness(args(20));
    settle(&mut h);
    h.get_by_label("CPU").click();
    settle(&mut h);
    let cpu_proposed = h.render().expect("the window renders");
    h.get_by_label("GPU").click();
    settle(&mut h);
    h.get_by_label("conventional").click();
    settle(&mut h);
    assert!(!h.state().on_cpu());
    let gpu_conventional = h.render().expect("the window renders");
    let apart = differing(&cpu_proposed, &gpu_conventional);
    assert!(apart > 2000, "{apart} window pixels differ");
    // Straight from the device's frame to the CPU's: the CPU's is on screen,
    // not the device's texture.
    h.get_by_label("proposed").click();
    h.get_by_label("CPU").click();
    settle(&mut h);
    assert!(h.state().on_cpu() && h.state().args.method == MethodArg::Proposed);
    let cpu_again = differing(&cpu_proposed, &h.render().expect("the window renders"));
    assert!(
        cpu_again * 10 < apart,
        "{cpu_again} window pixels differ from the CPU's first frame"
    );
}

#[test]
fn a_bad_file_shows_its_error_and_keeps_the_scene() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("broken.npy");
    std::fs::write(&bad, b"not a numpy file").unwrap();
    let mut h = harness(args(500));
    settle(&mut h);
    let before = colors(&h);
    let field = h.get_by_role(Role::TextInput);
    field.focus();
    field.type_text(&bad.display().to_string());
    h.run_steps(2);
    h.get_by_label("Load").click();
    settle(&mut h);
    let error = h.state().error.clone().expect("an error is shown");
    assert!(error.contains("broken.npy"), "{error}");
    let _ = h.get_by_label_contains("broken.npy");
    assert_eq!(h.state().args.input.scene.as_deref(), Some("holey-sphere"));
    assert_eq!(h.state().scene.wanted.input.scene.as_deref(), Some("holey-sphere"));
    assert_eq!(colors(&h), before, "the picture stays");
}

#[test]
fn curvature_colouring_and_anti_aliasing_change_the_picture() {
    let mut h = harness_of_size(args(500), egui::vec2(760.0, 1400.0));
    settle(&mut h);
    let plain = h.state().read_frame().expect("a frame");
    h.get_by_label("curvature").click();
    settle(&mut h);
    assert_eq!(
        h.state().args.color_by,
        crate::cli::ColorByArg::Curvature(cellmarch_render::Curvature::Mean)
    );
    let legend = h.state().renderer.figures.legend.clone().expect("a legend");
    assert_eq!(legend.title, "mean curvature");
    assert!(legend.range[1] > 0.0);
    let _ = h.get_by_label("mean curvature");
    let mean = colors(&h);
    let hits: Vec<usize> = (0..plain.color.len()).filter(|&n| plain.is_hit(n)).collect();
    let recoloured = hits.iter().filter(|&&n| mean[n] != plain.color[n]).count();
    assert!(
        recoloured * 10 > hits.len() * 9,
        "{recoloured} of {} hit pixels",
        hits.len()
    );
    assert!(
        (0..plain.color.len())
            .filter(|&n| !plain.is_hit(n))
            .all(|n| mean[n] == plain.color[n]),
        "background"
    );
    h.get_by_label("Gaussian").click();
    settle(&mut h);
    let legend = h.state().renderer.figures.legend.clone().expect("a legend");
    assert_eq!(legend.title, "Gaussian curvature");
    assert_ne!(colors(&h), mean);
    h.get_by_label("surface").click();
    settle(&mut h);
    assert_eq!(colors(&h), plain.color, "the surface again");
    assert!(h.state().renderer.figures.legend.is_none());
    h.get_by_role_and_label(Role::Slider, "anti-aliasing (N x N rays, at rest)")
        .set_value_accesskit(3.0);
    settle(&mut h);
    assert_eq!(h.state().args.aa, 3);
    let smooth = h.state().read_frame().expect("a frame");
    assert_eq!(smooth.depth, plain.depth, "depth stays the pixel centre's");
    let changed = (0..plain.color.len())
        .filter(|&n| smooth.color[n] != plain.color[n])
        .count();
    // Only the silhouettes and the holes' rims change, and they do.
    assert!(
        changed > 50 && changed * 10 < hits.len(),
        "{changed} pixels changed of {} hit",
        hits.len()
    );
    let distinct = |c: &[[u8; 4]]| c.iter().collect::<std::collections::HashSet<_>>().len();
    assert!(
        distinct(&smooth.color) > distinct(&plain.color),
        "edge pixels take mixed colours"
    );
    let (_, samples) = h.state().renderer.figures.picture.expect("the picture's figures");
    assert_eq!(samples, 9);
    // The panel with the new controls, the anti-aliased frame coloured by curvature.
    h.get_by_label("curvature").click();
    settle(&mut h);
    let _ = h.get_by_label("mean curvature");
    // The measured times (frame, FPS, the picture's) are masked out.
    snapshot_with_times_masked(&mut h, "viewer-seeing", "picture");
}

/// A clip plane added facing the camera cuts the sphere through its centre
/// and caps the cut (pixels with the plane's normal at the plane, drawn in the
/// cap colour); dragging its offset down cuts more away; a clip box around the
/// whole domain changes nothing; removing the plane gives the first picture.
#[test]
fn a_clip_plane_cuts_the_picture_and_caps_the_cut() {
    let mut h = harness_of_size(args(500), egui::vec2(760.0, 1600.0));
    settle(&mut h);
    let plain = h.state().read_frame().expect("a frame");
    h.get_by_label("add a clip plane (facing the camera)").click();
    settle(&mut h);
    let [nx, ny, nz, d] = h.state().args.clip[0];
    let forward = h.state().camera().expect("a camera").frame().forward;
    assert!(
        (DVec3::new(nx, ny, nz) + forward).length() < 1e-9,
        "it faces the camera"
    );
    let cut = h.state().read_frame().expect("a frame");
    let normal = [nx as f32, ny as f32, nz as f32];
    let caps = |f: &RenderOutput| {
        (0..f.color.len())
            .filter(|&n| f.is_hit(n) && f.normals[n] == normal)
            .count()
    };
    let cut_caps = caps(&cut);
    assert!(cut_caps > 200, "{cut_caps} cap pixels");
    assert_eq!(caps(&plain), 0);
    let [r, g, b, _] = cut.color[(0..cut.color.len()).find(|&n| cut.normals[n] == normal).unwrap()];
    assert!(b > r && b > g, "the cap colour (blue-grey): {r} {g} {b}");
    h.get_by_role_and_label(Role::Slider, "plane 1: offset along n")
        .set_value_accesskit(d - 0.5);
    settle(&mut h);
    let deeper = h.state().read_frame().expect("a frame");
    assert!(
        deeper.hit_count() < cut.hit_count(),
        "{} >= {}",
        deeper.hit_count(),
        cut.hit_count()
    );
    h.get_by_label("clip box").click();
    settle(&mut h);
    assert!(h.state().args.clip_box.is_some());
    assert_eq!(colors(&h), deeper.color, "a box around the domain cuts nothing");
    h.get_by_label("remove").click();
    settle(&mut h);
    assert!(h.state().args.clip.is_empty());
    assert_eq!(colors(&h), plain.color, "the whole sphere again");
    h.get_by_label("clip box").click();
    h.get_by_label("add a clip plane (facing the camera)").click();
    settle(&mut h);
    snapshot_with_times_masked(&mut h, "viewer-clipping", "picture");
    // Turned by hand after the camera moved, then kept facing it as it moves.
    let facing = |h: &Harness<'_, Viewer>| {
        let [nx, ny, nz, _] = h.state().args.clip[0];
        let forward = h.state().camera().expect("a camera").frame().forward;
        (DVec3::new(nx, ny, nz).normalize() + forward).length() < 1e-9
    };
    let turn = |h: &mut Harness<'_, Viewer>, eye: DVec3| {
        let mut pose = h.state().pose().expect("a pose");
        pose.eye = eye;
        h.state_mut().set_pose(pose);
        settle(h);
    };
    turn(&mut h, DVec3::new(3.0, 0.5, 0.2));
    assert!(!facing(&h), "the plane stays put while the camera moves");
    h.get_by_label("face the camera").click();
    settle(&mut h);
    assert!(facing(&h));
    h.get_by_label("plane 1 turns with the camera").click();
    turn(&mut h, DVec3::new(-0.5, 2.5, 1.5));
    h.run_steps(2);
    assert!(facing(&h), "it turns with the camera");
}

/// "add a level" puts a second isovalue inside the ball (its colour the
/// palette's, the first level turned half transparent): the frame composites
/// the two, the inner ball showing through the outer, drawn on the CPU's
/// worker; removing it gives the first picture again.
#[test]
fn a_second_level_shows_through_the_first() {
    let mut a = args(500);
    a.input.scene = Some("sphere".into());
    let mut h = harness_of_size(a, egui::vec2(760.0, 1600.0));
    settle(&mut h);
    let plain = h.state().read_frame().expect("a frame");
    h.get_by_label("add a level").click();
    settle(&mut h);
    let iso = h.state().args.input.iso.clone();
    assert_eq!(iso.len(), 2, "{iso:?}");
    assert!(iso[1] > iso[0], "the new level lies inside: {iso:?}");
    assert_eq!(h.state().args.opacity, Some(crate::cli::Opacities(vec![0.5, 1.0])));
    assert_eq!(h.state().cpu_reason(), Some(super::renderer::CpuReason::Levels));
    let both = h.state().read_frame().expect("a frame");
    let centre = (both.height / 2 * both.width + both.width / 2) as usize;
    let (p, b) = (plain.color[centre], both.color[centre]);
    assert!(
        b[2] > p[2] && b[0] < p[0],
        "the blue inner ball shows through: {p:?} -> {b:?}"
    );
    let outer_only = (0..plain.color.len())
        .filter(|&n| plain.is_hit(n) && both.color[n] != plain.color[n])
        .count();
    assert!(outer_only * 10 > plain.hit_count() * 9, "every hit is composited");
    let _ = h.get_by_label("level 2 colour");
    snapshot_with_times_masked(&mut h, "viewer-levels", "FPS");
    // The first level opaque: the inner ball is hidden again.
    h.get_by_role_and_label(Role::Slider, "level 1 opacity")
        .set_value_accesskit(1.0);
    settle(&mut h);
    let opaque = h.state().read_frame().expect("a frame");
    let (o, p) = (opaque.color[centre], plain.color[centre]);
    // The CPU's worker composites; the plain frame is the GPU's: within a code.
    assert!(
        (0..3).all(|k| o[k].abs_diff(p[k]) <= 1),
        "the outer ball alone: {o:?} {p:?}"
    );
    h.get_by_label("remove level 2").click();
    settle(&mut h);
    assert_eq!(h.state().args.input.iso.len(), 1);
    assert_eq!(h.state().args.opacity, None);
    let after = colors(&h);
    let differ = (0..after.len()).filter(|&n| after[n] != plain.color[n]).count();
    assert_eq!(
        differ,
        0,
        "one level again: {:?} {:?}",
        h.state().cpu_reason(),
        h.state().args.input.iso
    );
}

/// Compares the window with `tests/snapshots/NAME.png`, the figures' rows from
/// the frame time down to the row labelled `last_measured` masked out.
fn snapshot_with_times_masked(h: &mut Harness<'_, Viewer>, name: &str, last_measured: &str) {
    let time = h.get_by_label("frame time").rect();
    let last = h.get_by_label(last_measured).rect();
    h.mask(egui::Rect::from_min_max(
        time.min,
        egui::pos2(time.min.x + 300.0, last.max.y),
    ));
    h.snapshot_options(
        name,
        &egui_kittest::SnapshotOptions::new()
            .output_path("tests/snapshots")
            .threshold(1.0)
            .max_failed_pixels(200),
    );
}

#[test]
fn the_window_matches_its_snapshot() {
    let mut h = harness(args(500));
    settle(&mut h);
    // The frame time and FPS are measured: masked out.
    snapshot_with_times_masked(&mut h, "viewer", "FPS");
}

#[test]
fn the_copied_command_line_renders_the_same_pixels() {
    let mut h = harness(args(300));
    settle(&mut h);
    // Turn the camera and change a few settings, as a user would.
    h.key_press(egui::Key::ArrowLeft);
    h.key_press(egui::Key::ArrowUp);
    h.key_press(egui::Key::Minus);
    h.get_by_role_and_label(Role::Slider, "bisection")
        .set_value_accesskit(6.0);
    // The raster path, whose draw order the panel then offers.
    h.get_by_label("raster").click();
    settle(&mut h);
    h.get_by_label("index").click();
    settle(&mut h);
    h.get_by_label("Copy command line").click_accesskit();
    let mut copied = None;
    for _ in 0..5 {
        h.step();
        copied = copied.or_else(|| {
            h.output().platform_output.commands.iter().find_map(|c| match c {
                egui::OutputCommand::CopyText(t) => Some(t.clone()),
                _ => None,
            })
        });
    }
    let line = copied.expect("the button copies a command line");
    assert!(
        line.contains("--eye") && line.contains("--order index") && line.contains("--gpu-path raster"),
        "{line}"
    );
    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("view.png");
    let words: Vec<String> = line
        .split_whitespace()
        .map(|w| {
            if w == "view.png" {
                png.display().to_string()
            } else {
                w.to_string()
            }
        })
        .collect();
    let cli = Cli::try_parse_from(&words).unwrap_or_else(|e| panic!("{line}: {e}"));
    let Command::Render(render) = cli.command else {
        panic!("{line}: not a render command");
    };
    crate::render::run(&render, &cellmarch_field::NoProgress).expect("the command renders");
    let image = image::open(&png).unwrap().to_rgba8();
    let viewer = h.state().read_frame().expect("a frame");
    assert_eq!((image.width(), image.height()), (viewer.width, viewer.height));
    let command: Vec<[u8; 4]> = image.pixels().map(|p| p.0).collect();
    let differing = command.iter().zip(&viewer.color).filter(|(a, b)| a != b).count();
    assert_eq!(differing, 0, "{differing} pixels differ; {line}");
}

/// A file dropped on the window, as winit hands it to egui.
#[derive(Debug)]
struct Dropped(std::path::PathBuf);

impl egui::DroppedFile for Dropped {
    fn path(&self) -> &std::path::Path {
        &self.0
    }

    fn bytes(&self) -> Result<Vec<u8>, String> {
        std::fs::read(&self.0).map_err(|e| e.to_string())
    }
}

#[test]
fn a_dropped_field_file_becomes_the_scene() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("torus.cmf");
    let torus = cellmarch_field::fit_scene(cellmarch_field::Scene::Torus, 20, &cellmarch_field::NoProgress).unwrap();
    cellmarch_field::io::save_cmf(&torus, &path).unwrap();
    let mut h = harness(args(500));
    settle(&mut h);
    let sphere = colors(&h);
    h.input_mut()
        .dropped_files
        .push(std::sync::Arc::new(Dropped(path.clone())));
    settle(&mut h);
    assert_eq!(h.state().args.input.path.as_deref(), Some(path.as_path()));
    assert_eq!(h.state().args.input.scene, None);
    let scene = h.state().current_scene().expect("a scene");
    assert_eq!(scene.spline.grid().dims, [20, 20, 20]);
    assert!(h.state().error.is_none(), "{:?}", h.state().error);
    assert_ne!(colors(&h), sphere, "the torus is on screen");
}

/// A shared volume file (`../shared/data/volumes`), where the shared folder is beside the checkout.
fn shared_volume(name: &str) -> Option<std::path::PathBuf> {
    Some(cellmarch_testkit::shared_dir()?.join("data/volumes").join(name))
}

#[test]
fn dropped_nifti_nrrd_and_vdb_files_load_at_their_default_levels() {
    let mut h = harness(args(500));
    settle(&mut h);
    let mut last = colors(&h);
    // (file, its grid's dims, the level drawn without --iso)
    let files: [(&str, [u32; 3], Option<f64>); 3] = [
        ("BallBinary30x30x30.nrrd", [30, 30, 30], Some(128.5)),
        ("someones_anatomy.nii.gz", [57, 67, 56], None),
        ("sphere.vdb", [125, 125, 125], Some(0.0)),
    ];
    for (name, dims, level) in files {
        let Some(path) = shared_volume(name) else { return };
        h.input_mut()
            .dropped_files
            .push(std::sync::Arc::new(Dropped(path.clone())));
        settle(&mut h);
        assert!(h.state().error.is_none(), "{name}: {:?}", h.state().error);
        let scene = h.state().current_scene().expect("a scene");
        assert_eq!(scene.spline.grid().dims, dims, "{name}");
        assert!(scene.active.len() > 100, "{name}: {} active cells", scene.active.len());
        if let Some(level) = level {
            assert!((scene.level - level).abs() < 1e-9, "{name}: level {}", scene.level);
        }
        assert_eq!(scene.level, scene.default_level, "{name}: no isovalue was asked");
        // The isovalue slider starts at the level drawn.
        let slider = h.get_by_role_and_label(Role::Slider, "isovalue");
        let shown = egui_kittest::kittest::NodeT::accesskit_node(&slider)
            .numeric_value()
            .expect("a slider value");
        assert!(
            (shown - scene.level).abs() < 1e-6 * scene.level.abs().max(1.0),
            "{name}: slider {shown}"
        );
        let now = colors(&h);
        assert_ne!(now, last, "{name} is on screen");
        last = now;
    }
}

#[test]
fn a_refit_runs_in_the_background_and_keeps_the_last_field_on_screen() {
    let mut h = harness(args(500));
    settle(&mut h);
    let before = colors(&h);
    h.get_by_label("grid resolution").click();
    h.run_steps(2);
    h.get_by_label("256").click();
    h.run_steps(3);
    let v = h.state();
    assert_eq!(v.scene.wanted.input.res, 256);
    assert!(v.scene.loader.pending().is_some(), "the refit is in flight");
    assert_eq!(
        v.current_scene().expect("the old scene").spline.grid().dims,
        [32, 32, 32]
    );
    assert_eq!(v.args.input.res, 32, "the settings are those on screen");
    assert_eq!(colors(&h), before, "the last field stays on screen");
    let _ = h.get_by_role(Role::ProgressIndicator);
    settle(&mut h);
    assert_eq!(h.state().current_scene().unwrap().spline.grid().dims, [256, 256, 256]);
    assert_eq!(h.state().args.input.res, 256);
    // A device that refuses large fields on any adapter: bindings and buffers
    // of 128 MiB at most (as lavapipe's). `conventional` needs every cell of
    // 256^3 (27 f32 each) on it: it does not fit, and the panel says so.
    let small = small_device(128 << 20);
    // Conventional's cells go in four chunks of one binding each.
    let allowed = 4 * small.max_binding().min(small.max_buffer());
    assert!(256u64.pow(3) * 108 > allowed, "{allowed} bytes allowed");
    h.state_mut().render_with(small);
    settle(&mut h);
    assert!(
        h.state().renderer.renderer_state().is_some(),
        "proposed fits the small device"
    );
    h.get_by_label("conventional").click();
    settle(&mut h);
    let message = h
        .state()
        .renderer
        .does_not_fit
        .clone()
        .expect("the panel says it does not fit");
    assert!(
        message.contains("needs 1.8 GB") && message.contains("allows"),
        "{message}"
    );
    let _ = h.get_by_label_contains("does not fit this device");
    // ... and draws it on the CPU instead (the march of the whole domain).
    let v = h.state();
    assert_eq!(v.cpu_reason(), Some(super::renderer::CpuReason::Refused));
    assert!(message.contains("drawn on the CPU instead"), "{message}");
    assert_eq!(
        v.renderer.figures.source,
        Some(cellmarch_render::TimingSource::WallClock)
    );
    assert!(v.read_frame().expect("the CPU's frame").hit_count() > 1000);
    // Another method fits again, on the device.
    h.get_by_label("exact").click();
    settle(&mut h);
    assert!(!h.state().on_cpu() && h.state().renderer.renderer_state().is_some());
    assert!(h.state().renderer.does_not_fit.is_none());
}

/// A device on the adapter the command line picks, with storage bindings and
/// buffers of at most `bytes`, wrapped as a host's device.
fn small_device(bytes: u64) -> GpuContext {
    let choice = GpuContext::adapter_from_env().expect("an adapter");
    let adapter = &choice.adapter;
    let mut descriptor = GpuContext::device_descriptor(adapter);
    let limits = &mut descriptor.required_limits;
    limits.max_storage_buffer_binding_size = limits.max_storage_buffer_binding_size.min(bytes);
    limits.max_buffer_size = limits.max_buffer_size.min(bytes);
    let (device, queue) = block_on(adapter.request_device(&descriptor)).expect("a device with lowered limits");
    GpuContext::from_device(device, queue, adapter.get_info())
}

/// Polls `future` to its end on this thread (wgpu's native futures are ready at once).
fn block_on<F: std::future::Future>(future: F) -> F::Output {
    let mut future = std::pin::pin!(future);
    let mut cx = std::task::Context::from_waker(std::task::Waker::noop());
    loop {
        if let std::task::Poll::Ready(out) = future.as_mut().poll(&mut cx) {
            return out;
        }
        std::thread::yield_now();
    }
}

#[test]
fn the_ui_keeps_drawing_while_the_cpu_renders_conventional() {
    let mut a = args(500);
    a.input.res = 128;
    a.method = MethodArg::Conventional;
    a.renderer = RendererArg::Cpu;
    let mut h = harness(a);
    settle(&mut h);
    let first = h.state().read_frame().expect("the CPU's first frame");
    let window_before = h.render().expect("the window renders");
    // The worker reports the frame it takes and delivers it only when let through.
    let (started, release) = h.state().renderer.cpu_worker().hold();
    h.key_press(egui::Key::ArrowLeft);
    h.step();
    started
        .recv_timeout(Duration::from_secs(300))
        .expect("the worker takes the turned view");
    let passes = h.ctx.cumulative_pass_nr();
    for _ in 0..5 {
        h.step();
        assert!(h.state().renderer.is_drawing_on_cpu(), "the frame is still pending");
    }
    assert!(
        h.ctx.cumulative_pass_nr() >= passes + 5,
        "the UI drew its frames meanwhile"
    );
    assert_eq!(colors(&h), first.color, "the last frame stays on screen meanwhile");
    release.send(()).expect("the worker waits");
    settle(&mut h);
    let second = h.state().read_frame().expect("the turned frame");
    assert!(second.hit_count() > 1000, "the surface is in view");
    assert_ne!(second.color, first.color, "the turned view arrived");
    let shown = differing(&window_before, &h.render().expect("the window renders"));
    assert!(shown > 1000, "{shown} window pixels changed: the new frame is shown");
}

#[test]
fn the_save_buttons_write_the_frame_and_its_depth() {
    let dir = tempfile::tempdir().unwrap();
    let mut h = harness(args(500));
    h.state_mut().save_dir = dir.path().to_path_buf();
    settle(&mut h);
    for (button, name) in [
        ("Save screenshot (PNG)", "cellmarch-view.png"),
        ("Save depth (EXR)", "cellmarch-depth.exr"),
        ("Save screenshot (PNG)", "cellmarch-view-2.png"),
    ] {
        h.get_by_label(button).click_accesskit();
        h.run_steps(2);
        let status = h.state().status.clone().unwrap_or_default();
        assert!(status.contains(name), "{status}");
    }
    let frame = h.state().read_frame().unwrap();
    let png = image::open(dir.path().join("cellmarch-view.png")).unwrap().to_rgba8();
    assert!(
        png.pixels().map(|p| p.0).eq(frame.color.iter().copied()),
        "the PNG is the frame"
    );
    assert!(std::fs::metadata(dir.path().join("cellmarch-depth.exr")).unwrap().len() > 0);
}

fn pose(h: &Harness<'_, Viewer>) -> super::orbit::Pose {
    h.state().pose().expect("a camera")
}

#[test]
fn the_mouse_orbits_pans_zooms_and_focuses() {
    let mut h = harness(args(500));
    settle(&mut h);
    let centre = egui::pos2(560.0, 240.0);
    let start = pose(&h);
    let distance = |p: super::orbit::Pose| (p.eye - p.target).length();
    // Left drag: orbit, the distance kept, the target fixed.
    h.drag_at(centre);
    h.run_steps(1);
    for step in 1..=5 {
        h.hover_at(centre + egui::vec2(12.0 * step as f32, 0.0));
        h.run_steps(1);
    }
    // While it moves, a slow device renders a smaller preview.
    let full = h.state().args.size;
    let shrink = super::renderer::preview_shrink(h.state().renderer.full_frame_ms);
    assert_eq!(
        h.state().renderer.figures.size,
        (full.0.div_ceil(shrink), full.1.div_ceil(shrink))
    );
    h.drop_at(centre + egui::vec2(60.0, 0.0));
    settle(&mut h);
    assert_eq!(h.state().renderer.figures.size, full, "the full frame once it stops");
    let orbited = pose(&h);
    assert!(
        (orbited.eye - start.eye).length() > 0.1 * distance(start),
        "the eye moved"
    );
    assert!((distance(orbited) - distance(start)).abs() < 1e-9 * distance(start));
    assert_eq!(orbited.target, start.target);
    // The wheel: nearer, same direction.
    h.hover_at(centre);
    h.event(egui::Event::MouseWheel {
        unit: egui::MouseWheelUnit::Point,
        delta: egui::vec2(0.0, 120.0),
        modifiers: egui::Modifiers::NONE,
        phase: egui::TouchPhase::Move,
        source: egui::MouseWheelSource::Wheel,
    });
    settle(&mut h);
    let zoomed = pose(&h);
    assert!(distance(zoomed) < distance(orbited), "zoomed in");
    // Double-click on the surface: it becomes the target.
    for _ in 0..2 {
        h.event(egui::Event::PointerButton {
            pos: centre,
            button: egui::PointerButton::Primary,
            pressed: true,
            modifiers: egui::Modifiers::NONE,
        });
        h.event(egui::Event::PointerButton {
            pos: centre,
            button: egui::PointerButton::Primary,
            pressed: false,
            modifiers: egui::Modifiers::NONE,
        });
        h.run_steps(1);
    }
    settle(&mut h);
    let focused = pose(&h);
    assert_ne!(focused.target, zoomed.target, "the target moved to the surface");
    // The new target lies on the surface: the field is near zero there.
    let f = h
        .state()
        .current_scene()
        .unwrap()
        .spline
        .eval(focused.target)
        .expect("inside the domain");
    assert!(f.abs() < 0.05, "f = {f} at the focused point");
}

#[test]
fn the_first_view_takes_the_command_lines_camera_and_a_new_domain_its_own_framing() {
    let mut a = args(500);
    a.eye = Some([3.0, -2.0, 1.5]);
    a.fov = 50.0;
    let mut h = harness(a);
    settle(&mut h);
    assert_eq!(pose(&h).eye, glam::DVec3::new(3.0, -2.0, 1.5));
    assert_eq!(h.state().camera().unwrap().fov_degrees, 50.0);
    // Another resolution keeps the camera; another domain is framed anew.
    h.state_mut().scene.wanted.input.res = 40;
    settle(&mut h);
    assert_eq!(h.state().current_scene().unwrap().spline.grid().dims, [40, 40, 40]);
    assert_eq!(pose(&h).eye, glam::DVec3::new(3.0, -2.0, 1.5));
    h.state_mut().scene.wanted.input.bounds = Some([-2.0, -2.0, -2.0, 2.0, 2.0, 2.0]);
    settle(&mut h);
    let framed = h.state().camera().unwrap();
    let g = *h.state().current_scene().unwrap().spline.grid();
    assert_eq!(g.max(), glam::DVec3::splat(2.0));
    let expected = cellmarch_render::Camera::framing(g.min, g.max(), framed.width, framed.height);
    assert_eq!((framed.eye, framed.target), (expected.eye, expected.target));
}

#[test]
fn moving_the_isovalue_slider_reselects_without_refitting_and_changes_the_surface() {
    let mut a = args(500);
    a.input.scene = Some("sphere".into());
    let mut h = harness(a);
    settle(&mut h);
    let before = colors(&h);
    let base = std::sync::Arc::clone(&h.state().current_scene().unwrap().base);
    let cells = h.state().current_scene().unwrap().active.len();
    let renderers = h.state().renderer.renderers_made();
    h.get_by_role_and_label(Role::Slider, "isovalue")
        .set_value_accesskit(0.15);
    settle(&mut h);
    let v = h.state();
    assert_eq!(v.args.input.iso, vec![0.15]);
    assert_eq!(
        v.renderer.renderers_made(),
        renderers,
        "only the cells are uploaded again"
    );
    let scene = v.current_scene().unwrap();
    assert!(
        std::sync::Arc::ptr_eq(&base, &scene.base),
        "the field is not fitted again"
    );
    assert!(scene.active.len() < cells, "f = 0.15 is a smaller sphere");
    let after = colors(&h);
    let hits = |c: &[[u8; 4]]| c.iter().filter(|p| **p != c[0]).count();
    assert!(
        hits(&after) < hits(&before),
        "{} then {} pixels",
        hits(&before),
        hits(&after)
    );
    assert!(super::panel::command_line(v).contains("--iso 0.15"));
    // A second move reuses the index the first one made.
    let (cells, hit) = (scene.active.len(), hits(&after));
    h.get_by_role_and_label(Role::Slider, "isovalue")
        .set_value_accesskit(0.3);
    settle(&mut h);
    let scene = h.state().current_scene().unwrap();
    assert!(scene.active.len() < cells && hits(&colors(&h)) < hit);
    assert_eq!(h.state().renderer.renderers_made(), renderers);
}

#[test]
fn a_lost_device_is_replaced_and_the_scene_drawn_again() {
    let mut h = harness(args(500));
    settle(&mut h);
    let before = h.state().read_frame().expect("a frame");
    // A device of the test's own, lost while the viewer renders on it (losing
    // eframe's would also take the harness's painter).
    let doomed = cellmarch_render::GpuContext::from_env().expect("an adapter");
    let device = doomed.device.clone();
    h.state_mut().render_with(doomed);
    settle(&mut h);
    assert_eq!(colors(&h), before.color, "the test's device draws the same frame");
    let made = h.state().renderer.renderers_made();
    device.destroy();
    h.state_mut().dirty = true;
    settle(&mut h);
    let viewer = h.state();
    assert!(viewer.error.is_none(), "{:?}", viewer.error);
    let status = viewer.status.clone().unwrap_or_default();
    assert!(status.contains("device was lost"), "{status}");
    assert!(viewer.renderer.is_on_own_device());
    assert!(viewer.gpu().expect("a device").lost().is_none(), "a new device");
    assert_eq!(viewer.renderer.renderers_made(), made + 1, "one new renderer");
    assert_eq!(colors(&h), before.color, "the new device draws the same frame");
}
