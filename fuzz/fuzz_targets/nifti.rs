//! `cargo +nightly fuzz run nifti --features libfuzzer`: see `cellmarch_fuzz::nifti`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| cellmarch_fuzz::nifti(data));
