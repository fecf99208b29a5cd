//! The `cellmarch` binary as a user runs it.

use std::process::{Command, Output};

use cellmarch_testkit::read_npy_f64;

fn cellmarch(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_cellmarch"))
        .args(args)
        .output()
        .expect("the binary runs")
}

fn ok(args: &[&str]) -> String {
    let out = cellmarch(args);
    assert!(
        out.status.success(),
        "{args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

fn fails(args: &[&str]) -> String {
    let out = cellmarch(args);
    assert!(!out.status.success(), "{args:?} should fail");
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    err
}

/// The quadratic basis, written again from the formula, independently of the library.
fn b(t: f64) -> f64 {
    match t {
        t if (-1.0..0.0).contains(&t) => (t + 1.0).powi(2) / 2.0,
        t if (0.0..1.0).contains(&t) => -t * t + t + 0.5,
        t if (1.0..2.0).contains(&t) => (t - 2.0).powi(2) / 2.0,
        _ => 0.0,
    }
}

#[test]
fn exported_coefficients_reproduce_the_volume_at_every_cell_centre() {
    let Some(shared) = cellmarch_testkit::shared_dir() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let volume = shared.join("contract/ellipsoid.npy");
    let c_path = dir.path().join("C.npy");
    let a_path = dir.path().join("A.npy");
    ok(&[
        "export",
        volume.to_str().unwrap(),
        "--bounds",
        "-1,-0.8,-0.6,1,0.8,0.6",
        "--coefficients",
        c_path.to_str().unwrap(),
        "--active-cells",
        a_path.to_str().unwrap(),
    ]);
    let (vshape, v) = read_npy_f64(&volume);
    let (cshape, c) = read_npy_f64(&c_path);
    assert_eq!(cshape, vshape.iter().map(|n| n + 2).collect::<Vec<_>>());
    let [nx, ny, nz] = [vshape[0] as i64, vshape[1] as i64, vshape[2] as i64];
    let [_, ey, ez] = [cshape[0] as i64, cshape[1] as i64, cshape[2] as i64];
    let mut worst: f64 = 0.0;
    for i in 0..nx {
        for j in 0..ny {
            for k in 0..nz {
                // t = index + 1/2 at the cell centre; C[a,b,c] = c_{a-1,b-1,c-1}.
                let (tx, ty, tz) = (i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5);
                let mut f = 0.0;
                for a in i..i + 3 {
                    for bb in j..j + 3 {
                        for cc in k..k + 3 {
                            let w = b(tx - (a - 1) as f64) * b(ty - (bb - 1) as f64) * b(tz - (cc - 1) as f64);
                            f += w * c[((a * ey + bb) * ez + cc) as usize];
                        }
                    }
                }
                worst = worst.max((f - v[((i * ny + j) * nz + k) as usize]).abs());
            }
        }
    }
    assert!(worst < 2e-6, "largest difference {worst}");
    let (ashape, _) = read_npy_f64(&a_path);
    assert_eq!(ashape[1], 3);
    assert!(
        ashape[0] >= 1244,
        "fewer active cells than the contract's must-be-active list"
    );
}

#[test]
fn fit_then_info_on_the_saved_field() {
    let dir = tempfile::tempdir().unwrap();
    let field = dir.path().join("torus.cmf");
    ok(&["fit", "--scene", "torus", "--res", "24", "-o", field.to_str().unwrap()]);
    let from_file: serde_json::Value = serde_json::from_str(&ok(&["info", field.to_str().unwrap(), "--json"])).unwrap();
    let direct: serde_json::Value =
        serde_json::from_str(&ok(&["info", "--scene", "torus", "--res", "24", "--json"])).unwrap();
    assert_eq!(from_file["dims"], serde_json::json!([24, 24, 24]));
    for search in ["exact", "sampled"] {
        assert_eq!(from_file[search]["active_cells"], direct[search]["active_cells"]);
        assert!(from_file[search]["active_cells"].as_u64().unwrap() > 0);
    }
    let e = from_file["exact"]["active_cells"].as_u64().unwrap();
    let s = from_file["sampled"]["active_cells"].as_u64().unwrap();
    assert!(s <= e);
    assert_eq!(from_file["exact"]["total_bytes"].as_u64().unwrap(), e * (8 + 108));
}

#[test]
fn bad_input_gives_one_clear_message() {
    let dir = tempfile::tempdir().unwrap();
    let junk = dir.path().join("junk.npy");
    std::fs::write(&junk, b"definitely not numpy").unwrap();
    let junk = junk.to_str().unwrap();
    assert!(fails(&["info", junk]).contains("junk.npy: not a .npy file"));
    let missing = fails(&["info", "/no/such/file.cmf"]);
    assert!(missing.contains("/no/such/file.cmf"), "{missing}");
    assert_eq!(missing.matches("No such file").count(), 1, "said once: {missing}");
    assert!(
        fails(&["info", "--scene", "holey-spere"]).contains("holey-sphere"),
        "suggests the closest name"
    );
    assert!(fails(&["info", "--scene", "sphere", "--res", "0"]).contains("--res"));
    assert!(fails(&["info", junk, "--bounds", "1,2,3"]).contains("six"));
    assert!(
        fails(&["info", "thing.stl"])
            .contains("expected a volume (.npy, .nii, .nii.gz, .nrrd, .nhdr, .vdb), a .cmf field")
    );
    assert!(fails(&["export", "--scene", "sphere", "--res", "8"]).contains("--coefficients"));
    assert!(fails(&["info"]).contains("no INPUT given"));
    let png = dir.path().join("x.png");
    let png = png.to_str().unwrap();
    let color = fails(&["render", "--scene", "sphere", "--color", "1,2,0", "-o", png]);
    assert!(color.contains("--color") && color.contains("from 0 to 1"), "{color}");
    let cpu_work = fails(&[
        "render",
        "--scene",
        "sphere",
        "--res",
        "8",
        "--cpu",
        "--color-by",
        "work",
        "-o",
        png,
    ]);
    assert!(cpu_work.contains("GPU only"), "{cpu_work}");
    let out = dir.path().join("missing-dir/C.npy");
    let err = fails(&[
        "export",
        "--scene",
        "sphere",
        "--res",
        "8",
        "--coefficients",
        out.to_str().unwrap(),
    ]);
    assert!(err.contains("missing-dir/C.npy"), "{err}");
    assert!(err.contains("the folder") && err.contains("does not exist"), "{err}");
    assert!(!err.contains(".cellmarch-"), "no temporary file's name: {err}");
}

#[test]
fn failed_export_leaves_the_old_file_untouched() {
    let dir = tempfile::tempdir().unwrap();
    let target = dir.path().join("A.npy");
    std::fs::write(&target, b"previous").unwrap();
    let junk = dir.path().join("bad.cmf");
    std::fs::write(&junk, b"CMFIELD\0garbage").unwrap();
    let err = fails(&[
        "export",
        junk.to_str().unwrap(),
        "--active-cells",
        target.to_str().unwrap(),
    ]);
    assert!(err.contains("bad.cmf"), "{err}");
    assert_eq!(std::fs::read(&target).unwrap(), b"previous");
}

/// `gpu` where the GPU tests must run on a GPU ([`cellmarch_testkit::gpu_required`]),
/// else `auto`.
fn renderer_under_test() -> &'static str {
    if cellmarch_testkit::gpu_required() {
        "gpu"
    } else {
        "auto"
    }
}

/// Fails where the GPU was required and the statistics say another renderer ran.
fn assert_ran_where_required(stats: &serde_json::Value) {
    if cellmarch_testkit::gpu_required() {
        assert_eq!(stats["renderer"], "gpu", "CELLMARCH_REQUIRE_GPU is set: {stats}");
    }
}

fn cellmarch_env(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_cellmarch"));
    c.args(args);
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().expect("the binary runs")
}

#[test]
fn render_writes_every_output() {
    let dir = tempfile::tempdir().unwrap();
    let p = |n: &str| dir.path().join(n).to_str().unwrap().to_string();
    let (png, depth, normals, stats) = (p("a.png"), p("d.exr"), p("n.exr"), p("s.json"));
    let args = [
        "render",
        "--scene",
        "sphere",
        "--res",
        "16",
        "--size",
        "40x30",
        "--steps",
        "200",
        "-o",
        &png,
        "--depth",
        &depth,
        "--normals",
        &normals,
        "--stats",
        &stats,
        "--frames",
        "2",
        "--renderer",
        renderer_under_test(),
        // The compact layout's bytes, checked below, are the raster path's.
        "--gpu-path",
        "raster",
    ];
    let out = cellmarch_env(&args, &[]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for f in [&png, &depth, &normals] {
        assert!(std::fs::metadata(f).unwrap().len() > 0, "{f} written");
    }
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    assert_eq!(s["method"], "proposed");
    assert_eq!(s["layout"], "compact");
    assert_eq!(s["steps"], 200);
    assert_eq!(s["dims"], serde_json::json!([16, 16, 16]));
    assert_eq!(s["frames"], 2);
    assert!(s["hit_pixels"].as_u64().unwrap() > 60);
    assert!(s["frame_ms_median"].as_f64().unwrap() > 0.0);
    assert!(s["adapter"].as_str().unwrap().len() > 3);
    assert!(["gpu-timestamps", "wall-clock"].contains(&s["timing"].as_str().unwrap()));
    let active = s["active_cells"].as_u64().unwrap();
    assert_ran_where_required(&s);
    if s["renderer"] == "gpu" {
        let device_bytes = s["device_bytes"].as_u64().unwrap();
        assert_eq!(
            device_bytes,
            // Uniforms (464 bytes, with the clip's 12 half-spaces), coefficients,
            // packed indices, the cube's 36 indices.
            464 + 108 * active + 4 * (3 * active).div_ceil(4) + 144
        );
        // The cells' bytes are what `--help` says per cell, up to the last word's padding.
        let help = cellmarch_cli::COMPACT_CELL_BYTES as u64 * active;
        assert!(
            (device_bytes - 464 - 144).abs_diff(help) < 4,
            "{device_bytes} bytes for {active} cells"
        );
    }
}

#[test]
fn a_missing_adapter_falls_back_to_the_cpu_with_one_note() {
    let dir = tempfile::tempdir().unwrap();
    let (fallback, cpu) = (dir.path().join("fallback.png"), dir.path().join("cpu.png"));
    let args = |png: &std::path::Path, extra: &'static [&'static str]| {
        let mut v = vec!["render", "--scene", "torus", "--res", "12", "--size", "24x24", "-o"];
        v.push(png.to_str().unwrap());
        v.extend_from_slice(extra);
        v.into_iter().map(String::from).collect::<Vec<_>>()
    };
    let run = |a: Vec<String>, env: &[(&str, &str)]| {
        let refs: Vec<&str> = a.iter().map(String::as_str).collect();
        cellmarch_env(&refs, env)
    };
    let out = run(
        args(&fallback, &[]),
        &[("WGPU_ADAPTER_NAME", "no-such-adapter-anywhere")],
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert_eq!(err.matches("note: renderer cpu: ").count(), 1, "{err}");
    assert!(err.contains("WGPU_ADAPTER_NAME"), "{err}");
    assert!(String::from_utf8_lossy(&out.stdout).contains("CPU"));
    assert!(run(args(&cpu, &["--cpu"]), &[]).status.success());
    assert_eq!(
        std::fs::read(&fallback).unwrap(),
        std::fs::read(&cpu).unwrap(),
        "the fallback is the CPU renderer"
    );
}

#[test]
fn bad_render_flags_give_one_clear_message() {
    let base = [
        "render",
        "--scene",
        "sphere",
        "--res",
        "8",
        "--size",
        "8x8",
        "--stats",
        "/tmp/cellmarch-never.json",
    ];
    let with = |extra: &[&str]| {
        let mut v: Vec<&str> = base.to_vec();
        v.extend_from_slice(extra);
        fails(&v)
    };
    assert!(with(&["--eye", "1,1,1", "--target", "1,1,1"]).contains("--target"));
    assert!(with(&["--eye", "0,3,0", "--target", "0,0,0"]).contains("--up"));
    assert!(with(&["--fov", "0"]).contains("--fov"));
    assert!(with(&["--steps", "0"]).contains("--steps"));
    assert!(with(&["--size", "0x8"]).contains("--size"));
    assert!(with(&["--method", "magic"]).contains("conventional"));
    assert!(with(&["--eye", "1,2"]).contains("three"));
    assert!(!std::path::Path::new("/tmp/cellmarch-never.json").exists());
    assert!(fails(&["render", "--scene", "sphere"]).contains("-o IMAGE.png"));
    // Negative numbers, the closest name, and options that exclude each other.
    assert!(with(&["--steps", "-5"]).contains("invalid value '-5' for '--steps"));
    let size = fails(&["render", "--scene", "sphere", "--size", "-3x8", "-o", "never.png"]);
    assert!(size.contains("invalid value '-3x8' for '--size"), "{size}");
    let res = fails(&["info", "--scene", "sphere", "--res", "-1"]);
    assert!(res.contains("invalid value '-1' for '--res"), "{res}");
    assert!(with(&["--fov", "-10"]).contains("--fov"));
    assert!(with(&["--up", "0,0,0"]).contains("--up"));
    assert!(with(&["--target", "1,nope,1"]).contains("'nope' is not a number"));
    let similar = with(&["--method", "exac"]);
    assert!(similar.contains("a similar value exists: 'exact'"), "{similar}");
    let both = fails(&["render", "field.cmf", "--scene", "sphere", "-o", "x.png"]);
    assert!(both.contains("cannot be used with"), "{both}");
    assert!(!std::path::Path::new("/tmp/cellmarch-never.json").exists());
}

#[test]
fn a_grid_over_the_host_memory_is_refused_up_front_with_the_estimate() {
    let err = fails(&["info", "--scene", "sphere", "--res", "1000000"]);
    assert!(err.contains("available memory") && err.contains("TB"), "{err}");
    assert_eq!(err.lines().count(), 1, "one message: {err}");
    let err = fails(&[
        "render",
        "--scene",
        "sphere",
        "--res",
        "8",
        "--cpu",
        "--size",
        "1000000x1000000",
        "-o",
        "never.png",
    ]);
    assert!(
        err.contains("--size 1000000x1000000") && err.contains("GB are available"),
        "{err}"
    );
    assert!(!std::path::Path::new("never.png").exists());
}

#[test]
fn a_small_file_declaring_a_huge_grid_is_refused_by_the_cpu_traversal_in_one_message() {
    use cellmarch_field::{CoefficientBricks, Grid, Spline};
    // One brick of a sphere in the corner of 2^20 cells per axis: a file of a
    // few KB whose sparse traversal's brick table (a u32 per 8^3 cells) is 8 PiB.
    let dims = [1u32 << 20; 3];
    let grid = Grid::new(dims, glam::DVec3::ZERO, glam::DVec3::splat(f64::from(dims[0]))).unwrap();
    let mut store = CoefficientBricks::new(dims.map(|n| n + 2));
    let sphere: Vec<f32> = (0..512)
        .map(|m| (glam::Vec3::new((m / 64) as f32, (m / 8 % 8) as f32, (m % 8) as f32) - 4.0).length() - 2.5)
        .collect();
    store.insert_brick([0; 3], &sphere);
    let dir = tempfile::tempdir().unwrap();
    let (field, png) = (dir.path().join("huge.cmf"), dir.path().join("never.png"));
    cellmarch_field::io::save_cmf(&Spline::new(grid, store).unwrap(), &field).unwrap();
    let err = fails(&[
        "render",
        field.to_str().unwrap(),
        "--renderer",
        "cpu",
        "-o",
        png.to_str().unwrap(),
    ]);
    let errors: Vec<&str> = err.lines().filter(|l| l.starts_with("error")).collect();
    assert_eq!(errors.len(), 1, "one clear message: {err}");
    assert!(errors[0].contains("1048576x1048576x1048576 grid"), "{err}");
    assert!(
        errors[0].contains("9007.2 TB of host memory"),
        "the 2^51 bricks' u32 each: {err}"
    );
    assert!(errors[0].contains("are available"), "{err}");
    assert!(!png.exists());
}

#[test]
fn outputs_go_to_writable_places_and_replace_old_files_whole() {
    let dir = tempfile::tempdir().unwrap();
    let render = |out: &str| {
        cellmarch_env(
            &[
                "render", "--scene", "sphere", "--res", "8", "--size", "16x16", "--cpu", "-o", out,
            ],
            &[],
        )
    };
    // A folder that exists but takes no files.
    let out = render("/proc/cellmarch.png");
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("/proc/cellmarch.png") && err.contains("cannot create a file"),
        "{err}"
    );
    // An existing file is replaced by the whole new image, and nothing else is left.
    let png = dir.path().join("old.png");
    std::fs::write(&png, b"an older, longer file that is not a PNG at all").unwrap();
    let out = render(png.to_str().unwrap());
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let image = image::open(&png).expect("a whole PNG");
    assert_eq!((image.width(), image.height()), (16, 16));
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, ["old.png"], "no temporary file left");
}

