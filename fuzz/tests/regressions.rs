//! Every seed and every input that ever crashed a fuzzer (`fuzz/seeds/TARGET/`,
//! `fuzz/regressions/TARGET/`) through its target's checks, on stable Rust: CI
//! runs the regression corpus, not the fuzzer.

use std::path::PathBuf;

use clap::Parser as _;

/// The files of `fuzz/{seeds,regressions}/target`.
fn corpus(target: &str) -> Vec<PathBuf> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mut files: Vec<PathBuf> = ["seeds", "regressions"]
        .iter()
        .map(|kind| root.join(kind).join(target))
        .filter(|dir| dir.is_dir())
        .flat_map(|dir| std::fs::read_dir(dir).expect("a readable corpus folder"))
        .map(|entry| entry.expect("a corpus entry").path())
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    files
}

/// Runs `check` on every corpus file of `target`, naming the file that fails.
fn replay(target: &str, check: fn(&[u8])) {
    let files = corpus(target);
    assert!(files.len() >= 3, "{target}: only {} corpus files", files.len());
    for file in files {
        let data = std::fs::read(&file).expect("a readable corpus file");
        let outcome = std::panic::catch_unwind(|| check(&data));
        assert!(outcome.is_ok(), "{target}: {} fails its check", file.display());
    }
}

#[test]
fn every_targets_corpus_passes() {
    type Check = fn(&[u8]);
    let targets: [(&str, Check); 8] = [
        ("npy", cellmarch_fuzz::npy),
        ("nrrd", cellmarch_fuzz::nrrd),
        ("nifti", cellmarch_fuzz::nifti),
        ("vdb", cellmarch_fuzz::vdb),
        ("cmf", cellmarch_fuzz::cmf),
        ("obj", cellmarch_fuzz::obj),
        ("ply", cellmarch_fuzz::ply),
        ("cli", cellmarch_fuzz::cli),
    ];
    for (target, check) in targets {
        replay(target, check);
    }
}

#[test]
fn command_words_split_at_nul_after_the_program_name() {
    let words = cellmarch_fuzz::command_words(b"render\0--scene\0sphere");
    assert_eq!(words, ["cellmarch", "render", "--scene", "sphere"]);
    assert!(cellmarch_fuzz::cli::Cli::try_parse_from(words).is_ok());
    let bad = cellmarch_fuzz::command_words(b"render\0--size\x000x5");
    assert!(cellmarch_fuzz::cli::Cli::try_parse_from(bad).is_err());
}

/// Inputs that crashed or hung the `vdb` target as they were found: mutations
/// of the shared `sphere.vdb` (which stays out of this repository), kept as the
/// bytes that differ, "offset value" a line, in `regressions/vdb-sphere-patches/`.
#[test]
fn vdb_mutations_of_the_shared_sphere_pass_their_check() {
    let shared = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/volumes/sphere.vdb");
    let Ok(sphere) = std::fs::read(&shared) else {
        assert!(
            std::env::var_os("CELLMARCH_REQUIRE_SHARED").is_none(),
            "{} is missing",
            shared.display()
        );
        return;
    };
    let folder = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("regressions/vdb-sphere-patches");
    let mut patches: Vec<PathBuf> = std::fs::read_dir(&folder)
        .expect("the patches' folder")
        .map(|e| e.expect("an entry").path())
        .collect();
    patches.sort();
    assert!(!patches.is_empty());
    for patch in patches {
        let mut bytes = sphere.clone();
        for line in std::fs::read_to_string(&patch).expect("a patch").lines() {
            let (offset, value) = line.split_once(' ').expect("offset value");
            bytes[offset.parse::<usize>().expect("an offset")] = value.parse().expect("a byte");
        }
        let outcome = std::panic::catch_unwind(|| cellmarch_fuzz::vdb(&bytes));
        assert!(outcome.is_ok(), "{} fails its check", patch.display());
    }
}
