//! Fuzz target: `phrit::fuzzing::depth`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = phrit::fuzzing::depth(data);
});
