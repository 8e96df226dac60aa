//! The `lbmpc` binary end to end, one test binary: each module below was a
//! test binary of its own, and each linked faer and Clarabel again. Run one
//! with `cargo test -p lbmpc-cli -- sweep::`.

mod common;

mod bounded;
mod cli;
mod compare_cli;
mod outdir;
mod premises_cli;
mod shard;
mod suite;
mod sweep;
mod theorem_cli;
mod theorem_region;
