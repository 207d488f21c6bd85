//! Fuzz target: `phrit::fuzzing::pickle`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = phrit::fuzzing::pickle(data);
});
