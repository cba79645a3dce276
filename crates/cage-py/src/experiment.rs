//! `cage.experiment` and `cage.place`: trials over base placements with the GIL released,
//! records streamed to a folder, and trials run by an executor outside this process (Ray).
//!
//! Entry points: [`experiment`] (local rayon run, or `executor=` "ray" or a callable that
//! runs shards and yields their records), [`run_shard`] (what a worker runs: given trials of
//! an experiment, their records), [`place`] (rank placements).

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use cage_core::experiment::{ExperimentOptions, Record, RecordStore, Tally};
use cage_core::grasp::{GraspSet, NoProgress, Progress};
use cage_core::planning::PlannerKind;
use cage_core::scene::Scene;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{count, count_opt, seed_arg, to_py};
use crate::errors::IntoPy;
use crate::errors::invalid;
use crate::grasps::PyGraspSet;
use crate::progress::progress_arg;
use crate::scene::PyScene;

/// The experiment's integer arguments checked: counts at least 1, the seed in [0, 2^64).
#[allow(clippy::type_complexity)]
fn counts(
    py: Python<'_>,
    trials: Option<i128>,
    grid: Option<(i128, i128, i128)>,
    seed: i128,
    max_expansions: Option<i128>,
) -> PyResult<(
    Option<usize>,
    Option<(usize, usize, usize)>,
    u64,
    Option<usize>,
)> {
    let grid = grid
        .map(|(a, b, c)| -> PyResult<_> {
            Ok((
                count(py, "grid", a)?,
                count(py, "grid", b)?,
                count(py, "grid", c)?,
            ))
        })
        .transpose()?;
    Ok((
        count_opt(py, "trials", trials)?,
        grid,
        seed_arg(py, "seed", seed)?,
        count_opt(py, "max_expansions", max_expansions)?,
    ))
}

/// The experiment options from Python arguments.
#[allow(clippy::too_many_arguments)]
fn experiment_options(
    py: Python<'_>,
    scene: &Scene,
    defaults: ExperimentOptions,
    trials: Option<usize>,
    grid: Option<(usize, usize, usize)>,
    planners: Option<Vec<String>>,
    seed: u64,
    time_limit: Option<f64>,
    max_expansions: Option<usize>,
) -> PyResult<ExperimentOptions> {
    use cage_core::experiment::Sampling;
    let mut o = scene.experiment_options(defaults);
    o.seed = seed;
    o.max_expansions = max_expansions;
    if let Some(t) = time_limit {
        o.time_limit = t;
    }
    if let Some(n) = trials {
        o.sampling = Sampling::Random;
        o.trials = n;
    }
    if let Some((a, b, c)) = grid {
        o.sampling = Sampling::Grid;
        o.grid = [a, b, c];
    }
    if let Some(p) = planners {
        let mut seen = std::collections::HashSet::new();
        o.planners = p
            .iter()
            .map(|s| PlannerKind::parse(s))
            .collect::<cage_core::Result<Vec<_>>>()
            .py(py)?;
        o.planners.retain(|k| seen.insert(*k));
    }
    o.validate().py(py)?;
    Ok(o)
}

/// Where `experiment` keeps its records: a folder, resumed or replaced.
struct Store<'a> {
    dir: &'a Path,
    resume: bool,
    force: bool,
}

/// Who runs the trials: this process's rayon pool, or a Python callable
/// `executor(spec, trials)` yielding lists of record dicts (the Ray executor is one).
enum Executor<'py> {
    Local,
    External(Bound<'py, PyAny>),
}

