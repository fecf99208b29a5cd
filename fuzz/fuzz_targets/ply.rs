//! `cargo +nightly fuzz run ply --features libfuzzer`: see `cellmarch_fuzz::ply`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| cellmarch_fuzz::ply(data));
