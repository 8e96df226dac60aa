//! Fuzz target `shard_folder`: see `lbmpc_tests::fuzzing::shard_folder_bytes`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| lbmpc_tests::fuzzing::shard_folder_bytes(data));
