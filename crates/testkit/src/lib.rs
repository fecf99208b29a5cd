//! Helpers shared by cellmarch's tests (not published): finding `../shared`,
//! reading `.npy` arrays, the contract's volume and camera, and (with the
//! `gpu` feature) the GPU tests' device.

#[cfg(feature = "gpu")]
mod device;

use std::path::{Path, PathBuf};

use cellmarch_field::{Grid, Spline, fit_volume, io};
use cellmarch_render::Camera;
use glam::DVec3;

#[cfg(feature = "gpu")]
pub use device::{gpu, gpu_with_binding_size};

/// The shared folder (test vectors and scans): `$CELLMARCH_SHARED`, by default
/// `../shared` beside the checkout. `None` (with a note) when it is missing,
/// unless `CELLMARCH_REQUIRE_SHARED` is set, as `.ci/run` does: then a missing
/// folder fails the test.
pub fn shared_dir() -> Option<PathBuf> {
    let dir = std::env::var_os("CELLMARCH_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared"));
    if dir.join("contract/contract.json").is_file() {
        return Some(dir);
    }
    assert!(
        std::env::var_os("CELLMARCH_REQUIRE_SHARED").is_none(),
        "{} holds no contract/contract.json, and CELLMARCH_REQUIRE_SHARED is set",
        dir.display()
    );
    eprintln!(
        "note: {} not found; set CELLMARCH_SHARED to run this test",
        dir.display()
    );
    None
}

/// Whether GPU tests must run on a GPU: `CELLMARCH_REQUIRE_GPU` set to anything
/// but `0` or the empty string (`scripts/test.sh` sets 1 where the Vulkan
/// driver is installed). A GPU test then fails where it would fall back or skip.
pub fn gpu_required() -> bool {
    requires(std::env::var("CELLMARCH_REQUIRE_GPU").ok().as_deref())
}

/// Whether a `CELLMARCH_REQUIRE_GPU` of `value` (`None`: unset) requires the GPU.
fn requires(value: Option<&str>) -> bool {
    value.is_some_and(|v| !matches!(v.trim(), "" | "0"))
}

/// A scan in the shared folder's `data/` (`bunny.ply`, `armadillo.obj`,
/// `venus.ply`), read; `None` as [`shared_dir`] says.
pub fn shared_scan(name: &str) -> Option<cellmarch_field::Scan> {
    let path = shared_dir()?.join("data").join(name);
    Some(io::read_scan(&path).unwrap_or_else(|e| panic!("{e}")))
}

/// A `.npy` file's shape and values as f64 (f32, f64 or int32 files).
pub fn read_npy_f64(path: &Path) -> (Vec<u64>, Vec<f64>) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let npy = npyz::NpyFile::new(&bytes[..]).unwrap();
    let shape = npy.shape().to_vec();
    let descr = npy.dtype().descr();
    let data = if descr.contains("f4") {
        npy.into_vec::<f32>().unwrap().into_iter().map(f64::from).collect()
    } else if descr.contains("f8") {
        npy.into_vec::<f64>().unwrap()
    } else if descr.contains("i4") {
        npy.into_vec::<i32>().unwrap().into_iter().map(f64::from).collect()
    } else {
        panic!("{}: unexpected dtype {descr}", path.display())
    };
    (shape, data)
}

/// The contract's test vectors (`../shared/contract`).
pub struct Contract {
    /// The folder.
    pub dir: PathBuf,
    /// `contract.json`.
    pub json: serde_json::Value,
    /// The interpolating spline of `ellipsoid.npy` on the contract's bounds.
    pub spline: Spline,
    /// The contract's camera.
    pub camera: Camera,
}

/// The contract, or `None` where `../shared` is missing (see [`shared_dir`]).
pub fn contract() -> Option<Contract> {
    let dir = shared_dir()?.join("contract");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("contract.json")).unwrap()).unwrap();
    let b: Vec<f64> = json["bounds"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let volume = io::read_volume_npy(&dir.join("ellipsoid.npy")).unwrap();
    let grid = Grid::new(volume.dims, DVec3::new(b[0], b[1], b[2]), DVec3::new(b[3], b[4], b[5])).unwrap();
    let spline = fit_volume(&volume, grid).unwrap();
    let v3 = |v: &serde_json::Value| DVec3::new(v[0].as_f64().unwrap(), v[1].as_f64().unwrap(), v[2].as_f64().unwrap());
    let c = &json["camera"];
    let camera = Camera {
        eye: v3(&c["eye"]),
        target: v3(&c["target"]),
        up: v3(&c["up"]),
        fov_degrees: c["fov"].as_f64().unwrap(),
        width: c["size"][0].as_u64().unwrap() as u32,
        height: c["size"][1].as_u64().unwrap() as u32,
        host: None,
        pixel_offset: [0.0; 2],
    };
    Some(Contract {
        dir,
        json,
        spline,
        camera,
    })
}

/// Whether a bench target runs as a bench (`cargo bench` passes `--bench`).
/// `cargo test --all-targets` runs bench targets too, without it: then this
/// says how to run bench `name` and returns false, so that the target is only
/// build-checked there.
pub fn bench_requested(name: &str) -> bool {
    let requested = std::env::args().any(|a| a == "--bench");
    if !requested {
        println!("{name} bench: run it with `cargo bench --bench {name}`");
    }
    requested
}

/// The `main` of a criterion bench: `benches` (a `criterion_group!`) when run
/// as a bench, then criterion's summary.
pub fn criterion_main(name: &str, benches: fn()) {
    if bench_requested(name) {
        benches();
        criterion::Criterion::default().configure_from_args().final_summary();
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn require_gpu_0_and_empty_mean_not_required() {
        for (value, required) in [
            (None, false),
            (Some(""), false),
            (Some("0"), false),
            (Some(" 0 "), false),
        ] {
            assert_eq!(super::requires(value), required, "{value:?}");
        }
        for value in ["1", "yes", "true"] {
            assert!(super::requires(Some(value)), "{value}");
        }
    }
}