#[test]
fn scans_fit_from_the_command_line_with_either_method() {
    let dir = tempfile::tempdir().unwrap();
    let obj = dir.path().join("tetra.obj");
    // A tetrahedron, counter-clockwise seen from outside.
    std::fs::write(
        &obj,
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n",
    )
    .unwrap();
    let cmf = dir.path().join("t.cmf");
    let (o, c) = (obj.to_str().unwrap(), cmf.to_str().unwrap());
    let out = ok(&["fit", o, "--res", "24", "-o", c]);
    assert!(out.contains("fit: distance") && out.contains("median"), "{out}");
    let out = ok(&["fit", o, "--res", "24", "--fit", "points", "--threads", "1", "-o", c]);
    assert!(out.contains("fit: points") && out.contains("converged"), "{out}");
    let info = ok(&["info", c, "--json"]);
    let json: serde_json::Value = serde_json::from_str(&info).unwrap();
    assert!(json["exact"]["active_cells"].as_u64().unwrap() > 0, "{info}");
    // Every command that takes an INPUT takes a scan.
    let info = ok(&["info", o, "--res", "16", "--json"]);
    assert!(info.contains("active_cells"), "{info}");
}

#[test]
fn bad_scans_give_one_clear_message() {
    let dir = tempfile::tempdir().unwrap();
    let cloud = dir.path().join("cloud.ply");
    std::fs::write(
        &cloud,
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n",
    )
    .unwrap();
    let c = cloud.to_str().unwrap();
    let out = dir.path().join("x.cmf");
    let o = out.to_str().unwrap();
    let err = fails(&["fit", c, "-o", o]);
    assert!(err.contains("cloud.ply") && err.contains("normals"), "{err}");
    let err = fails(&["fit", c, "--fit", "distance", "-o", o]);
    assert!(err.contains("triangles"), "{err}");
    let broken = dir.path().join("broken.obj");
    std::fs::write(&broken, "v 0 0 0\nf 1 2 7\n").unwrap();
    let err = fails(&["fit", broken.to_str().unwrap(), "-o", o]);
    assert!(err.contains("broken.obj"), "{err}");
    let err = fails(&["fit", c, "--point-weight", "0", "-o", o]);
    assert!(err.contains("--point-weight"), "{err}");
    assert!(!out.exists(), "no output is left behind");
}