impl<'py> Executor<'py> {
    fn from_arg(py: Python<'py>, arg: Option<Bound<'py, PyAny>>) -> PyResult<Self> {
        let Some(a) = arg else {
            return Ok(Executor::Local);
        };
        if let Ok(name) = a.extract::<String>() {
            return match name.as_str() {
                "local" => Ok(Executor::Local),
                "ray" => Ok(Executor::External(
                    py.import("cage.distributed")?
                        .getattr("RayExecutor")?
                        .call0()?,
                )),
                other => Err(invalid(
                    py,
                    "executor",
                    format!(
                        "unknown executor `{other}`; expected \"local\", \"ray\" or a callable"
                    ),
                )),
            };
        }
        if a.is_callable() {
            return Ok(Executor::External(a));
        }
        Err(invalid(
            py,
            "executor",
            format!(
                "expected \"local\", \"ray\" or a callable, got {}",
                a.get_type().name()?
            ),
        ))
    }
}

/// The grasp set an experiment uses: the one given, or the scene's (cached beside it).
fn grasp_set(
    py: Python<'_>,
    scene: &PyScene,
    grasps: Option<&PyGraspSet>,
    progress: &dyn Progress,
) -> PyResult<Arc<GraspSet>> {
    let sc = scene.scene.clone();
    Ok(match grasps {
        Some(g) => Arc::new(g.set.clone()),
        None => Arc::new(py.detach(|| sc.grasp_set(0, false, progress)).py(py)?.0),
    })
}

/// Writes an experiment folder's summary and figures from the tally of its records.
fn write_outputs(dir: &Path, sc: &Scene, tally: &Tally) -> cage_core::Result<()> {
    let md = tally.summary().to_markdown();
    cage_core::io::write_atomic(&dir.join("summary.md"), md.as_bytes())?;
    for (name, fig) in [
        (
            "feasibility",
            cage_core::figures::feasibility_map(sc, tally),
        ),
        ("times", cage_core::figures::time_histogram(tally)),
    ] {
        let svg = fig?;
        cage_core::render::write_image(&svg, &dir.join(format!("{name}.svg")))?;
        cage_core::render::write_image(&svg, &dir.join(format!("{name}.png")))?;
    }
    Ok(())
}

/// Runs the trials (locally or by the executor, into the store when there is one). Returns
/// the grasp set, the records in (trial, planner) order when `keep` (else none are held:
/// memory does not grow with them), and the tally of every record.
#[allow(clippy::too_many_arguments)]
fn run_trials(
    py: Python<'_>,
    scene: &PyScene,
    grasps: Option<&PyGraspSet>,
    o: &ExperimentOptions,
    store: Option<Store<'_>>,
    executor: Executor<'_>,
    keep: bool,
    progress: &dyn Progress,
) -> PyResult<(Arc<GraspSet>, Option<Vec<Record>>, Tally)> {
    let sc = scene.scene.clone();
    let set = grasp_set(py, scene, grasps, progress)?;
    let opened = match &store {
        None => None,
        Some(st) => {
            let id = cage_core::experiment::identity(&sc, &sc.source(), &set, o, &sc.planner);
            Some(
                py.detach(|| RecordStore::open(st.dir, &id, o.planners.len(), st.resume, st.force))
                    .py(py)?,
            )
        }
    };
    // Without a store, the records are tallied (and kept) as they come.
    let tally = Mutex::new(Tally::for_experiment(&sc, &set, o));
    let kept = Mutex::new(Vec::new());
    let take = |r: &[Record]| {
        if opened.is_none() {
            let mut t = tally.lock().unwrap_or_else(|p| p.into_inner());
            r.iter().for_each(|r| t.add(r));
            if keep {
                kept.lock()
                    .unwrap_or_else(|p| p.into_inner())
                    .extend_from_slice(r);
            }
        }
    };
    // Ctrl-C stops starting trials; those running finish (and are stored), then the
    // KeyboardInterrupt is raised.
    let stop = std::sync::atomic::AtomicBool::new(false);
    let stopped = || stop.load(std::sync::atomic::Ordering::Relaxed);
    let stored = match (&executor, &opened) {
        (Executor::Local, None) => {
            crate::interrupt::interruptible(py, &stop, || {
                cage_core::experiment::run_each(
                    &sc,
                    &set,
                    o,
                    &sc.planner,
                    &HashSet::new(),
                    &|r| {
                        take(r);
                        if stopped() {
                            return Err(cage_core::Error::Interrupted);
                        }
                        Ok(())
                    },
                    progress,
                )
            })?
            .py(py)?;
            None
        }
        (Executor::Local, Some(s)) => Some(
            crate::interrupt::interruptible(py, &stop, || {
                cage_core::experiment::run_stored_until(
                    &sc,
                    &set,
                    o,
                    &sc.planner,
                    s,
                    progress,
                    &stopped,
                )
            })?
            .py(py)?,
        ),
        (Executor::External(ex), store) => {
            run_external(py, &sc, &set, o, ex, store.as_ref(), &take)?;
            match store {
                Some(s) => Some(py.detach(|| s.tally(&sc, &set, o)).py(py)?),
                None => None,
            }
        }
    };
    let mut kept = kept.into_inner().unwrap_or_else(|p| p.into_inner());
    let tally = match (stored, &store) {
        (Some(tally), Some(st)) => {
            py.detach(|| write_outputs(st.dir, &sc, &tally)).py(py)?;
            if keep {
                kept = py
                    .detach(|| {
                        cage_core::experiment::read_records(
                            &st.dir.join("records.jsonl"),
                            o.planners.len(),
                        )
                    })
                    .py(py)?;
            }
            tally
        }
        _ => tally.into_inner().unwrap_or_else(|p| p.into_inner()),
    };
    kept.sort_by_key(|r| (r.trial, r.planner));
    Ok((set, keep.then_some(kept), tally))
}

