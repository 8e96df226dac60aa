//! Fuzz target `evaluate`: see `lbmpc_sim::fuzzing::evaluate_bytes`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| lbmpc_sim::fuzzing::evaluate_bytes(data));
