//! An experiment's folder: its identity (`experiment.json`), its records streamed to
//! `records.jsonl` as trials finish, and resuming an interrupted run.
//!
//! Entry points: [`identity`] (what makes two runs the same experiment), [`RecordStore::open`]
//! (refuses a folder holding something else; with `resume`, keeps the finished trials),
//! [`RecordStore::append`] (one line per record, flushed: an interruption loses at most the
//! line being written), [`run_stored`] (run the trials not yet done into the store),
//! [`run_stored_until`] (the same, stopped from outside).
//! Used the same way by `cage experiment` and Python's `cage.experiment(out=...)`.

use std::collections::{HashMap, HashSet};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use super::{ExperimentOptions, Record, run};
use crate::error::{Error, Result};
use crate::grasp::{GraspSet, Progress, geometry_hash};
use crate::planning::PlannerSettings;
use crate::problem::Problem;

/// The files an experiment folder holds.
pub const FILES: [&str; 7] = [
    "experiment.json",
    "records.jsonl",
    "summary.md",
    "feasibility.svg",
    "feasibility.png",
    "times.svg",
    "times.png",
];

/// What makes two runs the same experiment: the problem's geometry and placement, the grasp
/// set, the options and planner settings. `source` names where the problem came from (the
/// scene file).
pub fn identity(
    problem: &Problem,
    source: &str,
    grasps: &GraspSet,
    opts: &ExperimentOptions,
    settings: &PlannerSettings,
) -> serde_json::Value {
    let b = &problem.base_pose;
    let t = b.translation.vector;
    let q = crate::math::quat_wxyz(b);
    serde_json::json!({
        "format": "cage-experiment",
        "version": 2,
        "scene": problem.name,
        "scene_file": source,
        "geometry_hash": geometry_hash(problem),
        "grasp_seed": grasps.seed,
        "grasps": grasps.grasps.len(),
        "contact_grasps": grasps.contact.len(),
        "base": [t.x, t.y, t.z, q[0], q[1], q[2], q[3]],
        "planner_settings": settings,
        "experiment": opts,
    })
}

/// The records of an experiment folder, open for appending.
#[derive(Debug)]
pub struct RecordStore {
    pub dir: PathBuf,
    file: Mutex<std::fs::File>,
    done: Vec<Record>,
}

impl RecordStore {
    /// Opens `dir` for the experiment `id` with `planners` planners per trial. A folder
    /// holding another experiment, or any experiment file, is refused unless `force`
    /// (which starts over); one holding this experiment is refused unless `resume` (which
    /// keeps its finished trials) or `force`.
    pub fn open(
        dir: &Path,
        id: &serde_json::Value,
        planners: usize,
        resume: bool,
        force: bool,
    ) -> Result<RecordStore> {
        let id_path = dir.join("experiment.json");
        let rec_path = dir.join("records.jsonl");
        let refuse = |message: String| Error::Invalid {
            what: format!("experiment folder {}", dir.display()),
            message,
        };
        let mut done = Vec::new();
        if id_path.exists() {
            let text = std::fs::read_to_string(&id_path).map_err(|e| Error::io(&id_path, e))?;
            let old: serde_json::Value = serde_json::from_str(&text).map_err(|e| {
                refuse(format!(
                    "{} is not an experiment file: {e}",
                    id_path.display()
                ))
            })?;
            if !force {
                if &old != id {
                    return Err(refuse(
                        "holds a different experiment (scene, grasp set, options or seed differ); force replaces it".into(),
                    ));
                }
                if !resume {
                    return Err(refuse(
                        "already holds this experiment; resume continues it, force starts over"
                            .into(),
                    ));
                }
                if rec_path.exists() {
                    done = read_records(&rec_path, planners)?;
                }
            }
        } else if !force && let Some(f) = FILES.iter().map(|f| dir.join(f)).find(|p| p.exists()) {
            return Err(refuse(format!(
                "{} exists and is not part of an experiment; force overwrites it",
                f.display()
            )));
        }
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        crate::io::write_atomic(
            &id_path,
            (serde_json::to_string_pretty(id).expect("serializable") + "\n").as_bytes(),
        )?;
        // Finished trials are kept, a cut-off line is dropped: rewrite, then append.
        let mut text = String::new();
        for r in &done {
            text.push_str(&serde_json::to_string(r).expect("serializable"));
            text.push('\n');
        }
        crate::io::write_atomic(&rec_path, text.as_bytes())?;
        let file = std::fs::OpenOptions::new()
            .append(true)
            .open(&rec_path)
            .map_err(|e| Error::io(&rec_path, e))?;
        Ok(RecordStore {
            dir: dir.to_path_buf(),
            file: Mutex::new(file),
            done,
        })
    }

