//! An experiment's folder: its identity (`experiment.json`), its records streamed to
//! `records.jsonl` as trials finish, and resuming an interrupted run.
//!
//! Entry points: [`identity`] (what makes two runs the same experiment), [`RecordStore::open`]
//! (refuses a folder holding something else; with `resume`, keeps the finished trials),
//! [`RecordStore::append`] (one line per record, flushed: an interruption loses at most the
//! line being written), [`run_stored`] (run the trials not yet done into the store, then
//! tally the folder's records), [`run_stored_until`] (the same, stopped from outside);
//! [`for_each_record`] and [`read_records`] read a records file back. Records are read a
//! line at a time, never the whole file, so neither a resume nor the tally grows with them.
//! Used the same way by `cage experiment` and Python's `cage.experiment(out=...)`.

use std::collections::{HashMap, HashSet};
use std::io::{BufRead, Read, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use super::{ExperimentOptions, Record, Tally, run_each};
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
    done: HashSet<usize>,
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
        let mut done = HashSet::new();
        let mut keep_old = false;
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
                keep_old = rec_path.exists();
            }
        } else if !force && let Some(f) = FILES.iter().map(|f| dir.join(f)).find(|p| p.exists()) {
            return Err(refuse(format!(
                "{} exists and is not part of an experiment; force overwrites it",
                f.display()
            )));
        }
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        // Finished trials are kept, a cut-off line is dropped: copy them a line at a time
        // into a new file, rename it into place, then append.
        let partial = dir.join("records.jsonl.partial");
        {
            let f = std::fs::File::create(&partial).map_err(|e| Error::io(&partial, e))?;
            let mut w = std::io::BufWriter::new(f);
            if keep_old {
                for_each_record(&rec_path, planners, &mut |r| {
                    done.insert(r.trial);
                    write_line(&mut w, &r).map_err(|e| Error::io(&partial, e))
                })?;
            }
            w.flush().map_err(|e| Error::io(&partial, e))?;
        }
        std::fs::rename(&partial, &rec_path).map_err(|e| Error::io(&rec_path, e))?;
        crate::io::write_atomic(
            &id_path,
            (serde_json::to_string_pretty(id).expect("serializable") + "\n").as_bytes(),
        )?;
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

    /// The trials finished before this run.
    pub fn done_trials(&self) -> &HashSet<usize> {
        &self.done
    }

    /// Reads every record the folder holds now, finished trials only, a line at a time.
    pub fn for_each(&self, planners: usize, f: &mut dyn FnMut(Record) -> Result<()>) -> Result<()> {
        for_each_record(&self.dir.join("records.jsonl"), planners, f)
    }

    /// The tally of the records the folder holds now.
    pub fn tally(
        &self,
        problem: &Problem,
        grasps: &GraspSet,
        opts: &ExperimentOptions,
    ) -> Result<Tally> {
        let mut t = Tally::for_experiment(problem, grasps, opts);
        self.for_each(opts.planners.len(), &mut |r| {
            t.add(&r);
            Ok(())
        })?;
        Ok(t)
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

fn write_line(w: &mut impl Write, r: &Record) -> std::io::Result<()> {
    serde_json::to_writer(&mut *w, r)?;
    w.write_all(b"\n")
}

/// The longest line a records file may hold (a record is a few hundred bytes).
const MAX_RECORD_LINE: u64 = 1 << 20;

/// Calls `f` with every record of a records file whose trial is finished (every planner has
/// a record), in file order; a last line cut short by an interruption is dropped. Reads the
/// file twice, a line at a time (the first pass counts records per trial).
pub fn for_each_record(
    path: &Path,
    planners: usize,
    f: &mut dyn FnMut(Record) -> Result<()>,
) -> Result<()> {
    let mut per: HashMap<usize, usize> = HashMap::new();
    each_line(path, &mut |r| {
        *per.entry(r.trial).or_default() += 1;
        Ok(())
    })?;
    each_line(path, &mut |r| {
        if per[&r.trial] == planners {
            f(r)?;
        }
        Ok(())
    })
}

/// Every record line of a records file, parsed; a bad line is an error naming it, unless it
/// is the last (cut short by an interruption), which is dropped.
fn each_line(path: &Path, f: &mut dyn FnMut(Record) -> Result<()>) -> Result<()> {
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut reader = std::io::BufReader::new(file);
    let mut line = String::new();
    let mut pending: Option<Error> = None;
    for n in 1.. {
        line.clear();
        let read = (&mut reader)
            .take(MAX_RECORD_LINE + 1)
            .read_line(&mut line)
            .map_err(|e| Error::io(path, e))?;
        if read == 0 {
            break;
        }
        if let Some(e) = pending.take() {
            return Err(e);
        }
        let bad = |message: String| Error::Invalid {
            what: format!("{}: line {n}", path.display()),
            message,
        };
        if read as u64 > MAX_RECORD_LINE {
            return Err(bad(format!(
                "longer than {MAX_RECORD_LINE} bytes: not a record"
            )));
        }
        match serde_json::from_str::<Record>(line.trim_end()) {
            Ok(r) => f(r)?,
            Err(e) => pending = Some(bad(format!("not a record: {e}"))),
        }
    }
    Ok(())
}

/// The finished trials' records of a records file, in memory ([`for_each_record`]).
pub fn read_records(path: &Path, planners: usize) -> Result<Vec<Record>> {
    let mut recs = Vec::new();
    for_each_record(path, planners, &mut |r| {
        recs.push(r);
        Ok(())
    })?;
    Ok(recs)
}

/// Runs the trials that `store` does not hold yet, appending each trial's records as it
/// finishes; returns the tally of every record the folder then holds (earlier and new).
pub fn run_stored(
    problem: &Problem,
    grasps: &GraspSet,
    opts: &ExperimentOptions,
    settings: &PlannerSettings,
    store: &RecordStore,
    progress: &dyn Progress,
) -> Result<Tally> {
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
) -> Result<Tally> {
    run_each(
        problem,
        grasps,
        opts,
        settings,
        store.done_trials(),
        &|r| {
            store.append(r)?;
            if stop() {
                return Err(Error::Interrupted);
            }
            Ok(())
        },
        progress,
    )?;
    store.tally(problem, grasps, opts)
}
