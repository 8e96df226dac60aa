//! Fuzz target `config_structured`: see `lbmpc_tests::fuzzing::config_structured`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| lbmpc_tests::fuzzing::config_structured(data));
