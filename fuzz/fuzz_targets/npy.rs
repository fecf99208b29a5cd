//! `cargo +nightly fuzz run npy --features libfuzzer`: see `cellmarch_fuzz::npy`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| cellmarch_fuzz::npy(data));
