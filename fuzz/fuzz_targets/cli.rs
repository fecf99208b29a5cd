//! `cargo +nightly fuzz run cli --features libfuzzer`: see `cellmarch_fuzz::cli`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| cellmarch_fuzz::cli(data));
