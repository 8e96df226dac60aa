//! Fuzz target `fast_solver`: see `lbmpc_tests::fuzzing::fast_solver_bytes`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| lbmpc_tests::fuzzing::fast_solver_bytes(data));
