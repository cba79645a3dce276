//! `cage.simulate`: a plan (with its approach) or a trajectory played in physics, or the
//! base error a plan survives, open and closed loop.

use std::path::PathBuf;
use std::sync::Arc;

use cage_core::grasp::{GraspSet, NoProgress};
use cage_core::planning::{
    MotionFile, Plan, PlanRequest, PlannerKind, TaskSettings, Termination, smooth,
};
use cage_core::sim::study::{Offset, StudySettings, Subject, base_error as study};
use cage_core::sim::{SimSettings, plan_trajectory, simulate as run};
use numpy::IntoPyArray;
use numpy::ndarray::{Array1, Array2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{count, seed_arg, to_py};
use crate::errors::IntoPy;
use crate::errors::invalid;
use crate::grasps::PyGraspSet;
use crate::plan::{PyPlan, merge};
use crate::scene::PyScene;

/// Play a plan in physics. `plan` is a `cage.Plan`, the path of a plan or trajectory file,
/// or `None` (the scene is planned here with `planner` and `seed`, smoothed). The robot
/// really stands `offset` = (x, y, yaw) off the planned base (in its frame); `settings` is
/// a dict over the scene's `[sim]` (dt, gravity, damping, friction, effort, ...). Returns a
/// dict: `success`, `reason`, `final_rho`, `goal`, `max_lag`, `tracking_error`,
/// `peak_force`, `arm_force`, `max_penetration`, `duration`, `steps`, `seconds`, and
/// `trace` with numpy arrays `t` (n,), `rho_plan` and `rho` (n, k), `tracking` and `force`
/// (n,), `trajectory` (what was played: `t`, `q`, `qd`, `rho`, `passing` — the hand passes
/// the handle on the straight lines — and `joint_names`) and `base` (the true base, [x, y,
/// z, qw, qx, qy, qz]). With `base_error=True`, a list of studies instead (the plan, and beside a plan
/// made here the fixed-grasp plan; open loop, and closed loop when asked): `survived`
/// (largest error per direction), `bands` (draws and successes at ±1, ±2, ±5 cm, ±1°, ±3°),
/// `ladder`, `draws`, `replan_median`. A plan or file made for another scene (or for this
/// one before it changed) is refused unless `force`.
#[pyfunction]
#[pyo3(signature = (scene, plan=None, grasps=None, planner=None, seed=0, offset=None, settings=None, base_error=false, draws=100, closed_loop=false, noise=None, force=false))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn simulate<'py>(
    py: Python<'py>,
    scene: &PyScene,
    plan: Option<&Bound<'py, PyAny>>,
    grasps: Option<&PyGraspSet>,
    planner: Option<&str>,
    seed: i128,
    offset: Option<[f64; 3]>,
    settings: Option<&Bound<'py, PyDict>>,
    base_error: bool,
    draws: i128,
    closed_loop: bool,
    noise: Option<[f64; 2]>,
    force: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let (seed, draws) = (seed_arg(py, "seed", seed)?, count(py, "draws", draws)?);
    let sc = scene.scene.clone();
    let mut set: SimSettings = sc.sim.clone();
    if let Some(d) = settings {
        let mut v = serde_json::to_value(&set).expect("serializable");
        let add: serde_json::Value = pythonize::depythonize(d.as_any())
            .map_err(|e| invalid(py, "settings", e.to_string()))?;
        merge(&mut v, add);
        set = serde_json::from_value(v).map_err(|e| invalid(py, "settings", e.to_string()))?;
    }
    set.validate(&sc).py(py)?;
    let gs: Arc<GraspSet> = match grasps {
        Some(g) => Arc::new(g.set.clone()),
        None => Arc::new(py.detach(|| sc.grasp_set(0, false, &NoProgress)).py(py)?.0),
    };
    let input = match plan {
        None => None,
        Some(p) => {
            if let Ok(pp) = p.cast::<PyPlan>() {
                let plan = &pp.get().plan;
                if !force {
                    cage_core::planning::check_made_for(&plan.scene, "", &sc, "plan").py(py)?;
                }
                Some(MotionFile::Plan(plan.clone()))
            } else {
                let path: PathBuf = p.extract()?;
                Some(MotionFile::load_for(&sc, &path, force).py(py)?)
            }
        }
    };
    let kind = match planner {
        Some(p) => PlannerKind::parse(p).py(py)?,
        None => sc.planner.planner,
    };
    let plan_here = |k: PlannerKind| -> cage_core::Result<Option<Plan>> {
        let req = PlanRequest {
            planner: k,
            base: None,
            seed,
            settings: sc.planner.clone(),
        };
        let p = cage_core::planning::plan(&sc, &gs, &req, &Termination::new(None, None))?;
        if !p.status.is_solved() {
            return Ok(None);
        }
        Ok(Some(smooth(&sc, &gs, &p, &req)?.0))
    };
    let no_plan = |k: PlannerKind| {
        invalid(
            py,
            "plan",
            format!(
                "the {k} planner found no plan for `{}` to simulate",
                sc.name
            ),
        )
    };
    let task = TaskSettings::default();
    if base_error {
        let plans: Vec<Plan> = match input {
            Some(MotionFile::Plan(p)) => vec![p],
            Some(MotionFile::Trajectory(_)) => {
                return Err(invalid(
                    py,
                    "plan",
                    "base_error studies a plan (its approach and caging), not a trajectory".into(),
                ));
            }
            None => {
                let mut v = vec![
                    py.detach(|| plan_here(kind))
                        .py(py)?
                        .ok_or_else(|| no_plan(kind))?,
                ];
                if kind != PlannerKind::Fixed
                    && let Some(f) = py.detach(|| plan_here(PlannerKind::Fixed)).py(py)?
                {
                    v.push(f);
                }
                v
            }
        };
        let studies = py
            .detach(|| -> cage_core::Result<Vec<_>> {
                let mut out = Vec::new();
                for p in &plans {
                    let traj = plan_trajectory(&sc, &gs, p, &sc.planner, &task, &sc.limits)?;
                    let subject = Subject {
                        problem: &sc,
                        grasps: &gs,
                        plan: p,
                        trajectory: &traj,
                        planner: &sc.planner,
                        task: &task,
                        limits: &sc.limits,
                        sim: &set,
                    };
                    let loops: &[bool] = if closed_loop {
                        &[false, true]
                    } else {
                        &[false]
                    };
                    for &cl in loops {
                        let st = StudySettings {
                            draws,
                            seed,
                            closed_loop: cl,
                            noise: noise.unwrap_or([0.0, 0.0]),
                            ..StudySettings::default()
                        };
                        out.push(study(&subject, &st)?);
                    }
                }
                Ok(out)
            })
            .py(py)?;
        return to_py(py, &studies);
    }
    let (traj, base) = match input {
        Some(MotionFile::Trajectory(t)) => (t, sc.base_pose),
        Some(MotionFile::Plan(p)) => (
            py.detach(|| plan_trajectory(&sc, &gs, &p, &sc.planner, &task, &sc.limits))
                .py(py)?,
            p.base,
        ),
        None => {
            let p = py
                .detach(|| plan_here(kind))
                .py(py)?
                .ok_or_else(|| no_plan(kind))?;
            (
                py.detach(|| plan_trajectory(&sc, &gs, &p, &sc.planner, &task, &sc.limits))
                    .py(py)?,
                p.base,
            )
        }
    };
    let truth = match offset {
        Some([x, y, yaw]) => Offset { x, y, yaw }.apply(&base),
        None => base,
    };
    let o = py.detach(|| run(&sc, &traj, &truth, &set)).py(py)?;
    let trace = o.trace.clone();
    let d = to_py(py, &o)?;
    let d = d.cast_into::<PyDict>()?;
    let rows = |v: &[Vec<f64>]| {
        let c = v.first().map_or(0, |r| r.len());
        Array2::from_shape_fn((v.len(), c), |(i, j)| v[i][j])
    };
    let t = PyDict::new(py);
    t.set_item("t", Array1::from(trace.t).into_pyarray(py))?;
    t.set_item("rho_plan", rows(&trace.rho_plan).into_pyarray(py))?;
    t.set_item("rho", rows(&trace.rho).into_pyarray(py))?;
    t.set_item("tracking", Array1::from(trace.tracking).into_pyarray(py))?;
    t.set_item("force", Array1::from(trace.force).into_pyarray(py))?;
    d.set_item("trace", t)?;
    // The trajectory played (what a second engine needs to play the same thing).
    let tr = PyDict::new(py);
    let smp = &traj.samples;
    tr.set_item(
        "t",
        Array1::from_iter(smp.iter().map(|x| x.t)).into_pyarray(py),
    )?;
    let q: Vec<Vec<f64>> = smp.iter().map(|x| x.q.clone()).collect();
    let qd: Vec<Vec<f64>> = smp.iter().map(|x| x.qd.clone()).collect();
    let rho: Vec<Vec<f64>> = smp.iter().map(|x| x.rho.clone()).collect();
    tr.set_item("q", rows(&q).into_pyarray(py))?;
    tr.set_item("qd", rows(&qd).into_pyarray(py))?;
    tr.set_item("rho", rows(&rho).into_pyarray(py))?;
    tr.set_item(
        "hand",
        Array1::from_iter(smp.iter().map(|x| x.hand)).into_pyarray(py),
    )?;
    tr.set_item("hand_q", rows(&traj.hand_q).into_pyarray(py))?;
    tr.set_item("hand_joint_names", traj.hand_joint_names.clone())?;
    tr.set_item("joint_names", traj.joint_names.clone())?;
    d.set_item("trajectory", tr)?;
    let b = truth.translation.vector;
    let qw = truth.rotation.quaternion();
    d.set_item("base", [b.x, b.y, b.z, qw.w, qw.i, qw.j, qw.k])?;
    Ok(d.into_any())
}
