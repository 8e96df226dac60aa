//! Feature unification for the workspace's own builds: this crate has no
//! code. xtask, lbmpc-tests and lbmpc-py depend on it so that `cargo xtask
//! test`, `cargo test --workspace` and the Python extension's build enable
//! the same features of their shared dependencies and compile each of them
//! once (its `Cargo.toml` lists which and why; docs/development.md, "CI").
#![no_std]
