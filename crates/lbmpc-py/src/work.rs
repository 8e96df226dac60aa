//! Long Rust work behind a Python call: run on a thread of its own with the
//! GIL released, while the calling thread polls for signals, so that Ctrl-C
//! raises `KeyboardInterrupt` within about `POLL` plus one poll period of
//! the closed loop (`lbmpc_sim::interrupt`), and a Rust panic becomes a
//! Python `RuntimeError` instead of a `PanicException`.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::{Mutex, mpsc};
use std::time::Duration;

use lbmpc_sim::interrupt::{Interrupted, Token, with_token};
use pyo3::exceptions::{PyKeyboardInterrupt, PyRuntimeError};
use pyo3::prelude::*;

/// How often the calling thread checks for signals while the work runs.
const POLL: Duration = Duration::from_millis(20);

/// The message of a panic payload.
fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| (*s).to_owned())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".to_owned())
}

/// The Python exception of a caught panic: `KeyboardInterrupt` for an
/// interrupted computation, otherwise a `RuntimeError` (a bug in lbmpc).
pub fn panic_error(payload: &(dyn std::any::Any + Send)) -> PyErr {
    if payload.is::<Interrupted>() {
        return PyKeyboardInterrupt::new_err("");
    }
    PyRuntimeError::new_err(format!(
        "internal error in lbmpc (a bug; please report it with the call that caused it): {}",
        panic_message(payload)
    ))
}

/// Runs `f` on a new thread with the GIL released; between waits of
/// `POLL` (20 ms) the calling thread runs Python's signal handlers. When one
/// raises (Ctrl-C: `KeyboardInterrupt`), the work is asked to stop, the
/// call waits until it has unwound (dropping its staging folders) and
/// returns that exception. A panic of `f` is returned as `RuntimeError`.
pub fn interruptible<T: Send>(py: Python<'_>, f: impl FnOnce() -> T + Send) -> PyResult<T> {
    let token = Token::new();
    std::thread::scope(|scope| {
        let (done_tx, done_rx) = mpsc::channel::<()>();
        // Waited on with the GIL released, which needs a Sync handle.
        let done_rx = Mutex::new(done_rx);
        let wait = |timeout: Option<Duration>| {
            let rx = done_rx.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
            match timeout {
                Some(t) => !matches!(rx.recv_timeout(t), Err(mpsc::RecvTimeoutError::Timeout)),
                None => rx.recv().is_ok(),
            }
        };
        let worker_token = token.clone();
        let worker = scope.spawn(move || {
            let result = catch_unwind(AssertUnwindSafe(|| with_token(&worker_token, f)));
            // The receiver may be gone only if the caller returned early,
            // which it does not (it joins below).
            let _ = done_tx.send(());
            result
        });
        let mut signal = None;
        loop {
            let finished = py.detach(|| wait(Some(POLL)));
            if finished {
                break;
            }
            if let Err(e) = py.check_signals() {
                token.request();
                signal = Some(e);
                py.detach(|| wait(None));
                break;
            }
        }
        let result = py.detach(|| worker.join());
        if let Some(e) = signal {
            return Err(e);
        }
        match result {
            Ok(Ok(value)) => Ok(value),
            Ok(Err(payload)) | Err(payload) => Err(panic_error(payload.as_ref())),
        }
    })
}

/// Runs `f` (on this thread, with the GIL held) and turns a panic into a
/// `RuntimeError`: for the short calls of the building blocks.
pub fn guarded<T>(f: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    catch_unwind(AssertUnwindSafe(f)).unwrap_or_else(|payload| Err(panic_error(payload.as_ref())))
}
