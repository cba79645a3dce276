//! `cage.task`: the whole task from the robot's configuration (free motion, approach, the
//! caging plan, retreat, free motion), validated.

use std::sync::Arc;

use cage_core::grasp::{GraspSet, NoProgress};
use cage_core::planning::{
    End, PlanRequest, PlannerKind, TaskRequest, TaskSettings, Termination, checked_task,
};
use numpy::IntoPyArray;
use numpy::ndarray::Array2;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::base_arg;
use crate::convert::{ArrayArg1, ArrayArg2};
use crate::convert::{count, seed_arg, to_py, vec_arg};
use crate::errors::{IntoPy, exception_for};
use crate::grasps::PyGraspSet;
use crate::scene::PyScene;

fn rows(v: &[Vec<f64>]) -> Array2<f64> {
    let c = v.first().map_or(0, |r| r.len());
    Array2::from_shape_fn((v.len(), c), |(i, j)| v[i][j])
}

/// Plan the whole task from `q_start` (the robot's configuration now; default home): the
/// `stages` (a list of dicts as in the scene's `[[stages]]`; default the scene's, else one
/// `open`), each caging stage by free motion to a pre-grasp pose, the straight approach,
/// the caging plan (smoothed unless `smooth=False`) and the retreat; then with `end`
/// ("home" or a configuration) free motion there. Runs with the GIL released. Returns a
/// dict: `status`, `reason`, `valid`, `failures`, `seconds`, `base` (4x4), `stages` (names), `smoothing`
/// (per caging stage: switches and path length before/after), `segments`, each `{stage,
/// kind, item, held (the item in the hand, or None), q (n, dof), rho (n, k), grasp (n,)
/// with -1 off the handle, hand (n,) openings}`, and `clearances`, one per segment:
/// `{promised: {full, ends} (m: the gap a free motion keeps, 0 for the other kinds),
/// least: {distance, link, other, waypoint} or None}` (the scene's `[collision]
/// clearance`). With `period` (s), also `trajectory`: the task timed under the
/// scene's `[limits]` (TOPP-RA) and sampled, `{t, q, qd, qdd, rho, segment, stage, grasp,
/// held (-1: none), hand (the opening), hand_q (N, hand joints), hand_joint_names,
/// gripper (commands), valid, failures}`; with `ros2` (a .yaml path) the timed task is
/// also written there as the arm's FollowJointTrajectory goal, and the hand's beside it
/// (NAME.hand.yaml), when everything validated (`ros2_files` names what was written).
#[pyfunction]
#[pyo3(signature = (scene, q_start=None, grasps=None, end=None, stages=None, planner=None, seed=0, time_limit=None, base=None, smooth=true, period=None, ros2=None))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn task<'py>(
    py: Python<'py>,
    scene: &PyScene,
    q_start: Option<ArrayArg1<'_>>,
    grasps: Option<&PyGraspSet>,
    end: Option<Bound<'py, PyAny>>,
    stages: Option<Bound<'py, PyAny>>,
    planner: Option<&str>,
    seed: i128,
    time_limit: Option<f64>,
    base: Option<&Bound<'_, PyAny>>,
    smooth: bool,
    period: Option<f64>,
    ros2: Option<std::path::PathBuf>,
) -> PyResult<Bound<'py, PyDict>> {
    let q_start = q_start.map(|a| a.get(py, "q_start")).transpose()?;
    let seed = seed_arg(py, "seed", seed)?;
    if let Some(p) = &ros2
        && !matches!(p.extension().and_then(|e| e.to_str()), Some("yaml" | "yml"))
    {
        return Err(pyo3::exceptions::PyValueError::new_err(format!(
            "ros2={}: the ROS 2 file must end in .yaml or .yml",
            p.display()
        )));
    }
    let period = period.or_else(|| ros2.as_ref().map(|_| 0.004));
    let sc = scene.scene.clone();
    let mut settings = sc.planner.clone();
    if let Some(t) = time_limit {
        cage_core::error::check_range("<argument>", "time_limit", t, 0.0, 1e6).py(py)?;
        settings.time_limit = t;
    }
    let kind = match planner {
        Some(p) => PlannerKind::parse(p).py(py)?,
        None => settings.planner,
    };
    let end = match end {
        None => End::Stay,
        Some(e) => match e.extract::<String>() {
            Ok(s) if s.eq_ignore_ascii_case("home") => End::Home,
            Ok(s) if s.eq_ignore_ascii_case("stay") => End::Stay,
            Ok(other) => {
                return Err(exception_for(
                    py,
                    &cage_core::Error::Invalid {
                        what: "end".into(),
                        message: format!("`{other}`: expected `home`, `stay` or a configuration"),
                    },
                ));
            }
            Err(_) => End::At(e.extract::<Vec<f64>>()?),
        },
    };
    let base = base.map(|b| base_arg(py, &sc, b)).transpose()?;
    let q0 = q_start.map_or_else(|| sc.home.clone(), |q| vec_arg(&q));
    let stages = match stages {
        None => sc.stages.clone(),
        Some(v) => {
            let specs: Vec<cage_core::scene::StageSpec> =
                pythonize::depythonize(&v).map_err(|e| {
                    exception_for(
                        py,
                        &cage_core::Error::Invalid {
                            what: "stages".into(),
                            message: format!("expected a list of stage dicts: {e}"),
                        },
                    )
                })?;
            specs
                .iter()
                .enumerate()
                .map(|(k, st)| st.to_stage("<stages>", k, &sc))
                .collect::<cage_core::Result<Vec<_>>>()
                .py(py)?
        }
    };
    let set: Arc<GraspSet> = match grasps {
        Some(g) => Arc::new(g.set.clone()),
        // A task that cages nothing (only move, carry, release) grows no grasp set.
        None if !cage_core::planning::needs_grasps(&stages) => Arc::new(GraspSet::none(&sc)),
        None => Arc::new(py.detach(|| sc.grasp_set(0, false, &NoProgress)).py(py)?.0),
    };
    let req = TaskRequest {
        plan: PlanRequest {
            planner: kind,
            base,
            seed,
            settings,
        },
        q_start: Some(q0.clone()),
        stages,
        end,
        settings: TaskSettings {
            smooth,
            ..TaskSettings::default()
        },
    };
    let timing = period.map(|p| cage_core::planning::TrajectorySettings {
        period: p,
        ..sc.limits.clone()
    });
    let (checked, files) = py
        .detach(|| -> cage_core::Result<_> {
            let c = checked_task(
                &sc,
                &set,
                &req,
                timing.as_ref(),
                &Termination::new(None, None),
            )?;
            let files = match (&ros2, &c.trajectory) {
                (Some(path), Some((traj, _))) if c.succeeded() => {
                    cage_core::planning::save_ros2(traj, path)?
                }
                _ => Vec::new(),
            };
            Ok((c, files))
        })
        .py(py)?;
    let t = &checked.task;
    let report = checked.report.clone();
    let timed = checked
        .trajectory
        .as_ref()
        .map(|(traj, r)| (traj, r, files));
    let d = PyDict::new(py);
    d.set_item("status", t.status.name())?;
    d.set_item("reason", t.status.reason())?;
    d.set_item("valid", report.as_ref().map(|r| r.is_valid()))?;
    d.set_item(
        "failures",
        to_py(py, &report.map(|r| r.failures).unwrap_or_default())?,
    )?;
    d.set_item("seconds", t.seconds)?;
    d.set_item(
        "base",
        crate::convert::matrix_array(&t.base).into_pyarray(py),
    )?;
    d.set_item("smoothing", to_py(py, &t.smoothing)?)?;
    let names: Vec<&str> = t.stages.iter().map(|s| s.name.as_str()).collect();
    d.set_item("stages", names)?;
    let segs = pyo3::types::PyList::empty(py);
    for s in &t.segments {
        let e = PyDict::new(py);
        e.set_item("stage", s.stage)?;
        e.set_item("kind", to_py(py, &s.kind)?)?;
        e.set_item("item", s.item)?;
        e.set_item("held", s.held())?;
        e.set_item("q", rows(&s.q).into_pyarray(py))?;
        e.set_item("rho", rows(&s.rho).into_pyarray(py))?;
        let g: Vec<i64> = s.grasp.iter().map(|g| g.map_or(-1, |x| x as i64)).collect();
        e.set_item("grasp", numpy::ndarray::Array1::from(g).into_pyarray(py))?;
        e.set_item(
            "hand",
            numpy::ndarray::Array1::from(s.hand.clone()).into_pyarray(py),
        )?;
        segs.append(e)?;
    }
    d.set_item("segments", segs)?;
    d.set_item("clearances", to_py(py, &checked.clearances)?)?;
    if let Some((traj, r, files)) = timed {
        let e = PyDict::new(py);
        let col = |f: &dyn Fn(&cage_core::planning::TrajectorySample) -> Vec<f64>| {
            rows(&traj.samples.iter().map(f).collect::<Vec<_>>())
        };
        let times: Vec<f64> = traj.samples.iter().map(|s| s.t).collect();
        e.set_item("t", numpy::ndarray::Array1::from(times).into_pyarray(py))?;
        e.set_item("q", col(&|s| s.q.clone()).into_pyarray(py))?;
        e.set_item("qd", col(&|s| s.qd.clone()).into_pyarray(py))?;
        e.set_item("qdd", col(&|s| s.qdd.clone()).into_pyarray(py))?;
        e.set_item("rho", col(&|s| s.rho.clone()).into_pyarray(py))?;
        let stage: Vec<i64> = traj.samples.iter().map(|s| s.stage as i64).collect();
        e.set_item(
            "stage",
            numpy::ndarray::Array1::from(stage).into_pyarray(py),
        )?;
        let seg: Vec<i64> = traj.samples.iter().map(|s| s.segment as i64).collect();
        e.set_item(
            "segment",
            numpy::ndarray::Array1::from(seg).into_pyarray(py),
        )?;
        let g: Vec<i64> = traj
            .samples
            .iter()
            .map(|s| s.grasp.map_or(-1, |x| x as i64))
            .collect();
        e.set_item("grasp", numpy::ndarray::Array1::from(g).into_pyarray(py))?;
        let held: Vec<i64> = traj
            .samples
            .iter()
            .map(|s| s.held().map_or(-1, |x| x as i64))
            .collect();
        e.set_item("held", numpy::ndarray::Array1::from(held).into_pyarray(py))?;
        let hand: Vec<f64> = traj.samples.iter().map(|s| s.hand).collect();
        e.set_item("hand", numpy::ndarray::Array1::from(hand).into_pyarray(py))?;
        e.set_item("hand_q", rows(&traj.hand_q).into_pyarray(py))?;
        e.set_item("hand_joint_names", traj.hand_joint_names.clone())?;
        e.set_item("gripper", to_py(py, &traj.gripper())?)?;
        e.set_item("valid", r.is_valid())?;
        e.set_item("ros2_files", files)?;
        e.set_item("failures", to_py(py, &r.failures)?)?;
        e.set_item(
            "velocity_limits",
            numpy::ndarray::Array1::from(traj.velocity.clone()).into_pyarray(py),
        )?;
        e.set_item("acceleration_limit", traj.acceleration)?;
        d.set_item("trajectory", e)?;
    }
    Ok(d)
}

