//! The input errors shared by every lbmpc crate.

use alloc::string::String;

/// Everything a caller can get wrong with the input of an lbmpc function: a
/// scalar setting out of range, a matrix of the wrong shape, a vector of the
/// wrong length, a non-finite entry, a matrix that is not symmetric positive
/// definite, or the order of the calls of the `Policy` protocol.
///
/// This is the one vocabulary of input errors of the workspace. The crates
/// above `lbmpc-plant` do not repeat these variants: each crate's error enum
/// holds only what is its own (an overflowing estimate, an unreachable
/// model, an unavailable solver, …) and wraps this enum in a transparent
/// `Input` variant, so one mistake reads the same whichever crate caught it.
///
/// Every variant names the offending quantity in `what` so a caller can
/// print it as is.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InputError {
    /// A scalar parameter is outside its admissible range (a count such as
    /// `horizon` is converted to `f64`).
    #[error("{what} = {value} is invalid: {reason}")]
    Invalid {
        /// The parameter, e.g. `"kappa"`.
        what: String,
        /// Its value.
        value: f64,
        /// What it must satisfy.
        reason: String,
    },
    /// A matrix or vector has the wrong shape.
    #[error("{what} has shape {got}, expected {expected}")]
    Shape {
        /// The quantity, e.g. `"B"` or `"u"`.
        what: String,
        /// The shape that was required, e.g. `"2×2"`.
        expected: String,
        /// The shape that was given.
        got: String,
    },
    /// A vector has the wrong length.
    #[error("{what} has length {got}, expected {expected}")]
    Length {
        /// The quantity, e.g. `"x"`.
        what: String,
        /// The required length.
        expected: usize,
        /// The given length.
        got: usize,
    },
    /// A matrix or vector entry is NaN or infinite.
    #[error("{what}[{index}] = {value} is not finite")]
    NonFinite {
        /// The quantity.
        what: String,
        /// The entry, `"i"` for vectors or `"i,j"` for matrices.
        index: String,
        /// The bad value.
        value: f64,
    },
    /// A matrix that must be symmetric positive definite is not.
    #[error("{what} is not symmetric positive definite: {reason}")]
    NotPositiveDefinite {
        /// The quantity, e.g. `"R"`.
        what: String,
        /// Why (the asymmetric pair or the smallest eigenvalue).
        reason: String,
    },
    /// A call of the `Policy` protocol came out of order: `input` and
    /// `observe` must alternate, starting with `input` (docs/architecture.md,
    /// "Data flow of one control step"). The refused call changed nothing.
    #[error("{call}() called out of order: {reason}")]
    Order {
        /// The refused call, `"input"` or `"observe"`.
        call: &'static str,
        /// What was expected instead, e.g. `"input() must come first"`.
        reason: &'static str,
    },
}

/// Result with [`InputError`].
pub type Result<T> = core::result::Result<T, InputError>;

impl InputError {
    /// Whether this error, met by a policy during a run, is a numerical
    /// breakdown of the closed loop ([`crate::PolicyFailure::Numerical`]): a
    /// non-finite number ([`InputError::NonFinite`]) or an out-of-range value
    /// ([`InputError::Invalid`]; the settings are fixed before a run, so
    /// during one it can only come from the numbers). A wrong length, shape
    /// or call order, or a matrix that is not positive definite, is a misuse.
    pub fn is_numerical(&self) -> bool {
        matches!(self, Self::NonFinite { .. } | Self::Invalid { .. })
    }

    /// [`InputError::Invalid`]: the scalar `what` = `value` does not satisfy
    /// `reason`, e.g. `invalid("kappa", 0.0, "the lifting horizon κ must be ≥ 1")`.
    pub fn invalid(what: impl Into<String>, value: f64, reason: impl Into<String>) -> Self {
        Self::Invalid { what: what.into(), value, reason: reason.into() }
    }

    /// [`InputError::Shape`]: `what` has shape `got`, `expected` was required,
    /// e.g. `shape("b0", "2×m with m ≥ 1", "3×2")`.
    pub fn shape(what: impl Into<String>, expected: impl Into<String>, got: impl Into<String>) -> Self {
        Self::Shape { what: what.into(), expected: expected.into(), got: got.into() }
    }

    /// [`InputError::Order`]: the `Policy` call `call` was refused; `reason`
    /// says what was expected instead.
    pub const fn order(call: &'static str, reason: &'static str) -> Self {
        Self::Order { call, reason }
    }
}
