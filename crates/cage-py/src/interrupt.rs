//! Long work that Ctrl-C can stop: [`interruptible`] runs it on another thread with the GIL
//! released and polls for signals meanwhile (`cage.plan`, `cage.experiment`).

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use pyo3::exceptions::PyException;
use pyo3::prelude::*;

/// Runs `work` on a scoped thread with the GIL released, checking for signals every 25 ms.
/// On Ctrl-C, sets `stop` (which `work` watches), waits for `work` to wind down, and
/// raises the KeyboardInterrupt; otherwise returns what `work` returned.
pub(crate) fn interruptible<T: Send>(
    py: Python<'_>,
    stop: &AtomicBool,
    work: impl FnOnce() -> T + Send,
) -> PyResult<T> {
    let (tx, rx) = std::sync::mpsc::channel();
    // Behind a mutex only so that the GIL-free closures below may borrow it.
    let rx = std::sync::Mutex::new(rx);
    let recv = |t: Duration| rx.lock().expect("not poisoned").recv_timeout(t);
    std::thread::scope(|s| {
        s.spawn(move || {
            let _ = tx.send(work());
        });
        loop {
            match py.detach(|| recv(Duration::from_millis(25))) {
                Ok(r) => return Ok(r),
                Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {
                    if let Err(e) = py.check_signals() {
                        stop.store(true, Ordering::Relaxed);
                        let _ = py.detach(|| recv(Duration::from_secs(24 * 3600)));
                        return Err(e);
                    }
                }
                Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
                    return Err(PyException::new_err("cage's worker thread panicked"));
                }
            }
        }
    })
}
