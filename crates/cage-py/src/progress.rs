//! Progress of long calls (`cage.experiment`, `cage.place`, `GraspSet.generate`) shown in
//! Python: a `tqdm.auto` bar when tqdm is installed (a terminal or a notebook), else one line
//! on `sys.stderr` rewritten in place ("cage.experiment: trials 120/2000 (6%)").
//!
//! Entry points: [`progress_arg`] (the `progress=` argument → a [`PyProgress`] or none),
//! [`PyProgress`] (a core [`Progress`] that reports at most ten times a second, taking the
//! GIL only then), [`PyProgress::close`].

use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use cage_core::grasp::Progress;
use pyo3::prelude::*;

/// How often the shown progress is brought up to date.
const EVERY: Duration = Duration::from_millis(100);

struct Shown {
    phase: String,
    total: u64,
    /// Units already shown (tqdm is told the difference).
    shown: u64,
    at: Instant,
    /// The tqdm bar of the phase, or `None` for the stderr line.
    bar: Option<Py<PyAny>>,
}

/// A core [`Progress`] shown in Python (see the module docs).
pub(crate) struct PyProgress {
    what: &'static str,
    tqdm: Option<Py<PyAny>>,
    done: AtomicU64,
    shown: Mutex<Shown>,
}

/// The `progress` argument: `True` shows it, `False` does not, `None` (the default) shows it
/// when `sys.stderr` is a terminal or the call runs in a notebook (IPython's kernel).
pub(crate) fn progress_arg(
    py: Python<'_>,
    what: &'static str,
    progress: Option<bool>,
) -> PyResult<Option<PyProgress>> {
    let on = match progress {
        Some(p) => p,
        None => {
            let tty: bool = py
                .import("sys")?
                .getattr("stderr")?
                .call_method0("isatty")
                .and_then(|v| v.extract())
                .unwrap_or(false);
            tty || py
                .import("sys")?
                .getattr("modules")?
                .contains("ipykernel")?
        }
    };
    if !on {
        return Ok(None);
    }
    let tqdm = py
        .import("tqdm.auto")
        .and_then(|m| m.getattr("tqdm"))
        .ok()
        .map(Bound::unbind);
    Ok(Some(PyProgress {
        what,
        tqdm,
        done: AtomicU64::new(0),
        shown: Mutex::new(Shown {
            phase: String::new(),
            total: 0,
            shown: 0,
            at: Instant::now() - EVERY,
            bar: None,
        }),
    }))
}

impl PyProgress {
    fn show(&self, py: Python<'_>, s: &mut Shown, force: bool) {
        let done = self.done.load(Ordering::Relaxed).min(s.total);
        if !force && (s.at.elapsed() < EVERY || done == s.shown) {
            return;
        }
        s.at = Instant::now();
        // Progress is best effort: a failing display never fails the call.
        let _ = match &s.bar {
            Some(bar) => bar
                .call_method1(py, "update", (done - s.shown,))
                .map(|_| ()),
            None => (|| -> PyResult<()> {
                let err = py.import("sys")?.getattr("stderr")?;
                let pct = (done * 100).checked_div(s.total).unwrap_or(100);
                err.call_method1(
                    "write",
                    (format!(
                        "\r{}: {} {done}/{} ({pct}%)",
                        self.what, s.phase, s.total
                    ),),
                )?;
                err.call_method0("flush")?;
                Ok(())
            })(),
        };
        s.shown = done;
    }

    fn end_phase(&self, py: Python<'_>, s: &mut Shown) {
        if s.total == 0 && s.phase.is_empty() {
            return;
        }
        if self.done.load(Ordering::Relaxed).min(s.total) != s.shown {
            self.show(py, s, true);
        }
        let _ = match s.bar.take() {
            Some(bar) => bar.call_method0(py, "close").map(|_| ()),
            None => py
                .import("sys")
                .and_then(|m| m.getattr("stderr"))
                .and_then(|e| e.call_method1("write", ("\n",)))
                .map(|_| ()),
        };
        s.phase.clear();
        s.total = 0;
    }

    /// Ends the last phase's display (its final count and a newline, or tqdm's close).
    pub(crate) fn close(&self, py: Python<'_>) {
        let mut s = self.shown.lock().unwrap_or_else(|p| p.into_inner());
        self.end_phase(py, &mut s);
    }
}

impl Progress for PyProgress {
    fn start(&self, phase: &str, total: u64) {
        Python::attach(|py| {
            let mut s = self.shown.lock().unwrap_or_else(|p| p.into_inner());
            self.end_phase(py, &mut s);
            self.done.store(0, Ordering::Relaxed);
            s.phase = phase.to_string();
            s.total = total;
            s.shown = 0;
            s.bar = self.tqdm.as_ref().and_then(|t| {
                t.call(
                    py,
                    (),
                    Some(
                        &[
                            ("total", total.into_pyobject(py).ok()?.into_any()),
                            (
                                "desc",
                                format!("{}: {phase}", self.what)
                                    .into_pyobject(py)
                                    .ok()?
                                    .into_any(),
                            ),
                        ]
                        .into_py_dict(py)
                        .ok()?,
                    ),
                )
                .ok()
            });
            self.show(py, &mut s, true);
        });
    }

    fn advance(&self, n: u64) {
        self.done.fetch_add(n, Ordering::Relaxed);
        // Only the thread that finds the lock free and the display due takes the GIL.
        let Ok(mut s) = self.shown.try_lock() else {
            return;
        };
        if s.at.elapsed() < EVERY {
            return;
        }
        Python::attach(|py| self.show(py, &mut s, false));
    }
}

use pyo3::types::IntoPyDict;