#[test]
fn exact_renders_on_gpu_and_cpu_alike_and_checks_its_tolerance() {
    let dir = tempfile::tempdir().unwrap();
    let p = |n: &str| dir.path().join(n).to_str().unwrap().to_string();
    let mut hits = Vec::new();
    // Fragments are counted on the raster path.
    for (name, extra) in [
        ("g.json", ["--renderer", renderer_under_test(), "--gpu-path", "raster"]),
        ("c.json", ["--renderer", "cpu", "--gpu-path", "raster"]),
    ] {
        let stats = p(name);
        let mut args = vec![
            "render", "--scene", "torus", "--res", "16", "--size", "40x30", "--method", "exact", "-o",
        ];
        let png = p("e.png");
        args.push(&png);
        args.extend(["--stats", &stats]);
        args.extend(extra);
        let out = cellmarch_env(&args, &[]);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
        assert_eq!(s["method"], "exact");
        let per_pixel = &s["fragments_per_hit_pixel"];
        if name == "g.json" {
            assert_ran_where_required(&s);
        }
        if s["renderer"] == "gpu" {
            assert!(per_pixel.as_f64().unwrap() >= 1.0, "{s}");
        } else {
            assert!(per_pixel.is_null(), "{s}");
        }
        hits.push(s["hit_pixels"].as_u64().unwrap());
    }
    assert!(hits[0] > 50 && hits[0] == hits[1], "{hits:?}");
    let err = fails(&[
        "render",
        "--scene",
        "torus",
        "--method",
        "exact",
        "--tolerance",
        "0",
        "-o",
        &p("x.png"),
    ]);
    assert!(err.contains("--tolerance"), "{err}");
}

