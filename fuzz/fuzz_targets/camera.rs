//! Fuzz target: `phrit::fuzzing::camera`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = phrit::fuzzing::camera(data);
});
