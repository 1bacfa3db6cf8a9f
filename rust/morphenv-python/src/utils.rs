//! The choke points every call into the core goes through: map core errors to Python
//! exceptions and never let a panic cross into Python ([`outcome_to_py`], the one mapping), and,
//! for long calls, release the GIL and, where the core can stop between items, answer Ctrl-C.
//!
//! Three doors, by what a call costs: [`guard`] for short calls (a controller step: releasing
//! the GIL would cost more than the call), [`enter_core`] for long calls that run to their end
//! (an env batch step: a thread of its own per call would cost more than the step), and
//! [`enter_core_interruptibly`] for calls long enough that a user may give up on them (batches
//! of whole episodes).

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::Duration;

use pyo3::prelude::*;

use crate::errors::{panic_to_pyerr, to_pyerr};

/// How often [`enter_core_interruptibly`]'s waiting thread looks for Ctrl-C.
const SIGNAL_POLL: Duration = Duration::from_millis(50);

/// A core call's outcome, its panic caught, as Python sees it: the value, the core error's
/// exception, or an `InternalError` for the panic.
#[inline]
fn outcome_to_py<T>(py: Python<'_>, outcome: std::thread::Result<morphenv_core::Result<T>>) -> PyResult<T> {
    match outcome {
        Ok(Ok(v)) => Ok(v),
        Ok(Err(e)) => Err(to_pyerr(py, e)),
        Err(payload) => Err(panic_to_pyerr(py, payload)),
    }
}

/// For long calls: releases the GIL (other Python threads run meanwhile), catches panics, maps errors.
pub fn enter_core<T: Send>(py: Python<'_>, f: impl FnOnce() -> morphenv_core::Result<T> + Send) -> PyResult<T> {
    let outcome = py.detach(|| catch_unwind(AssertUnwindSafe(f)));
    outcome_to_py(py, outcome)
}

/// For long calls that can stop early: runs `f` on its own thread with the GIL released while
/// this thread waits, looking for Ctrl-C every [`SIGNAL_POLL`]: a pending signal sets the cancel
/// flag `f` reads between items (episodes), and its exception (KeyboardInterrupt) is what the
/// call raises once `f` returns. Otherwise as [`enter_core`].
pub fn enter_core_interruptibly<T: Send>(py: Python<'_>, f: impl FnOnce(&AtomicBool) -> morphenv_core::Result<T> + Send) -> PyResult<T> {
    let cancel = AtomicBool::new(false);
    let (outcome, interrupted) = py.detach(|| {
        std::thread::scope(|scope| {
            let (done, finished) = mpsc::channel();
            let cancel = &cancel;
            let worker = scope.spawn(move || {
                let r = catch_unwind(AssertUnwindSafe(|| f(cancel)));
                // The receiver lives until this thread is joined.
                let _ = done.send(());
                r
            });
            let mut interrupted = None;
            while let Err(mpsc::RecvTimeoutError::Timeout) = finished.recv_timeout(SIGNAL_POLL) {
                if interrupted.is_none()
                    && let Err(e) = Python::attach(|py| py.check_signals())
                {
                    cancel.store(true, Ordering::Relaxed);
                    interrupted = Some(e);
                }
            }
            // The worker catches its own panics; a failed join is one that escaped anyway.
            (worker.join().and_then(|caught| caught), interrupted)
        })
    });
    if let Some(e) = interrupted {
        return Err(e);
    }
    outcome_to_py(py, outcome)
}

/// For short calls (a controller step): the same mapping without the cost of releasing the GIL.
#[inline]
pub fn guard<T>(py: Python<'_>, f: impl FnOnce() -> morphenv_core::Result<T>) -> PyResult<T> {
    outcome_to_py(py, catch_unwind(AssertUnwindSafe(f)))
}