#[test]
fn a_reader_that_closes_the_pipe_ends_the_command_quietly() {
    use std::process::Stdio;
    let mut child = Command::new(env!("CARGO_BIN_EXE_cellmarch"))
        .args(["info", "--scene", "sphere", "--res", "8"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary runs");
    // `| head -0`: the reader goes away before anything is written.
    drop(child.stdout.take());
    let out = child.wait_with_output().expect("it ends");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert!(out.status.success(), "status {:?}: {err}", out.status);
}

/// Writes `data` (C order, shape `dims`) as a little-endian f32 `.npy` file.
fn write_npy_f32(path: &std::path::Path, dims: [usize; 3], data: &[f32]) {
    let mut header = format!(
        "{{'descr': '<f4', 'fortran_order': False, 'shape': ({}, {}, {}), }}",
        dims[0], dims[1], dims[2]
    );
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
    bytes.extend_from_slice(&(header.len() as u16).to_le_bytes());
    bytes.extend_from_slice(header.as_bytes());
    data.iter().for_each(|v| bytes.extend_from_slice(&v.to_le_bytes()));
    std::fs::write(path, bytes).unwrap();
}

#[test]
fn a_render_at_an_isovalue_is_the_render_of_the_shifted_volume_and_outside_the_values_is_empty() {
    let dir = tempfile::tempdir().unwrap();
    let n = 24;
    let field = |shift: f32| -> Vec<f32> {
        let mut v = Vec::new();
        for i in 0..n {
            for j in 0..n {
                for k in 0..n {
                    let d = [i, j, k].map(|a| a as f32 + 0.5 - n as f32 / 2.0);
                    v.push(11.0 - (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() - shift);
                }
            }
        }
        v
    };
    let (volume, shifted) = (dir.path().join("v.npy"), dir.path().join("shifted.npy"));
    write_npy_f32(&volume, [n; 3], &field(0.0));
    write_npy_f32(&shifted, [n; 3], &field(2.5));
    let png = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    let render = |input: &std::path::Path, iso: &str, out: &str| {
        ok(&[
            "render",
            input.to_str().unwrap(),
            "--iso",
            iso,
            "--size",
            "64x64",
            "-o",
            out,
        ])
    };
    render(&volume, "2.5", &png("at-iso.png"));
    render(&shifted, "0", &png("shifted.png"));
    let a = image::open(png("at-iso.png")).unwrap().to_rgba8();
    let b = image::open(png("shifted.png")).unwrap().to_rgba8();
    let off = a
        .pixels()
        .zip(b.pixels())
        .filter(|(p, q)| p.0.iter().zip(q.0).any(|(x, y)| x.abs_diff(y) > 2))
        .count();
    assert!(off * 100 <= 64 * 64, "{off} pixels differ");
    let background = a.get_pixel(0, 0).0;
    assert!(
        a.pixels().filter(|p| p.0 != background).count() > 300,
        "a sphere is drawn"
    );
    // Above every value: an empty image, not an error.
    let said = render(&volume, "1e6", &png("empty.png"));
    assert!(said.contains(" 0 of 4096 pixels hit"), "{said}");
}

#[test]
fn info_reports_each_isovalue_asked_as_the_search_of_the_shifted_field_finds_it() {
    fn info<'a>(more: &[&'a str]) -> Vec<&'a str> {
        let mut args = vec!["info", "--scene", "gyroid", "--res", "16"];
        args.extend_from_slice(more);
        args
    }
    let json = |more: &[&str]| -> serde_json::Value { serde_json::from_str(&ok(&info(more))).unwrap() };
    let report = json(&["--isovalues", "0,-0.05,100", "--json"]);
    let levels = &report["levels"];
    assert!(levels["indexed_bricks"].as_u64().unwrap() > 0, "{levels}");
    let cells = |n: usize| levels["levels"][n]["active_cells"].as_u64().unwrap();
    assert_eq!(levels["levels"][0]["isovalue"], 0.0);
    assert_eq!(cells(0), report["exact"]["active_cells"].as_u64().unwrap());
    let shifted = json(&["--iso", "-0.05", "--json"])["exact"]["active_cells"]
        .as_u64()
        .unwrap();
    assert!(cells(1).abs_diff(shifted) <= 2, "{} vs {shifted}", cells(1));
    assert_ne!(cells(1), cells(0));
    assert_eq!(cells(2), 0, "above every value nothing is active");
    let text = ok(&info(&["--isovalues", "-0.05"]));
    assert!(text.contains("isovalue index") && text.contains("f = -0.05"), "{text}");
    let err = fails(&info(&["--isovalues", "0.1", "--iso", "0.2"]));
    assert!(err.contains("--iso and --isovalues"), "{err}");
    let err = fails(&info(&["--isovalues", "0.1,nan"]));
    assert!(err.contains("--isovalues"), "{err}");
}

