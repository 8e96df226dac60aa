//! Fuzz target `config_structured`: see `lbmpc_sim::fuzzing::config_structured`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| lbmpc_sim::fuzzing::config_structured(data));
