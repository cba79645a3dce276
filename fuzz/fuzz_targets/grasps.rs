//! Fuzz target `grasps`: see `cage::fuzzing::grasps`.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    cage::fuzzing::init();
    cage::fuzzing::grasps(data)
});
