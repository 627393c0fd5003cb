//! An arbitrary small scene (see `oit_fuzz::SceneDesc`): when it validates,
//! every strategy and opacity model renders it at 8x8 without a panic or an
//! invalid value, and peel-until-done equals the A-buffer bit for bit.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|desc: oit_fuzz::SceneDesc| {
    oit_fuzz::check_scene(&desc);
});
