//! Fuzz target: `phrit::fuzzing::keypoints2d`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = phrit::fuzzing::keypoints2d(data);
});
