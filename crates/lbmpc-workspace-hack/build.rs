//! No build step: the crate exists for its dependencies' features
//! (Cargo.toml), and `[build-dependencies]` reach the host units only
//! through a build script.

fn main() {}
