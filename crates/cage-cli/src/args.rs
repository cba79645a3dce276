//! What several commands parse and set up alike: value parsers of durations, counts and
//! planner names, the grasp set a command plans with, and the planners' termination
//! (progress lines, Ctrl-C).
//!
//! Entry points: [`seconds_arg`], [`count_arg`], [`planner_arg`] (clap value parsers),
//! [`load_grasps`], [`termination`].

use std::path::PathBuf;
use std::sync::atomic::Ordering;

use anyhow::Result;
use cage_core::grasp::{GraspSet, GraspSource};
use cage_core::planning::{PlannerKind, Termination};
use cage_core::scene::Scene;

use crate::{Bar, Global};

/// Parses "5s", "250ms", "1m", or a plain number of seconds.
/// clap value parser of `--time-limit`: seconds (`2.5`) or a duration (`5s`, `250ms`).
pub fn seconds_arg(s: &str) -> std::result::Result<f64, String> {
    let t = s.trim();
    if let Ok(v) = t.parse::<f64>() {
        if v.is_finite() && v >= 0.0 {
            return Ok(v);
        }
        return Err(format!("{s}: must be a non-negative number of seconds"));
    }
    humantime::parse_duration(t)
        .map(|d| d.as_secs_f64())
        .map_err(|_| format!("{s}: not a duration (e.g. 5s, 250ms, 2.5)"))
}

/// clap value parser of counts that must be at least 1 (`--trials`, `--grid`, `--threads`):
/// a negative or zero count is named as such (not taken for a flag).
pub fn count_arg(s: &str) -> std::result::Result<usize, String> {
    match s.trim().parse::<i64>() {
        Ok(v) if v >= 1 => Ok(v as usize),
        Ok(v) => Err(format!("{v}: must be at least 1")),
        Err(_) => Err(format!("{s}: not a whole number (at least 1)")),
    }
}

/// clap value parser of `--planner` and `--planners`: the core's names.
pub fn planner_arg(s: &str) -> std::result::Result<PlannerKind, String> {
    PlannerKind::parse(s).map_err(|e| match e {
        cage_core::Error::Invalid { message, .. } => message,
        other => other.to_string(),
    })
}

/// The grasp set: from `file`, else the scene's cache (generated when missing, with a bar).
pub(crate) fn load_grasps(s: &Scene, file: Option<&PathBuf>, g: &Global) -> Result<GraspSet> {
    Ok(match file {
        Some(f) => GraspSet::load(s, f)?,
        None => {
            let bar = Bar::new(g.quiet);
            let (set, src) = s.grasp_set(0, false, &bar)?;
            bar.done();
            if let Some(w) = src.warning() {
                eprintln!("warning: {w}");
            } else if let GraspSource::Generated(p) = &src
                && !g.quiet
            {
                eprintln!("generated the grasp set: {}", p.display());
            }
            set
        }
    })
}

/// The planners' termination: progress lines with `-v`; Ctrl-C stops the planner through
/// its cancel flag (a second one ends the process).
pub(crate) fn termination(g: &Global) -> Termination {
    let mut term = Termination::new(None, None);
    if g.verbose {
        term.progress = Some(std::sync::Arc::new(|line: &str| eprintln!("{line}")));
    }
    let cancel = term.cancel.clone();
    let _ = ctrlc::set_handler(move || {
        if cancel.swap(true, Ordering::Relaxed) {
            std::process::exit(130);
        }
    });
    term
}
