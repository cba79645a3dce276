//! Fuzz target `mesh`: see `cage::fuzzing::mesh`.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    cage::fuzzing::init();
    cage::fuzzing::mesh(data)
});