/// The trials not in the store, run by `executor(spec, trials)`: each batch of records it
/// yields is checked (asked for, not seen before, one record per planner at the trial's
/// placement) and stored as it arrives, so an executor that fails part-way leaves every
/// finished trial in the folder for `resume=True`.
fn run_external(
    py: Python<'_>,
    sc: &Arc<Scene>,
    set: &GraspSet,
    o: &ExperimentOptions,
    executor: &Bound<'_, PyAny>,
    store: Option<&RecordStore>,
    take: &dyn Fn(&[Record]),
) -> PyResult<()> {
    let Some(path) = sc.path.as_ref() else {
        return Err(invalid(
            py,
            "executor",
            format!(
                "scene `{}` was built in code and has no file for the executor's workers to load; write it to a scene file, or use the local executor",
                sc.name
            ),
        ));
    };
    let done: HashSet<usize> = store.map(|s| s.done_trials().clone()).unwrap_or_default();
    let todo = py
        .detach(|| cage_core::experiment::pending(sc, o, &sc.planner, &done))
        .py(py)?;
    let trials: Vec<usize> = todo.iter().map(|p| p.trial).collect();
    let pending: HashMap<usize, cage_core::experiment::Placement> =
        todo.iter().map(|p| (p.trial, *p)).collect();
    let spec = PyDict::new(py);
    let abs = std::fs::canonicalize(path).unwrap_or_else(|_| path.clone());
    spec.set_item("scene", abs)?;
    spec.set_item("grasps", set.to_json(sc))?;
    spec.set_item(
        "options",
        serde_json::to_string(o).expect("serializable options"),
    )?;
    spec.set_item(
        "planners",
        o.planners.iter().map(|k| k.name()).collect::<Vec<_>>(),
    )?;
    spec.set_item("version", env!("CARGO_PKG_VERSION"))?;
    let mut received = HashSet::new();
    if !trials.is_empty() {
        for batch in executor.call1((spec, trials.clone()))?.try_iter()? {
            let recs: Vec<Record> = pythonize::depythonize(&batch?)
                .map_err(|e| invalid(py, "records from the executor", e.to_string()))?;
            for chunk in recs.chunk_by(|a, b| a.trial == b.trial) {
                let t = cage_core::experiment::check_shard_records(o, &pending, &received, chunk)
                    .py(py)?;
                if let Some(s) = store {
                    s.append(chunk).py(py)?;
                }
                received.insert(t);
                take(chunk);
            }
        }
    }
    if received.len() != trials.len() {
        let missing: Vec<String> = trials
            .iter()
            .filter(|t| !received.contains(t))
            .take(5)
            .map(|t| t.to_string())
            .collect();
        return Err(invalid(
            py,
            "executor",
            format!(
                "finished without records for {} of {} trials (e.g. {}){}",
                trials.len() - received.len(),
                trials.len(),
                missing.join(", "),
                if store.is_some() {
                    "; the records received are stored, resume=True runs the rest"
                } else {
                    ""
                }
            ),
        ));
    }
    Ok(())
}

