//! `cargo +nightly fuzz run obj --features libfuzzer`: see `cellmarch_fuzz::obj`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| cellmarch_fuzz::obj(data));
