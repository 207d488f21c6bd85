//! Fuzz target: `phrit::fuzzing::rig`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = phrit::fuzzing::rig(data);
});
