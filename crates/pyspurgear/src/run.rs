//! Running a computation off the GIL, interruptibly, with panics caught.
//!
//! [`interruptible`] runs the job on a worker thread and waits for it with
//! the GIL released, waking every [`POLL`] to let Python handle signals
//! (`py.check_signals()`). On Ctrl-C it sets the job's [`Cancel`] flag and
//! raises `KeyboardInterrupt` at once; jobs that check the flag
//! ([`Cancel::check`]) stop at their next check, the others finish in the
//! background and their result is dropped. A panic in the job becomes a
//! `SolverError`, never a Rust panic reaching Python.

use crate::errors::Failure;
use pyo3::prelude::*;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc::{channel, RecvTimeoutError};
use std::sync::{Arc, Once};
use std::time::Duration;

/// How often the waiting thread checks for signals.
pub const POLL: Duration = Duration::from_millis(100);

/// Worker threads still running a job (an interrupted job that does not
/// check its flag keeps running in the background until it finishes).
static ACTIVE: AtomicUsize = AtomicUsize::new(0);

/// Counts a worker thread in [`ACTIVE`] while it lives.
struct Active;

impl Active {
    fn enter() -> Self {
        ACTIVE.fetch_add(1, Ordering::SeqCst);
        Active
    }
}

impl Drop for Active {
    fn drop(&mut self) {
        ACTIVE.fetch_sub(1, Ordering::SeqCst);
    }
}

/// `_active_jobs()`: how many worker threads are still computing (0 once an
/// interrupted call has stopped; the tests check that Ctrl-C stops the work).
#[pyfunction(name = "_active_jobs")]
pub fn active_jobs() -> usize {
    ACTIVE.load(Ordering::SeqCst)
}

/// The unwinding payload of a cancelled job.
struct Cancelled;

/// A cancellation flag shared between the caller and its job.
#[derive(Clone, Default)]
pub struct Cancel(Arc<AtomicBool>);

impl Cancel {
    /// `true` once the caller was interrupted.
    pub fn is_set(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }

    /// Stop the job here if the caller was interrupted: unwinds out of any
    /// library loop the check is called from (e.g. a continuation callback);
    /// [`interruptible`] catches it on the worker thread.
    pub fn check(&self) {
        if self.is_set() {
            std::panic::panic_any(Cancelled);
        }
    }

    fn set(&self) {
        self.0.store(true, Ordering::Relaxed);
    }
}

/// Silence the default panic message for cancellations (they are not errors).
fn install_hook() {
    static HOOK: Once = Once::new();
    HOOK.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if info.payload().downcast_ref::<Cancelled>().is_none() {
                previous(info);
            }
        }));
    });
}

/// The message of a panic payload.
fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    if payload.downcast_ref::<Cancelled>().is_some() {
        return "cancelled".into();
    }
    let text = payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into());
    format!("internal error (please report): {text}")
}

/// Run `f` with panics turned into a [`Failure`].
pub fn guarded<T>(f: impl FnOnce() -> Result<T, Failure>) -> Result<T, Failure> {
    install_hook();
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(p) if p.downcast_ref::<Cancelled>().is_some() => Err(Failure::Cancelled),
        Err(p) => Err(Failure::Solver(panic_message(p.as_ref()))),
    }
}

/// [`guarded`] on the calling thread, as a Python result.
pub fn call<T>(py: Python<'_>, f: impl FnOnce() -> Result<T, Failure>) -> PyResult<T> {
    guarded(f).map_err(|e| e.into_pyerr(py))
}

/// Run `job` on a worker thread with the GIL released; Ctrl-C interrupts the wait.
pub fn interruptible<T, F>(py: Python<'_>, job: F) -> PyResult<T>
where
    T: Send + 'static,
    F: FnOnce(&Cancel) -> Result<T, Failure> + Send + 'static,
{
    install_hook();
    let cancel = Cancel::default();
    let flag = cancel.clone();
    let (tx, rx) = channel();
    let spawned = std::thread::Builder::new().name("spurgear-worker".into()).spawn(move || {
        // counted until the result is ready (not until sent: the caller may return first)
        let r = {
            let _active = Active::enter();
            guarded(|| job(&flag))
        };
        // the caller may be gone (interrupted): nobody to tell
        let _ = tx.send(r);
    });
    if let Err(e) = spawned {
        return Err(Failure::Solver(format!("cannot start a worker thread: {e}")).into_pyerr(py));
    }
    let mut rx = rx;
    loop {
        // the receiver moves into the GIL-free closure and back (it is not `Sync`)
        let (received, back) = py.detach(move || (rx.recv_timeout(POLL), rx));
        rx = back;
        match received {
            Ok(r) => return r.map_err(|e| e.into_pyerr(py)),
            Err(RecvTimeoutError::Timeout) => {
                if let Err(e) = py.check_signals() {
                    cancel.set();
                    return Err(e);
                }
            }
            Err(RecvTimeoutError::Disconnected) => {
                return Err(Failure::Solver("the worker thread ended without a result".into()).into_pyerr(py));
            }
        }
    }
}
