//! Fuzz target: `phrit::fuzzing::ply`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = phrit::fuzzing::ply(data);
});
