//! Fuzz target `config_bytes`: see `lbmpc_tests::fuzzing::config_bytes`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| lbmpc_tests::fuzzing::config_bytes(data));
