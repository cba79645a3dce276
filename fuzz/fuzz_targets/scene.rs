//! Fuzz target `scene`: see `cage::fuzzing::scene`.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    cage::fuzzing::init();
    cage::fuzzing::scene(data)
});
