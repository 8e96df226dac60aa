//! Fuzz target `shard_manifest`: see `lbmpc_tests::fuzzing::shard_manifest_bytes`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| lbmpc_tests::fuzzing::shard_manifest_bytes(data));