/// Run the planners over many base placements of the scene's `[placement]` region (random
/// `trials`, default 200, or a `grid` of (nx, ny, nyaw)), in parallel with the GIL released;
/// `time_limit` per planner per trial (default 2 s; defaults shared with `cage experiment`). Returns
/// `(records, summary)`: the records as a pandas DataFrame when pandas is installed, else a
/// list of dicts; the summary a dict with Tables I and II (and `markdown`). With `out`, the
/// records stream to `out/records.jsonl` as trials finish, with `summary.md` and the
/// figures beside them, as `cage experiment -o out` does; `resume=True` continues an
/// interrupted run there, `force=True` replaces what the folder holds. `simulate=True`
/// plays every solved plan in physics (the scene's `[sim]`): each record gains `executes`,
/// each planner's summary `executes` (successes that execute). `executor="ray"` runs the
/// trials as Ray tasks on whatever cluster `ray.init()` reaches (`cage.distributed`), or a
/// callable `executor(spec, trials)` yields lists of record dicts; the records equal the
/// local run's (each trial has its own seed) and stream to `out` as they arrive.
/// `return_records=False` returns `(None, summary)` and holds no records in memory: the
/// summary (and `out`'s figures) are tallied as records stream by, for sweeps whose
/// records are better read from `out/records.jsonl` than held in Python. `progress`: a
/// tqdm bar (when tqdm is installed) or a line on stderr counting trials; default on when
/// stderr is a terminal or in a notebook.
#[pyfunction]
#[pyo3(signature = (scene, grasps=None, trials=None, grid=None, planners=None, seed=0, time_limit=None, max_expansions=None, out=None, resume=false, force=false, simulate=false, executor=None, return_records=true, progress=None))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn experiment<'py>(
    py: Python<'py>,
    scene: &PyScene,
    grasps: Option<&PyGraspSet>,
    trials: Option<i128>,
    grid: Option<(i128, i128, i128)>,
    planners: Option<Vec<String>>,
    seed: i128,
    time_limit: Option<f64>,
    max_expansions: Option<i128>,
    out: Option<PathBuf>,
    resume: bool,
    force: bool,
    simulate: bool,
    executor: Option<Bound<'py, PyAny>>,
    return_records: bool,
    progress: Option<bool>,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let (trials, grid, seed, max_expansions) = counts(py, trials, grid, seed, max_expansions)?;
    let mut o = experiment_options(
        py,
        &scene.scene,
        ExperimentOptions::default(),
        trials,
        grid,
        planners,
        seed,
        time_limit,
        max_expansions,
    )?;
    if simulate {
        o.simulate = Some(cage_core::experiment::SimulateOptions {
            sim: scene.scene.sim.clone(),
            limits: scene.scene.limits.clone(),
        });
    }
    let executor = Executor::from_arg(py, executor)?;
    let store = out.as_deref().map(|dir| Store { dir, resume, force });
    let shown = progress_arg(py, "cage.experiment", progress)?;
    let ran = run_trials(
        py,
        scene,
        grasps,
        &o,
        store,
        executor,
        return_records,
        shown.as_ref().map_or(&NoProgress as &dyn Progress, |p| p),
    );
    if let Some(p) = &shown {
        p.close(py);
    }
    let (_, recs, tally) = ran?;
    let summary = tally.summary();
    let records = match recs {
        None => py.None().into_bound(py),
        Some(recs) => {
            let list = to_py(py, &recs)?;
            match py.import("pandas") {
                Ok(pd) => pd.call_method1("DataFrame", (list,))?,
                Err(_) => list,
            }
        }
    };
    let s = to_py(py, &summary)?;
    s.set_item("markdown", summary.to_markdown())?;
    Ok((records, s))
}