/// The pixels of a rendered PNG that are not the default background.
fn hit_mask(path: &std::path::Path) -> Vec<bool> {
    let image = image::open(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .to_rgb8();
    let background = image.get_pixel(0, 0).0;
    image.pixels().map(|p| p.0 != background).collect()
}

/// The renderer a run's note line names (`note: renderer gpu: ...`), checked to be the only such line.
fn renderer_line(stderr: &str) -> (String, String) {
    let lines: Vec<&str> = stderr.lines().filter(|l| l.starts_with("note: renderer ")).collect();
    assert_eq!(lines.len(), 1, "one note line says which renderer ran: {stderr}");
    let rest = lines[0].trim_start_matches("note: renderer ");
    let (which, why) = rest.split_once(": ").expect("renderer: reason");
    (which.to_string(), why.to_string())
}

#[test]
fn every_adapter_setup_gives_the_cpus_picture_and_says_which_renderer_ran() {
    let dir = tempfile::tempdir().unwrap();
    let render = |name: &str, env: &[(&str, &str)], renderer: &str| {
        let png = dir.path().join(format!("{name}.png"));
        let stats = dir.path().join(format!("{name}.json"));
        let (png_s, stats_s) = (png.to_str().unwrap(), stats.to_str().unwrap());
        let args = [
            "render",
            "--scene",
            "torus",
            "--res",
            "16",
            "--size",
            "48x40",
            "--method",
            "exact",
            "--renderer",
            renderer,
            "-o",
            png_s,
            "--stats",
            stats_s,
        ];
        let out = cellmarch_env(&args, env);
        (out, png, stats)
    };
    let (out, cpu_png, _) = render("cpu", &[], "cpu");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let cpu = hit_mask(&cpu_png);
    assert!(cpu.iter().filter(|&&h| h).count() > 100);
    let same_hits = |png: &std::path::Path, what: &str| {
        let differ = hit_mask(png).iter().zip(&cpu).filter(|(a, b)| a != b).count();
        assert!(differ <= 4, "{what}: {differ} pixels hit on one side only");
    };
    let cases: [(&str, &[(&str, &str)]); 4] = [
        ("gl", &[("WGPU_BACKEND", "gl")]),
        ("vulkan", &[("WGPU_BACKEND", "vulkan")]),
        ("no-such-adapter", &[("WGPU_ADAPTER_NAME", "no-such-adapter-anywhere")]),
        ("no-vulkan-driver", &[("VK_ICD_FILENAMES", "/nonexistent/icd.json")]),
    ];
    for (name, env) in cases {
        let (out, png, stats) = render(name, env, "auto");
        let err = String::from_utf8_lossy(&out.stderr).to_string();
        assert!(out.status.success(), "{name}: {err}");
        let (which, why) = renderer_line(&err);
        let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
        assert_eq!(s["renderer"], which.as_str(), "{name}: {err}");
        assert_eq!(s["renderer_reason"], why.as_str(), "{name}");
        if name == "no-such-adapter" {
            assert_eq!(which, "cpu", "{name}: {err}");
        }
        // (Under no-such-adapter the adapters are only listed, none is examined.)
        if name != "no-such-adapter" && err.contains("llvmpipe") && err.contains("(Gl)") {
            // Mesa's GL adapter (scripts/test.sh installs its EGL) is found, and passed over.
            assert!(err.contains("(Gl) skipped: R32Float is not renderable"), "{err}");
        }
        if which == "gpu" {
            assert!(
                !s["adapter"].as_str().unwrap().contains("llvmpipe"),
                "auto took a software adapter: {s}"
            );
        }
        same_hits(&png, name);
    }
    // The GPU, asked for: lavapipe draws the CPU's hit pixels; the GL adapter,
    // which renders no R32Float, is refused naming what it lacks.
    let (out, png, stats) = render("vulkan-gpu", &[("WGPU_BACKEND", "vulkan")], "gpu");
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    if out.status.success() {
        let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
        assert_eq!(s["renderer"], "gpu", "{s}");
        assert_eq!(renderer_line(&err).0, "gpu");
        same_hits(&png, "vulkan, --renderer gpu");
    } else {
        assert!(
            !cellmarch_testkit::gpu_required(),
            "CELLMARCH_REQUIRE_GPU is set: {err}"
        );
        assert!(err.contains("--renderer gpu") && !err.contains("panicked"), "{err}");
    }
    let (out, png, _) = render("gl-gpu", &[("WGPU_BACKEND", "gl")], "gpu");
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(!png.exists() || out.status.success(), "no half-written output: {err}");
    if !out.status.success() {
        let errors: Vec<&str> = err.lines().filter(|l| l.starts_with("error")).collect();
        assert_eq!(errors.len(), 1, "one clear message: {err}");
        assert!(errors[0].starts_with("error: --renderer gpu: "), "{err}");
        assert!(
            err.contains("R32Float is not renderable") || err.contains("no adapter for WGPU_BACKEND=gl"),
            "{err}"
        );
    }
}

#[test]
fn conventional_on_the_cpu_past_the_host_memory_is_refused_naming_res_and_the_bytes() {
    let err = fails(&[
        "render",
        "--scene",
        "sphere",
        "--res",
        "4096",
        "--method",
        "conventional",
        "--renderer",
        "cpu",
        "--stats",
        "/tmp/cellmarch-never-conventional.json",
    ]);
    assert!(err.contains("--res 4096"), "{err}");
    assert!(err.contains("7.4 TB"), "the 4096^3 cells' 27 f32 each: {err}");
    assert_eq!(err.lines().count(), 1, "one message, before the fit: {err}");
}

#[test]
fn info_reports_each_volume_files_own_metadata() {
    let Some(shared) = cellmarch_testkit::shared_dir() else {
        return;
    };
    let volumes = shared.join("data/volumes");
    let info = |name: &str| -> serde_json::Value {
        let path = volumes.join(name);
        serde_json::from_str(&ok(&["info", path.to_str().unwrap(), "--json"])).unwrap()
    };
    let head = info("someones_anatomy.nii.gz");
    let s = &head["source"];
    assert_eq!(s["format"], "NIfTI-1");
    assert_eq!(s["datatype"], "uint8");
    assert_eq!(s["dims"], serde_json::json!([57, 67, 56]));
    assert_eq!(s["voxel_size"], serde_json::json!([2.75, 2.75, 2.75]));
    assert_eq!(s["origin"], serde_json::json!([-78.0, -91.0, -91.0]));
    assert_eq!(s["level_from"], "Otsu's threshold of the samples");
    assert_eq!(head["bounds_min"], serde_json::json!([-79.375, -92.375, -92.375]));
    let ball = info("BallBinary30x30x30.nrrd");
    assert_eq!(ball["source"]["format"], "NRRD");
    assert_eq!(ball["source"]["datatype"], "short");
    assert_eq!(ball["source"]["value_range"], serde_json::json!([0.0, 257.0]));
    assert_eq!(ball["source"]["level"], 128.5);
    let sphere = info("sphere.vdb");
    let s = &sphere["source"];
    assert_eq!(s["format"], "OpenVDB");
    assert_eq!(s["kind"], "signed distance");
    assert_eq!(s["level"], 0.0);
    assert_eq!(s["grids"][0]["name"], "ls_sphere");
    assert_eq!(s["grids"][0]["class"], "level set");
    assert_eq!(s["grids"][0]["active_voxels"], 270_638);
    assert!(sphere["exact"]["active_cells"].as_u64().unwrap() > 50_000);
}

#[test]
fn bad_volume_files_give_one_message_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, bytes: &[u8]| {
        let path = dir.path().join(name);
        std::fs::write(&path, bytes).unwrap();
        path.to_str().unwrap().to_string()
    };
    let cases = [
        (write("cut.nii", &[0u8; 100]), "truncated"),
        (write("junk.nii.gz", b"\x1f\x8b\x08junk"), "gzip"),
        (write("junk.vdb", b"not an openvdb file at all"), "OpenVDB"),
        (write("junk.nrrd", b"NRRD0004\ntype: short\n"), "junk.nrrd"),
    ];
    for (path, word) in &cases {
        let err = fails(&["info", path]);
        assert!(err.contains(path.as_str()) && err.contains(word), "{path}: {err}");
        assert_eq!(err.lines().filter(|l| l.starts_with("error")).count(), 1, "{err}");
    }
    let Some(shared) = cellmarch_testkit::shared_dir() else {
        return;
    };
    let sphere = shared.join("data/volumes/sphere.vdb");
    let err = fails(&["info", sphere.to_str().unwrap(), "--grid", "density"]);
    assert!(err.contains("--grid density") && err.contains("ls_sphere"), "{err}");
    let head = shared.join("data/volumes/someones_anatomy.nii.gz");
    assert!(fails(&["info", head.to_str().unwrap(), "--volume", "2"]).contains("--volume 2"));
    assert!(fails(&["info", head.to_str().unwrap(), "--bounds", "0,0,0,1,1,1"]).contains("--bounds"));
}

