//! Helpers shared by the top-level tests: finding `../shared`.

use std::path::PathBuf;

/// The shared folder (test vectors and scans): `$CELLMARCH_SHARED`, by default
/// `../shared` beside the checkout. `None` (with a note) when it is missing,
/// unless `CELLMARCH_REQUIRE_SHARED` is set, as `.ci/run` does: then a missing
/// folder fails the test.
pub fn shared_dir() -> Option<PathBuf> {
    let dir = std::env::var_os("CELLMARCH_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared"));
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

/// Reads a `.npy` file into its shape and values as f64.
#[allow(dead_code, reason = "not every test file reads every kind of array")]
pub fn read_npy_f64(path: &std::path::Path) -> (Vec<u64>, Vec<f64>) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let npy = npyz::NpyFile::new(&bytes[..]).unwrap();
    let shape = npy.shape().to_vec();
    let data = match npy.dtype() {
        npyz::DType::Plain(t) if t.to_string().ends_with("f4") => {
            npy.into_vec::<f32>().unwrap().into_iter().map(f64::from).collect()
        }
        npyz::DType::Plain(t) if t.to_string().ends_with("f8") => npy.into_vec::<f64>().unwrap(),
        npyz::DType::Plain(t) if t.to_string().ends_with("i4") => {
            npy.into_vec::<i32>().unwrap().into_iter().map(f64::from).collect()
        }
        other => panic!("{}: unexpected dtype {}", path.display(), other.descr()),
    };
    (shape, data)
}
