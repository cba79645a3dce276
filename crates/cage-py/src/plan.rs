//! `cage.plan(...)` and the `cage.Plan` result: planning with the GIL released, Ctrl-C
//! through the planner's cancel flag, plans as numpy arrays, validation, plan files.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::Duration;

use cage_core::grasp::{GraspSet, NoProgress};
use cage_core::planning::{
    Plan, PlanRequest, PlannerKind, PlannerSettings, Termination, ValidationOptions, validate,
};
use cage_core::scene::Scene;
use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{matrix_array, pose_arg, to_py};
use crate::errors::{IntoPy, exception_for};
use crate::grasps::PyGraspSet;
use crate::scene::PyScene;

pub(crate) fn invalid(py: Python<'_>, what: &str, message: String) -> PyErr {
    exception_for(
        py,
        &cage_core::Error::Invalid {
            what: what.into(),
            message,
        },
    )
}

/// A planning result: status and reason, the path as arrays, counters; `save` writes it.
#[pyclass(name = "Plan", module = "cage", frozen)]
pub(crate) struct PyPlan {
    pub(crate) plan: Plan,
    scene: Arc<Scene>,
    grasps: Option<Arc<GraspSet>>,
    /// The validator's failures (empty: valid); `None` when not validated.
    failures: Option<Vec<cage_core::planning::Failure>>,
    /// The bounds the plan was made with.
    bounds: ValidationOptions,
}

#[pymethods]
impl PyPlan {
    /// "solved", "no_solution", "timeout" or "invalid_start".
    #[getter]
    fn status(&self) -> &'static str {
        self.plan.status.name()
    }

    /// Why no plan was found ("" when solved).
    #[getter]
    fn reason(&self) -> String {
        self.plan.status.reason().to_string()
    }

    #[getter]
    fn solved(&self) -> bool {
        self.plan.status.is_solved()
    }

    /// Arm configurations, an (n, dof) array (empty when not solved).
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let s = &self.plan.steps;
        let d = self.scene.robot.dof();
        Array2::from_shape_fn((s.len(), d), |(i, j)| s[i].q[j]).into_pyarray(py)
    }

    /// Object configurations, an (n, k) array.
    #[getter]
    fn rho<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let s = &self.plan.steps;
        let k = self.scene.object.dof();
        Array2::from_shape_fn((s.len(), k), |(i, j)| s[i].rho[j]).into_pyarray(py)
    }

    /// Index into the grasp set per step, an (n,) array.
    #[getter]
    fn grasp_index<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        Array1::from_iter(self.plan.steps.iter().map(|s| s.grasp as i64)).into_pyarray(py)
    }

    #[getter]
    fn grasp_switches(&self) -> usize {
        self.plan.grasp_switches()
    }

    /// Counters: expansions, ik_calls, collision_checks, seconds.
    #[getter]
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.plan.stats)
    }

    #[getter]
    fn planner(&self) -> String {
        self.plan.planner.clone()
    }

    #[getter]
    fn seed(&self) -> u64 {
        self.plan.seed
    }

    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.plan.joint_names.clone()
    }

    /// The robot base's world pose the plan is for (4x4).
    #[getter]
    fn base<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix_array(&self.plan.base).into_pyarray(py)
    }

    /// Whether the independent validator accepted the plan (`None` if not validated).
    #[getter]
    fn valid(&self) -> Option<bool> {
        self.failures.as_ref().map(|f| f.is_empty())
    }

    /// The validator's failed checks, as dicts with step, kind and detail.
    #[getter]
    fn failures<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.failures.clone().unwrap_or_default())
    }

    /// Re-check every constraint of the plan against `grasps` (default: the set it was
    /// planned with); returns the failed checks (empty list: valid).
    #[pyo3(signature = (grasps=None))]
    fn validate<'py>(
        &self,
        py: Python<'py>,
        grasps: Option<&PyGraspSet>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let set: &GraspSet = match (grasps, &self.grasps) {
            (Some(g), _) => &g.set,
            (None, Some(g)) => g,
            (None, None) => {
                return Err(invalid(
                    py,
                    "grasps",
                    "this plan was loaded from a file: pass the grasp set it indexes".into(),
                ));
            }
        };
        let r = py.detach(|| validate(&self.scene, set, &self.plan, &self.bounds));
        to_py(py, &r.failures)
    }

    /// Write the plan: `.json` (versioned, re-loadable with `Plan.load`) or `.csv`.
    #[pyo3(signature = (path, overwrite=false))]
    fn save(&self, py: Python<'_>, path: PathBuf, overwrite: bool) -> PyResult<()> {
        if path.exists() && !overwrite {
            return Err(invalid(
                py,
                "path",
                format!("{} exists; pass overwrite=True", path.display()),
            ));
        }
        let text = match path.extension().and_then(|e| e.to_str()) {
            Some("json") => self.plan.to_json(),
            Some("csv") => self.plan.to_csv(&self.scene.object.tree.joint_names()),
            _ => {
                return Err(invalid(
                    py,
                    "path",
                    format!("{}: must end in .json or .csv", path.display()),
                ));
            }
        };
        std::fs::write(&path, text)
            .map_err(|e| cage_core::Error::Io {
                path: path.clone(),
                source: e,
            })
            .py(py)
    }

    /// Read a plan file written by `save` (or `cage plan -o`) for `scene`.
    #[staticmethod]
    fn load(py: Python<'_>, scene: &PyScene, path: PathBuf) -> PyResult<Self> {
        let text = std::fs::read_to_string(&path)
            .map_err(|e| cage_core::Error::Io {
                path: path.clone(),
                source: e,
            })
            .py(py)?;
        let plan = Plan::from_json(&text, &path.display().to_string()).py(py)?;
        Ok(PyPlan {
            plan,
            scene: scene.scene.clone(),
            grasps: None,
            failures: None,
            bounds: ValidationOptions::from(&scene.scene.planner),
        })
    }

    fn __len__(&self) -> usize {
        self.plan.steps.len()
    }

    fn __repr__(&self) -> String {
        let r = self.reason();
        format!(
            "Plan(planner={:?}, status={:?}, steps={}, grasp_switches={}, seconds={:.4}{})",
            self.plan.planner,
            self.status(),
            self.plan.steps.len(),
            self.plan.grasp_switches(),
            self.plan.stats.seconds,
            if r.is_empty() {
                String::new()
            } else {
                format!(", reason={r:?}")
            }
        )
    }
}