#[test]
fn colouring_by_a_second_field_curvature_and_anti_aliasing_from_the_command_line() {
    let dir = tempfile::tempdir().unwrap();
    let n = 24;
    let (mut ball, mut height) = (Vec::new(), Vec::new());
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                let d = [i, j, k].map(|a| a as f32 + 0.5 - n as f32 / 2.0);
                ball.push(8.0 - (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt());
                height.push(d[1]);
            }
        }
    }
    let p = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    write_npy_f32(dir.path().join("ball.npy").as_path(), [n; 3], &ball);
    write_npy_f32(dir.path().join("height.npy").as_path(), [n; 3], &height);
    write_npy_f32(dir.path().join("small.npy").as_path(), [8; 3], &height[..512]);
    let render = |extra: &[&str], out: &str| {
        let ball = p("ball.npy");
        let png = p(out);
        let stats = p(&format!("{out}.json"));
        let mut words = vec![
            "render",
            ball.as_str(),
            "--size",
            "128x128",
            "-o",
            png.as_str(),
            "--stats",
            stats.as_str(),
        ];
        words.extend_from_slice(extra);
        let said = ok(&words);
        let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
        (said, image::open(&png).unwrap().to_rgba8(), json)
    };
    let field = format!("field:{}", p("height.npy"));
    let (said, coloured, json) = render(&["--color-by", &field, "--color-map", "magma"], "field.png");
    assert!(said.contains("field from "), "{said}");
    assert_eq!(json["legend"]["map"], "magma");
    let range = json["legend"]["range"].as_array().unwrap();
    assert!(
        range[0].as_f64().unwrap() < -4.0 && range[1].as_f64().unwrap() > 4.0,
        "{range:?}"
    );
    let (_, plain, json) = render(&[], "plain.png");
    assert_eq!(json["legend"], serde_json::Value::Null);
    assert_eq!(json["samples_per_pixel"], 1);
    // The legend sits in the bottom-left corner; above it the ball is recoloured.
    let corner = |img: &image::RgbaImage| (0..40).map(|x| img.get_pixel(x + 4, 120).0).collect::<Vec<_>>();
    assert_ne!(corner(&coloured), corner(&plain), "the legend");
    let (centre_a, centre_b) = (coloured.get_pixel(64, 50).0, plain.get_pixel(64, 50).0);
    assert_ne!(centre_a, centre_b, "the ball is coloured by the field");
    let (said, _, json) = render(
        &["--color-by", "curvature:gaussian", "--color-range", "-0.5,0.5"],
        "k.png",
    );
    assert!(
        said.contains("Gaussian curvature from -0.5000 to 0.5000 on red-blue"),
        "{said}"
    );
    assert_eq!(json["color_by"]["curvature"], "gaussian");
    let (said, smooth, json) = render(&["--aa", "3"], "aa.png");
    assert!(said.contains("anti-aliased: 3 x 3 rays per pixel"), "{said}");
    assert_eq!(json["samples_per_pixel"], 9);
    assert_eq!(json["hit_pixels"], serde_json::json!(plain_hits(&p("plain.png.json"))));
    let changed = smooth.pixels().zip(plain.pixels()).filter(|(a, b)| a != b).count();
    assert!(changed > 20 && changed < 2000, "{changed} edge pixels change");
    // Bad values name their flag.
    let ball = p("ball.npy");
    let small = format!("field:{}", p("small.npy"));
    let err = fails(&["render", &ball, "-o", &p("x.png"), "--color-by", &small]);
    assert!(
        err.contains("--color-by field:") && err.contains("expected the same grid"),
        "{err}"
    );
    assert!(!dir.path().join("x.png").exists(), "no half-written output");
    let missing = format!("field:{}", p("missing.npy"));
    let err = fails(&["render", &ball, "-o", &p("x.png"), "--color-by", &missing]);
    assert!(err.contains("missing.npy"), "{err}");
    for (flag, value, says) in [
        ("--aa", "9", "--aa"),
        ("--aa", "0", "--aa"),
        ("--color-by", "curvature:median", "curvature:gaussian"),
        ("--color-by", "field:", "field:FILE"),
        ("--color-map", "rainbow", "viridis"),
        ("--color-range", "1,1", "LO < HI"),
        ("--color-range", "0,nan", "LO,HI"),
    ] {
        let err = fails(&["render", &ball, "-o", &p("x.png"), flag, value]);
        assert!(err.contains(flag) && err.contains(says), "{flag} {value}: {err}");
    }
}

