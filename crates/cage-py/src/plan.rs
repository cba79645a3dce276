//! `cage.plan(...)` and the `cage.Plan` result: planning with the GIL released, Ctrl-C
//! through the planner's cancel flag, plans as numpy arrays, validation, plan files.

use std::path::PathBuf;
use std::sync::Arc;

use cage_core::grasp::{GraspSet, NoProgress};
use cage_core::planning::{
    Plan, PlanRequest, PlannerKind, PlannerSettings, Termination, ValidationOptions, validate,
};
use cage_core::scene::Scene;
use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{base_arg, count_opt, matrix_array, seed_arg, to_py};
use crate::errors::{IntoPy, invalid};
use crate::grasps::PyGraspSet;
use crate::scene::PyScene;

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
        if !matches!(
            path.extension().and_then(|e| e.to_str()),
            Some("json" | "csv")
        ) {
            return Err(invalid(
                py,
                "path",
                format!("{}: must end in .json or .csv", path.display()),
            ));
        }
        // Atomic, and stamped with the scene's name and fingerprint.
        self.plan.save(&self.scene, &path).py(py)
    }

    /// Read a plan file written by `save` (or `cage plan -o`) for `scene`; one made for
    /// another scene (or for this one before it changed) is refused unless `force`.
    #[staticmethod]
    #[pyo3(signature = (scene, path, force=false))]
    fn load(py: Python<'_>, scene: &PyScene, path: PathBuf, force: bool) -> PyResult<Self> {
        let text = cage_core::io::read_text(&path, cage_core::io::MAX_DATA_FILE_BYTES).py(py)?;
        let file = path.display().to_string();
        let plan = Plan::from_json(&text, &file).py(py)?;
        if !force {
            cage_core::planning::check_made_for(
                &plan.scene,
                &plan.fingerprint,
                &scene.scene,
                &file,
            )
            .py(py)?;
        }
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
    seed: i128,
    time_limit: Option<f64>,
    base: Option<&Bound<'_, PyAny>>,
    max_expansions: Option<i128>,
    options: Option<&Bound<'_, PyDict>>,
    validate: bool,
) -> PyResult<PyPlan> {
    let seed = seed_arg(py, "seed", seed)?;
    let max_expansions = count_opt(py, "max_expansions", max_expansions)?;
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
    let result = crate::interrupt::interruptible(py, &term.cancel, || {
        if validate {
            cage_core::planning::checked_plan(&sc, &set, &req, &term, false)
                .map(|c| (c.plan, c.report.map(|r| r.failures)))
        } else {
            cage_core::planning::plan(&sc, &set, &req, &term).map(|p| (p, None))
        }
    })?;
    let (p, failures) = result.py(py)?;
    let bounds = ValidationOptions::from(&opts);
    Ok(PyPlan {
        plan: p,
        scene: sc,
        grasps: Some(set),
        failures,
        bounds,
    })
}
