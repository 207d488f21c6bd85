//! Fuzz target: `phrit::fuzzing::gltf`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = phrit::fuzzing::gltf(data);
});
