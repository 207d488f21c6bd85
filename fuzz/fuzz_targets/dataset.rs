//! Fuzz target: `phrit::fuzzing::dataset`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = phrit::fuzzing::dataset(data);
});
