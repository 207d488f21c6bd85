//! Fuzz target: `phrit::fuzzing::keypoint_json`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = phrit::fuzzing::keypoint_json(data);
});
