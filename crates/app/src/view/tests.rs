//! UI tests of the viewer with egui_kittest on wgpu (lavapipe here): the panel
//! drives the renderer, the method shows in the picture, a bad file keeps the
//! scene, the window matches its snapshot, and the copied command line renders
//! the same pixels.

use std::time::Duration;

use clap::Parser;
use egui::accesskit::Role;
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;

use super::Viewer;
use crate::cli::{Cli, Command, MethodArg, RenderArgs};
use crate::command_line::default_render_args;

const WINDOW: egui::Vec2 = egui::vec2(760.0, 480.0);

fn args(steps: u32) -> RenderArgs {
    let mut a = default_render_args();
    a.input.scene = Some("holey-sphere".into());
    a.input.res = 32;
    a.steps = steps;
    a
}

fn harness(args: RenderArgs) -> Harness<'static, Viewer> {
    Harness::builder()
        .with_size(WINDOW)
        .wgpu_setup(super::wgpu_setup())
        .build_eframe(move |cc| Viewer::new(args, cc.wgpu_render_state.clone(), &cc.egui_ctx))
}

/// Steps until the scene job is done and the frame is drawn.
fn settle(h: &mut Harness<'_, Viewer>) {
    // A click lands in the next frame, and a new scene job starts in the one after.
    h.run_steps(2);
    for _ in 0..6000 {
        h.step();
        if h.state().is_idle() && !h.state().dirty && h.state().figures.source.is_some() {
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
    let mut h = harness(args(500));
    settle(&mut h);
    let (settings, _) = h.state().renderer_state().expect("a renderer");
    assert_eq!(settings.steps, 500);
    h.get_by_role_and_label(Role::Slider, "M (steps)")
        .set_value_accesskit(2000.0);
    h.get_by_role_and_label(Role::Slider, "bisection")
        .set_value_accesskit(4.0);
    h.get_by_label("outline the active cells").click();
    h.get_by_label("work (steps)").click();
    settle(&mut h);
    let (settings, buffers) = h.state().renderer_state().expect("a renderer");
    assert_eq!((settings.steps, settings.bisection), (2000, 4));
    assert_eq!(settings.shading.color_by, cellmarch_render::ColorBy::Work);
    assert!(buffers.iter().any(|b| b.name == "outline cells"), "{buffers:?}");
    h.get_by_label("exact").click();
    settle(&mut h);
    let (settings, _) = h.state().renderer_state().expect("a renderer");
    assert_eq!(settings.method, cellmarch_render::Method::Exact);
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
    assert_eq!(h.state().wanted.input.scene.as_deref(), Some("holey-sphere"));
    assert_eq!(colors(&h), before, "the picture stays");
}

#[test]
fn the_window_matches_its_snapshot() {
    let mut h = harness(args(500));
    settle(&mut h);
    // The frame time and FPS are measured: masked out.
    let time = h.get_by_label("frame time").rect();
    let fps = h.get_by_label("FPS").rect();
    h.mask(egui::Rect::from_min_max(
        time.min,
        egui::pos2(time.min.x + 300.0, fps.max.y),
    ));
    h.snapshot_options(
        "viewer",
        &egui_kittest::SnapshotOptions::new()
            .output_path("tests/snapshots")
            .threshold(1.0)
            .max_failed_pixels(200),
    );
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
    assert!(line.contains("--eye") && line.contains("--order index"), "{line}");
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
