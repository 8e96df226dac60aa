//! The progress bars of the long runs: indicatif's types with the
//! `progress` feature, and stand-ins with the same methods that draw
//! nothing without it, so the runners are written once for both builds.
//!
//! Only the part of indicatif's API that the runners use is mirrored.

#[cfg(feature = "progress")]
pub(crate) use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};

#[cfg(not(feature = "progress"))]
pub(crate) use silent::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};

/// Stand-ins of indicatif's types that draw nothing (no `progress` feature).
#[cfg(not(feature = "progress"))]
mod silent {
    /// Where a bar would be drawn.
    pub(crate) struct ProgressDrawTarget;

    impl ProgressDrawTarget {
        pub(crate) fn hidden() -> Self {
            Self
        }

        pub(crate) fn stderr() -> Self {
            Self
        }
    }

    /// A bar's template.
    pub(crate) struct ProgressStyle;

    impl ProgressStyle {
        /// Never an error (the `Err` type only keeps the callers' `if let Ok`
        /// refutable, as with indicatif's `TemplateError`).
        pub(crate) fn with_template(_template: &str) -> Result<Self, core::fmt::Error> {
            Ok(Self)
        }
    }

    /// A bar that counts nothing and draws nothing.
    #[derive(Clone)]
    pub(crate) struct ProgressBar;

    impl ProgressBar {
        pub(crate) fn new(_len: u64) -> Self {
            Self
        }

        pub(crate) fn with_draw_target(_len: Option<u64>, _target: ProgressDrawTarget) -> Self {
            Self
        }

        pub(crate) fn set_style(&self, _style: ProgressStyle) {}

        pub(crate) fn set_draw_target(&self, _target: ProgressDrawTarget) {}

        pub(crate) fn inc(&self, _delta: u64) {}

        pub(crate) fn finish_and_clear(&self) {}
    }

    /// A group of bars drawn together.
    pub(crate) struct MultiProgress;

    impl MultiProgress {
        pub(crate) fn with_draw_target(_target: ProgressDrawTarget) -> Self {
            Self
        }

        pub(crate) fn add(&self, bar: ProgressBar) -> ProgressBar {
            bar
        }
    }
}