/// Time-optimal parameterization (TOPP-RA) of a joint path: the clamped cubic spline through
/// `waypoints` (n, dof) at path parameters `ss` (default: cumulative distance), from rest to
/// rest under symmetric `velocity` and `acceleration` limits (dof,), on a uniform grid of
/// `intervals`. Returns a dict: `duration`, `grid`, `x` (ṡ² at the grid points), `t` (their
/// times) and samples every `period` s: `times`, `q`, `qd`, `qdd` (N, dof).
#[pyfunction]
#[pyo3(signature = (waypoints, velocity, acceleration, ss=None, intervals=200, period=0.004))]
pub(crate) fn time_parameterize<'py>(
    py: Python<'py>,
    waypoints: ArrayArg2<'_>,
    velocity: Vec<f64>,
    acceleration: Vec<f64>,
    ss: Option<Vec<f64>>,
    intervals: i128,
    period: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let waypoints = waypoints.get(py, "waypoints")?;
    let intervals = count(py, "intervals", intervals)?;
    let w = waypoints.as_array();
    let q: Vec<Vec<f64>> = w.rows().into_iter().map(|r| r.to_vec()).collect();
    cage_core::error::check_range("<argument>", "period", period, 1e-5, 10.0).py(py)?;
    let limits = cage_core::planning::Limits {
        velocity,
        acceleration,
    };
    let (spline, timing) = py
        .detach(|| -> cage_core::Result<_> {
            let sp = cage_core::planning::Spline::new(&q, ss.as_deref())?;
            let t = cage_core::planning::parameterize(&sp, &limits, intervals)?;
            Ok((sp, t))
        })
        .py(py)?;
    let samples = timing.sample(&spline, period);
    let d = PyDict::new(py);
    d.set_item("duration", timing.duration())?;
    d.set_item(
        "grid",
        numpy::ndarray::Array1::from(timing.grid.clone()).into_pyarray(py),
    )?;
    d.set_item(
        "x",
        numpy::ndarray::Array1::from(timing.x.clone()).into_pyarray(py),
    )?;
    d.set_item(
        "t",
        numpy::ndarray::Array1::from(timing.t.clone()).into_pyarray(py),
    )?;
    let times: Vec<f64> = samples.iter().map(|s| s.t).collect();
    let take = |k: usize| -> Vec<Vec<f64>> {
        samples
            .iter()
            .map(|s| match k {
                0 => s.q.clone(),
                1 => s.qd.clone(),
                _ => s.qdd.clone(),
            })
            .collect()
    };
    d.set_item(
        "times",
        numpy::ndarray::Array1::from(times).into_pyarray(py),
    )?;
    d.set_item("q", rows(&take(0)).into_pyarray(py))?;
    d.set_item("qd", rows(&take(1)).into_pyarray(py))?;
    d.set_item("qdd", rows(&take(2)).into_pyarray(py))?;
    Ok(d)
}
