//! Bytes as a `.glb` or `.gltf` file: `load_slice` must never panic, and a
//! scene it accepts renders at 16x16 with the A-buffer without an invalid
//! value.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    oit_fuzz::check_gltf(data);
});
