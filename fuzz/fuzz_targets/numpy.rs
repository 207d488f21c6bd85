//! Fuzz target: `phrit::fuzzing::numpy`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = phrit::fuzzing::numpy(data);
});
