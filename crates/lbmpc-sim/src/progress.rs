//! The progress bars of the long runs (used by this crate and lbmpc-studies): indicatif's types with the
//! `progress` feature, and stand-ins with the same methods that draw
//! nothing without it, so the runners are written once for both builds.
//!
//! Only the part of indicatif's API that the runners use is mirrored.

#[cfg(feature = "progress")]
pub use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};

#[cfg(not(feature = "progress"))]
pub use silent::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};

/// Stand-ins of indicatif's types that draw nothing (no `progress` feature).
#[cfg(not(feature = "progress"))]
mod silent {
    /// Where a bar would be drawn.
    pub struct ProgressDrawTarget;

    impl ProgressDrawTarget {
        /// Draws nowhere.
        pub fn hidden() -> Self {
            Self
        }

        /// Would draw on stderr.
        pub fn stderr() -> Self {
            Self
        }
    }

    /// A bar's template.
    pub struct ProgressStyle;

    impl ProgressStyle {
        /// Never an error (the `Err` type only keeps the callers' `if let Ok`
        /// refutable, as with indicatif's `TemplateError`).
        pub fn with_template(_template: &str) -> Result<Self, core::fmt::Error> {
            Ok(Self)
        }
    }

    /// A bar that counts nothing and draws nothing.
    #[derive(Clone)]
    pub struct ProgressBar;

    impl ProgressBar {
        /// A bar of `_len` steps.
        pub fn new(_len: u64) -> Self {
            Self
        }

        /// A bar of `_len` steps drawn on `_target`.
        pub fn with_draw_target(_len: Option<u64>, _target: ProgressDrawTarget) -> Self {
            Self
        }

        /// Sets the template.
        pub fn set_style(&self, _style: ProgressStyle) {}

        /// Moves the bar.
        pub fn set_draw_target(&self, _target: ProgressDrawTarget) {}

        /// Counts `_delta` steps.
        pub fn inc(&self, _delta: u64) {}

        /// Ends the bar.
        pub fn finish_and_clear(&self) {}
    }

    /// A group of bars drawn together.
    pub struct MultiProgress;

    impl MultiProgress {
        /// A group drawn on `_target`.
        pub fn with_draw_target(_target: ProgressDrawTarget) -> Self {
            Self
        }

        /// Adds `bar` to the group.
        pub fn add(&self, bar: ProgressBar) -> ProgressBar {
            bar
        }
    }
}
