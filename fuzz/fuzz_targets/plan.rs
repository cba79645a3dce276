//! Fuzz target `plan`: see `cage::fuzzing::plan`.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    cage::fuzzing::init();
    cage::fuzzing::plan(data)
});
