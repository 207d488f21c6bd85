//! Fuzz target: `phrit::fuzzing::pose_json`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = phrit::fuzzing::pose_json(data);
});
