//! Fuzz target `sweep_files`: see `lbmpc_tests::fuzzing::sweep_files_bytes`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| lbmpc_tests::fuzzing::sweep_files_bytes(data));
