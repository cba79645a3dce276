//! Fuzz target `urdf`: see `cage::fuzzing::urdf`.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    cage::fuzzing::init();
    cage::fuzzing::urdf(data)
});