/// Where should the robot stand? Runs the relaxed planners over a grid of placements
/// (default 9 × 9 × 5, 1 s per planner: the defaults of `cage place`), or ranks the
/// `records` of an `experiment` (a DataFrame or a list of dicts) instead, and returns the
/// feasible placements, the most robust first: dicts with x, y, yaw, clearance (to the
/// nearest infeasible placement, yaw counted as `yaw_scale` m/rad), the fastest planner
/// there and its time.
#[pyfunction]
#[pyo3(signature = (scene, grasps=None, top=5, grid=None, planners=None, seed=0, time_limit=None, yaw_scale=0.3, records=None, progress=None))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn place<'py>(
    py: Python<'py>,
    scene: &PyScene,
    grasps: Option<&PyGraspSet>,
    top: i128,
    grid: Option<(i128, i128, i128)>,
    planners: Option<Vec<String>>,
    seed: i128,
    time_limit: Option<f64>,
    yaw_scale: f64,
    records: Option<Bound<'py, PyAny>>,
    progress: Option<bool>,
) -> PyResult<Bound<'py, PyAny>> {
    let (top, (_, grid, seed, _)) = (count(py, "top", top)?, counts(py, None, grid, seed, None)?);
    let recs: Vec<Record> = match records {
        Some(r) => {
            let rows = if r.hasattr("to_dict")? {
                r.call_method1("to_dict", ("records",))?
            } else {
                r
            };
            pythonize::depythonize(&rows).map_err(|e| invalid(py, "records", e.to_string()))?
        }
        None => {
            let o = experiment_options(
                py,
                &scene.scene,
                ExperimentOptions::place_defaults(),
                None,
                grid,
                planners,
                seed,
                time_limit,
                None,
            )?;
            let shown = progress_arg(py, "cage.place", progress)?;
            let ran = run_trials(
                py,
                scene,
                grasps,
                &o,
                None,
                Executor::Local,
                true,
                shown.as_ref().map_or(&NoProgress as &dyn Progress, |p| p),
            );
            if let Some(p) = &shown {
                p.close(py);
            }
            ran?.1.unwrap_or_default()
        }
    };
    let ranked = cage_core::experiment::rank_placements(&recs, yaw_scale);
    let out: Vec<serde_json::Value> = ranked
        .iter()
        .take(top)
        .map(|r| {
            serde_json::json!({
                "x": r.placement.x, "y": r.placement.y, "yaw": r.placement.yaw,
                "clearance": if r.clearance.is_finite() { Some(r.clearance) } else { None },
                "planner": r.planner.name(), "seconds": r.seconds,
            })
        })
        .collect();
    to_py(py, &out)
}

/// The records of some trials of an experiment (what a distributed worker runs): `options`
/// is the experiment's options as JSON (the `spec["options"]` an executor is given),
/// `trials` their indices, run on `threads` threads (default: all). Returns a list of
/// record dicts, one per planner per trial, in the given order.
#[pyfunction]
#[pyo3(signature = (scene, grasps, options, trials, threads=None))]
pub(crate) fn run_shard<'py>(
    py: Python<'py>,
    scene: &PyScene,
    grasps: &PyGraspSet,
    options: &str,
    trials: Vec<usize>,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyAny>> {
    let o: ExperimentOptions =
        serde_json::from_str(options).map_err(|e| invalid(py, "options", e.to_string()))?;
    let sc = scene.scene.clone();
    let set = grasps.set.clone();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(|e| invalid(py, "threads", e.to_string()))?;
    let recs = py
        .detach(|| {
            pool.install(|| cage_core::experiment::run_shard(&sc, &set, &o, &sc.planner, &trials))
        })
        .py(py)?;
    to_py(py, &recs)
}
