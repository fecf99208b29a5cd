//! `cargo +nightly fuzz run vdb --features libfuzzer`: see `cellmarch_fuzz::vdb`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| cellmarch_fuzz::vdb(data));