    /// The records of the trials finished before this run (trial order not guaranteed).
    pub fn done(&self) -> &[Record] {
        &self.done
    }

    /// Appends records, one JSON line each, and flushes.
    pub fn append(&self, recs: &[Record]) -> Result<()> {
        let path = self.dir.join("records.jsonl");
        let mut f = self.file.lock().unwrap_or_else(|p| p.into_inner());
        let mut text = String::new();
        for r in recs {
            text.push_str(&serde_json::to_string(r).expect("serializable"));
            text.push('\n');
        }
        f.write_all(text.as_bytes())
            .and_then(|_| f.flush())
            .map_err(|e| Error::io(&path, e))
    }
}

/// Reads the finished trials' records (a trial is finished when every planner has one); a
/// last line cut short by an interruption is dropped.
pub fn read_records(path: &Path, planners: usize) -> Result<Vec<Record>> {
    let text = crate::io::read_text(path, crate::io::MAX_DATA_FILE_BYTES)?;
    let mut recs: Vec<Record> = Vec::new();
    let lines: Vec<&str> = text.lines().collect();
    for (i, l) in lines.iter().enumerate() {
        match serde_json::from_str::<Record>(l) {
            Ok(r) => recs.push(r),
            Err(_) if i + 1 == lines.len() => {}
            Err(e) => {
                return Err(Error::Invalid {
                    what: format!("{}: line {}", path.display(), i + 1),
                    message: format!("not a record: {e}"),
                });
            }
        }
    }
    let mut per: HashMap<usize, usize> = HashMap::new();
    for r in &recs {
        *per.entry(r.trial).or_default() += 1;
    }
    recs.retain(|r| per[&r.trial] == planners);
    Ok(recs)
}

/// Runs the trials that `store` does not hold yet, appending each trial's records as it
/// finishes; returns every record (earlier and new) in (trial, planner) order.
pub fn run_stored(
    problem: &Problem,
    grasps: &GraspSet,
    opts: &ExperimentOptions,
    settings: &PlannerSettings,
    store: &RecordStore,
    progress: &dyn Progress,
) -> Result<Vec<Record>> {
    run_stored_until(problem, grasps, opts, settings, store, progress, &|| false)
}

/// [`run_stored`] that stops starting trials once `stop()` says so (Ctrl-C from Python):
/// the trials running then finish and are stored, and the run returns
/// [`Error::Interrupted`]; `resume` continues it.
pub fn run_stored_until(
    problem: &Problem,
    grasps: &GraspSet,
    opts: &ExperimentOptions,
    settings: &PlannerSettings,
    store: &RecordStore,
    progress: &dyn Progress,
    stop: &(dyn Fn() -> bool + Sync),
) -> Result<Vec<Record>> {
    let done: HashSet<usize> = store.done().iter().map(|r| r.trial).collect();
    let new = run(
        problem,
        grasps,
        opts,
        settings,
        &done,
        &|r| {
            store.append(r)?;
            if stop() {
                return Err(Error::Interrupted);
            }
            Ok(())
        },
        progress,
    )?;
    let mut all: Vec<Record> = store.done().iter().cloned().chain(new).collect();
    all.sort_by_key(|r| (r.trial, r.planner));
    Ok(all)
}