fn plain_hits(stats: &str) -> u64 {
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(stats).unwrap()).unwrap();
    json["hit_pixels"].as_u64().unwrap()
}

/// `--clip` and `--clip-box` from the command line: the ball cut at z = 0
/// seen from above shows its cap (the plane's normal at the plane's depth),
/// the statistics list the planes, the line says what was clipped, and bad
/// planes, boxes or a seventh plane give one message naming the flag.
#[test]
fn clipping_from_the_command_line_cuts_and_caps() {
    let dir = tempfile::tempdir().unwrap();
    let p = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    let base = [
        "render", "--scene", "sphere", "--res", "32", "--size", "64x64", "--eye", "0,0,3", "--target", "0,0,0",
    ];
    let run = |extra: &[&str], name: &str| {
        let (png, normals, stats) = (
            p(&format!("{name}.png")),
            p(&format!("{name}.exr")),
            p(&format!("{name}.json")),
        );
        let mut words = base.to_vec();
        words.extend_from_slice(&["-o", &png, "--normals", &normals, "--stats", &stats]);
        words.extend_from_slice(extra);
        let said = ok(&words);
        let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
        (said, image::open(&png).unwrap().to_rgba8(), json)
    };
    let (_, plain, _) = run(&[], "plain");
    let (said, cut, json) = run(&["--clip", "0,0,1,0", "--cap-color", "0,0,1"], "cut");
    assert!(said.contains("clipped by 1 plane(s)"), "{said}");
    assert_eq!(json["clip_planes"], serde_json::json!([[0.0, 0.0, 1.0, 0.0]]));
    // The centre shows the cap: blue, lit.
    let [r, g, b, _] = cut.get_pixel(32, 32).0;
    assert!(b > 100 && r == 0 && g == 0, "{r} {g} {b}");
    assert_ne!(plain.get_pixel(32, 32).0, cut.get_pixel(32, 32).0);
    // A box around the whole domain cuts nothing.
    let (_, boxed, json) = run(&["--clip-box", "-1,-1,-1,1,1,1"], "boxed");
    assert_eq!(boxed, plain);
    assert_eq!(json["clip_box"], serde_json::json!([-1.0, -1.0, -1.0, 1.0, 1.0, 1.0]));
    let mut seven = base.to_vec();
    seven.extend_from_slice(&["-o", "never.png"]);
    for _ in 0..7 {
        seven.extend_from_slice(&["--clip", "1,0,0,0"]);
    }
    let err = fails(&seven);
    assert!(err.contains("--clip") && err.contains("at most 6"), "{err}");
    for (flag, value, says) in [
        ("--clip", "0,0,0,1", "non-zero normal"),
        ("--clip", "1,0,0", "3 numbers"),
        ("--clip", "1,0,nan,0", "NX,NY,NZ,D"),
        ("--clip-box", "0,0,0,1,0,1", "min below its max"),
        ("--cap-color", "2,0,0", "from 0 to 1"),
    ] {
        let err = fails(&["render", "--scene", "sphere", "-o", &p("x.png"), flag, value]);
        assert!(err.contains(flag) && err.contains(says), "{flag} {value}: {err}");
        assert!(!dir.path().join("x.png").exists(), "no output");
    }
}

