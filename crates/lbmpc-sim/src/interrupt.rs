//! Stopping a long computation from outside, for an embedding such as the
//! Python package (Ctrl-C during `lbmpc.run`, `check` or `sweep`).
//!
//! A caller runs the work on a thread of its own under [`with_token`]; the
//! token is inherited by the worker threads of every pool built there by
//! [`crate::thread_pool`]. Calling [`Token::request`] from another thread
//! makes the work unwind, at the next poll of the closed loop
//! ([`crate::closed_loop::drive`] polls every
//! [`crate::closed_loop::PROGRESS_CHUNK`] steps), with the panic payload
//! [`Interrupted`] (through `std::panic::resume_unwind`, so no panic
//! message is printed). Unwinding drops what is in flight: a staging
//! folder removes itself ([`crate::outdir::Staging`]), files are written
//! atomically, and a sweep's completed combinations stay complete.
//!
//! Work run without a token (the CLI, the Rust API) never polls anything
//! but a thread-local `None`, and is never interrupted.

use std::cell::RefCell;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// The panic payload of interrupted work.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Interrupted;

/// A request flag shared by a caller and the threads doing its work.
#[derive(Debug, Clone, Default)]
pub struct Token(Arc<AtomicBool>);

impl Token {
    /// A fresh token, not requested.
    pub fn new() -> Self {
        Self::default()
    }

    /// Asks the work under this token to stop at its next poll.
    pub fn request(&self) {
        self.0.store(true, Ordering::Relaxed);
    }

    /// Whether [`Token::request`] was called.
    pub fn requested(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}

thread_local! {
    static CURRENT: RefCell<Option<Token>> = const { RefCell::new(None) };
}

/// Runs `f` on this thread with `token` as the current token (restoring
/// the previous one afterwards, also when `f` unwinds).
pub fn with_token<T>(token: &Token, f: impl FnOnce() -> T) -> T {
    struct Restore(Option<Token>);
    impl Drop for Restore {
        fn drop(&mut self) {
            let previous = self.0.take();
            CURRENT.with(|c| *c.borrow_mut() = previous);
        }
    }
    let _restore = Restore(CURRENT.with(|c| c.borrow_mut().replace(token.clone())));
    f()
}

/// This thread's token, if it runs work under one.
pub fn current() -> Option<Token> {
    CURRENT.with(|c| c.borrow().clone())
}

/// Sets this thread's token (the start handler of a pool's workers).
pub(crate) fn set_current(token: Option<Token>) {
    CURRENT.with(|c| *c.borrow_mut() = token);
}

/// Unwinds with [`Interrupted`] if this thread's work was asked to stop.
pub fn poll() {
    let requested = CURRENT.with(|c| c.borrow().as_ref().is_some_and(Token::requested));
    if requested {
        std::panic::resume_unwind(Box::new(Interrupted));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_requested_token_unwinds_the_work_under_it_only() {
        poll(); // no token: nothing happens
        let token = Token::new();
        with_token(&token, poll);
        token.request();
        let caught = std::panic::catch_unwind(|| with_token(&token, poll)).unwrap_err();
        assert!(caught.is::<Interrupted>());
        assert!(current().is_none(), "the token is restored after unwinding");
        poll();
    }
}
