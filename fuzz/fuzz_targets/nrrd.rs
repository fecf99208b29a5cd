//! `cargo +nightly fuzz run nrrd --features libfuzzer`: see `cellmarch_fuzz::nrrd`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| cellmarch_fuzz::nrrd(data));