/// `--iso c1,c2` with `--colors` and `--opacity`: the statistics list each
/// level, one line says what was composited, the picture differs from either
/// level alone; counts that do not match the levels, or several levels given
/// to a command that draws one, give one message naming the flag.
#[test]
fn several_levels_from_the_command_line() {
    let dir = tempfile::tempdir().unwrap();
    let p = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    let base = ["render", "--scene", "sphere", "--res", "32", "--size", "64x64"];
    let run = |extra: &[&str], name: &str| {
        let (png, stats) = (p(&format!("{name}.png")), p(&format!("{name}.json")));
        let mut words = base.to_vec();
        words.extend_from_slice(&["-o", &png, "--stats", &stats]);
        words.extend_from_slice(extra);
        let said = ok(&words);
        let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
        (said, image::open(&png).unwrap().to_rgba8(), json)
    };
    let (said, both, json) = run(
        &["--iso", "0,0.1", "--colors", "1,0.5,0/0,0,1", "--opacity", "0.5,1"],
        "both",
    );
    assert!(said.contains("2 levels composited front to back"), "{said}");
    let levels = json["levels"].as_array().expect("the levels");
    assert_eq!(levels.len(), 2);
    assert_eq!(levels[1]["opacity"], 1.0);
    assert_eq!(levels[0]["color"], serde_json::json!([1.0, 0.5, 0.0]));
    let (_, outer, json) = run(&["--iso", "0", "--color", "1,0.5,0"], "outer");
    assert!(json.get("levels").is_none(), "one level has no list");
    assert_ne!(
        both.get_pixel(32, 32).0,
        outer.get_pixel(32, 32).0,
        "the inner level shows through"
    );
    for (extra, says) in [
        (
            vec!["--iso", "0,0.1", "--opacity", "0.5"],
            "--opacity: 1 given for 2 levels",
        ),
        (
            vec!["--iso", "0,0.1", "--colors", "1,0,0"],
            "--colors: 1 given for 2 levels",
        ),
        (vec!["--iso", "0,1,2,3,4,5,6,7,8"], "at most 8"),
        (vec!["--iso", "0,0.1", "--opacity", "0.5,2"], "from 0 to 1"),
        (vec!["--iso", "0,0.1", "--colors", "1,0,0/0,0"], "expected three"),
    ] {
        let mut words = base.to_vec();
        words.extend_from_slice(&["-o", "never.png"]);
        words.extend_from_slice(&extra);
        let err = fails(&words);
        assert!(err.contains(says), "{extra:?}: {err}");
    }
    let err = fails(&["info", "--scene", "sphere", "--res", "16", "--iso", "0,0.1"]);
    assert!(err.contains("--iso") && err.contains("only `render`"), "{err}");
}
