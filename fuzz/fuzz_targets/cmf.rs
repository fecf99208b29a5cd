//! `cargo +nightly fuzz run cmf --features libfuzzer`: see `cellmarch_fuzz::cmf`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| cellmarch_fuzz::cmf(data));