/// The base argument: a 4x4 pose, or (x, y, yaw) with the scene's height, roll and pitch.
pub(crate) fn base_arg(
    py: Python<'_>,
    scene: &Scene,
    base: &Bound<'_, PyAny>,
) -> PyResult<cage_core::Pose> {
    if let Ok(m) = base.extract::<PyReadonlyArray2<'_, f64>>() {
        return pose_arg(py, &m, "base");
    }
    let v: Vec<f64> = match base.extract::<PyReadonlyArray1<'_, f64>>() {
        Ok(a) => a.as_array().iter().copied().collect(),
        Err(_) => base
            .extract::<Vec<f64>>()
            .map_err(|_| invalid(py, "base", "expected a 4x4 pose or (x, y, yaw)".into()))?,
    };
    if v.len() != 3 || v.iter().any(|x| !x.is_finite()) {
        return Err(invalid(
            py,
            "base",
            format!("expected (x, y, yaw) of finite numbers, got {v:?}"),
        ));
    }
    Ok(scene.placed_base(v[0], v[1], v[2]))
}

/// `add` merged into `base`, tables key by key (so `{"randomized": {"moves": 5}}` keeps the
/// other randomized settings).
pub(crate) fn merge(base: &mut serde_json::Value, add: serde_json::Value) {
    match (base, add) {
        (serde_json::Value::Object(b), serde_json::Value::Object(a)) => {
            for (k, v) in a {
                match b.get_mut(&k) {
                    Some(slot) if slot.is_object() && v.is_object() => merge(slot, v),
                    _ => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (b, a) => *b = a,
    }
}

/// Plan the scene's task. `grasps`: a GraspSet (default: the cache beside the scene, or a
/// freshly generated set). `planner`: "discrete", "randomized" or "fixed" (default: the
/// scene's). `time_limit` in seconds (default: the scene's, 5 s; 0: none). `base`: a 4x4
/// pose or (x, y, yaw). `options`: a dict of [planner] options. Runs with the GIL released;
/// Ctrl-C cancels it (KeyboardInterrupt is raised). Solved plans are validated.
#[pyfunction]
#[pyo3(signature = (scene, grasps=None, planner=None, seed=0, time_limit=None, base=None, max_expansions=None, options=None, validate=true))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn plan(
    py: Python<'_>,
    scene: &PyScene,
    grasps: Option<&PyGraspSet>,
    planner: Option<&str>,
    seed: u64,
    time_limit: Option<f64>,
    base: Option<&Bound<'_, PyAny>>,
    max_expansions: Option<usize>,
    options: Option<&Bound<'_, PyDict>>,
    validate: bool,
) -> PyResult<PyPlan> {
    let sc = scene.scene.clone();
    let mut opts: PlannerSettings = sc.planner.clone();
    if let Some(d) = options {
        // Merged over the scene's options, checked like a [planner] section.
        let mut base_v =
            serde_json::to_value(&opts).map_err(|e| PyException::new_err(e.to_string()))?;
        let add: serde_json::Value = pythonize::depythonize(d.as_any())
            .map_err(|e| invalid(py, "options", e.to_string()))?;
        merge(&mut base_v, add);
        opts = serde_json::from_value(base_v).map_err(|e| invalid(py, "options", e.to_string()))?;
    }
    if let Some(t) = time_limit {
        if !t.is_finite() || t < 0.0 {
            return Err(invalid(
                py,
                "time_limit",
                format!("{t}: must be a non-negative number of seconds"),
            ));
        }
        opts.time_limit = t;
    }
    if let Some(m) = max_expansions {
        opts.max_expansions = Some(m);
    }
    let kind = match planner {
        Some(p) => PlannerKind::parse(p).py(py)?,
        None => opts.planner,
    };
    let base = base.map(|b| base_arg(py, &sc, b)).transpose()?;
    let set: Arc<GraspSet> = match grasps {
        Some(g) => Arc::new(g.set.clone()),
        None => {
            let (set, src) = py.detach(|| sc.grasp_set(0, false, &NoProgress)).py(py)?;
            if let Some(w) = src.warning() {
                py.import("warnings")?.call_method1("warn", (w,))?;
            }
            Arc::new(set)
        }
    };
    let req = PlanRequest {
        planner: kind,
        base,
        seed,
        settings: opts.clone(),
    };
    let term = Termination::new(None, None);
    let cancel = term.cancel.clone();
    let (tx, rx) = std::sync::mpsc::channel();
    // Behind a mutex only so that the GIL-free closures below may borrow it.
    let rx = std::sync::Mutex::new(rx);
    let recv = |t: Duration| rx.lock().expect("not poisoned").recv_timeout(t);
    let result = std::thread::scope(|s| {
        let (sc2, set2, req2, term2) = (&sc, &set, &req, &term);
        s.spawn(move || {
            let _ = tx.send(cage_core::planning::plan(sc2, set2, req2, term2));
        });
        loop {
            match py.detach(|| recv(Duration::from_millis(25))) {
                Ok(r) => return Ok(r),
                Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {
                    if let Err(e) = py.check_signals() {
                        cancel.store(true, Ordering::Relaxed);
                        let _ = py.detach(|| recv(Duration::from_secs(3600)));
                        return Err(e);
                    }
                }
                Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
                    return Err(PyException::new_err("the planner thread panicked"));
                }
            }
        }
    })?;
    let p = result.py(py)?;
    let bounds = ValidationOptions::from(&opts);
    let failures = (validate && p.status.is_solved())
        .then(|| py.detach(|| cage_core::planning::validate(&sc, &set, &p, &bounds).failures));
    Ok(PyPlan {
        plan: p,
        scene: sc,
        grasps: Some(set),
        failures,
        bounds,
    })
}

/// The experiment options from Python arguments.
#[allow(clippy::too_many_arguments)]
fn experiment_options(
    py: Python<'_>,
    scene: &Scene,
    defaults: cage_core::experiment::ExperimentOptions,
    trials: Option<usize>,
    grid: Option<(usize, usize, usize)>,
    planners: Option<Vec<String>>,
    seed: u64,
    time_limit: Option<f64>,
    max_expansions: Option<usize>,
) -> PyResult<cage_core::experiment::ExperimentOptions> {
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
    dir: &'a std::path::Path,
    resume: bool,
    force: bool,
}

fn run_trials(
    py: Python<'_>,
    scene: &PyScene,
    grasps: Option<&PyGraspSet>,
    o: &cage_core::experiment::ExperimentOptions,
    store: Option<Store<'_>>,
) -> PyResult<(Arc<GraspSet>, Vec<cage_core::experiment::Record>)> {
    let sc = scene.scene.clone();
    let set: Arc<GraspSet> = match grasps {
        Some(g) => Arc::new(g.set.clone()),
        None => Arc::new(py.detach(|| sc.grasp_set(0, false, &NoProgress)).py(py)?.0),
    };
    let recs = match store {
        None => py
            .detach(|| {
                cage_core::experiment::run(
                    &sc,
                    &set,
                    o,
                    &sc.planner,
                    &std::collections::HashSet::new(),
                    &|_| Ok(()),
                    &NoProgress,
                )
            })
            .py(py)?,
        Some(st) => py
            .detach(|| -> cage_core::Result<_> {
                let id = cage_core::experiment::identity(&sc, &sc.source(), &set, o, &sc.planner);
                let store = cage_core::experiment::RecordStore::open(
                    st.dir,
                    &id,
                    o.planners.len(),
                    st.resume,
                    st.force,
                )?;
                let all = cage_core::experiment::run_stored(
                    &sc,
                    &set,
                    o,
                    &sc.planner,
                    &store,
                    &NoProgress,
                )?;
                let md = cage_core::experiment::Summary::new(&sc, &set, &all).to_markdown();
                cage_core::io::write_atomic(&st.dir.join("summary.md"), md.as_bytes())?;
                for (name, fig) in [
                    (
                        "feasibility",
                        cage_core::figures::feasibility_map(&sc, &all, &o.planners),
                    ),
                    (
                        "times",
                        cage_core::figures::time_histogram(&all, &o.planners),
                    ),
                ] {
                    let svg = fig?;
                    cage_core::render::write_image(&svg, &st.dir.join(format!("{name}.svg")))?;
                    cage_core::render::write_image(&svg, &st.dir.join(format!("{name}.png")))?;
                }
                Ok(all)
            })
            .py(py)?,
    };
    Ok((set, recs))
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
/// each planner's summary `executes` (successes that execute).
#[pyfunction]
#[pyo3(signature = (scene, grasps=None, trials=None, grid=None, planners=None, seed=0, time_limit=None, max_expansions=None, out=None, resume=false, force=false, simulate=false))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn experiment<'py>(
    py: Python<'py>,
    scene: &PyScene,
    grasps: Option<&PyGraspSet>,
    trials: Option<usize>,
    grid: Option<(usize, usize, usize)>,
    planners: Option<Vec<String>>,
    seed: u64,
    time_limit: Option<f64>,
    max_expansions: Option<usize>,
    out: Option<PathBuf>,
    resume: bool,
    force: bool,
    simulate: bool,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let mut o = experiment_options(
        py,
        &scene.scene,
        cage_core::experiment::ExperimentOptions::default(),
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
    let store = out.as_deref().map(|dir| Store { dir, resume, force });
    let (set, recs) = run_trials(py, scene, grasps, &o, store)?;
    let summary = cage_core::experiment::Summary::new(&scene.scene, &set, &recs);
    let list = to_py(py, &recs)?;
    let records = match py.import("pandas") {
        Ok(pd) => pd.call_method1("DataFrame", (list,))?,
        Err(_) => list,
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
#[pyo3(signature = (scene, grasps=None, top=5, grid=None, planners=None, seed=0, time_limit=None, yaw_scale=0.3, records=None))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn place<'py>(
    py: Python<'py>,
    scene: &PyScene,
    grasps: Option<&PyGraspSet>,
    top: usize,
    grid: Option<(usize, usize, usize)>,
    planners: Option<Vec<String>>,
    seed: u64,
    time_limit: Option<f64>,
    yaw_scale: f64,
    records: Option<Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let recs: Vec<cage_core::experiment::Record> = match records {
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
                cage_core::experiment::ExperimentOptions::place_defaults(),
                None,
                grid,
                planners,
                seed,
                time_limit,
                None,
            )?;
            run_trials(py, scene, grasps, &o, None)?.1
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
