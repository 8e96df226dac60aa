//! Fuzz target `evaluate`: see `lbmpc_tests::fuzzing::evaluate_bytes`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| lbmpc_tests::fuzzing::evaluate_bytes(data));
