//! Fuzz target: `phrit::fuzzing::obj`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = phrit::fuzzing::obj(data);
});
