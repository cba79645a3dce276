//! Motion to play back (the viewer and recordings): a plan, a trajectory or a whole task
//! as times, arm and object configurations and the base, and every collision shape's pose
//! along it.
//!
//! Entry points: [`motion`] (`cage._cage.motion`), `Scene.shape_poses` (in `scene`).

use std::path::PathBuf;

use cage_core::planning::{MotionFile, Plan, Trajectory};
use numpy::IntoPyArray;
use numpy::ndarray::{Array1, Array2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::matrix_array;
use crate::errors::IntoPy;
use crate::errors::invalid;
use crate::plan::PyPlan;
use crate::scene::PyScene;

/// Seconds between the steps of a plan, which has no timing of its own, when played back.
const PLAN_STEP_SECONDS: f64 = 0.05;

/// Sets `t` (the steps `PLAN_STEP_SECONDS` apart), `q` (n, dof), `rho` (n, k), `grasp` and
/// `held` from per-step rows of equal length.
fn set_steps(
    py: Python<'_>,
    d: &Bound<'_, PyDict>,
    q: &[&[f64]],
    rho: &[&[f64]],
    grasp: Vec<i64>,
    held: Vec<i64>,
) -> PyResult<()> {
    let n = q.len();
    let dof = q.first().map_or(0, |r| r.len());
    let k = rho.first().map_or(0, |r| r.len());
    d.set_item(
        "t",
        Array1::from_shape_fn(n, |i| i as f64 * PLAN_STEP_SECONDS).into_pyarray(py),
    )?;
    d.set_item(
        "q",
        Array2::from_shape_fn((n, dof), |(i, j)| q[i][j]).into_pyarray(py),
    )?;
    d.set_item(
        "rho",
        Array2::from_shape_fn((n, k), |(i, j)| rho[i][j]).into_pyarray(py),
    )?;
    d.set_item("grasp", Array1::from(grasp).into_pyarray(py))?;
    d.set_item("held", Array1::from(held).into_pyarray(py))?;
    Ok(())
}

/// `motion` of a plan: its steps, `PLAN_STEP_SECONDS` apart, at its own base.
fn from_plan<'py>(py: Python<'py>, p: &Plan) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("kind", "plan")?;
    let q: Vec<&[f64]> = p.steps.iter().map(|s| s.q.as_slice()).collect();
    let rho: Vec<&[f64]> = p.steps.iter().map(|s| s.rho.as_slice()).collect();
    let grasp = p.steps.iter().map(|s| s.grasp as i64).collect();
    set_steps(py, &d, &q, &rho, grasp, vec![-1; p.steps.len()])?;
    d.set_item("base", matrix_array(&p.base).into_pyarray(py))?;
    Ok(d)
}

/// `motion` of a trajectory: its samples, at the scene's nominal base.
fn from_trajectory<'py>(
    py: Python<'py>,
    scene: &PyScene,
    t: &Trajectory,
) -> PyResult<Bound<'py, PyDict>> {
    let s = &t.samples;
    let n = s.len();
    let dof = s.first().map_or(0, |x| x.q.len());
    let k = s.first().map_or(0, |x| x.rho.len());
    let d = PyDict::new(py);
    d.set_item("kind", "trajectory")?;
    d.set_item(
        "t",
        Array1::from_iter(s.iter().map(|x| x.t)).into_pyarray(py),
    )?;
    d.set_item(
        "q",
        Array2::from_shape_fn((n, dof), |(i, j)| s[i].q[j]).into_pyarray(py),
    )?;
    d.set_item(
        "rho",
        Array2::from_shape_fn((n, k), |(i, j)| s[i].rho[j]).into_pyarray(py),
    )?;
    d.set_item(
        "grasp",
        Array1::from_iter(s.iter().map(|x| x.grasp.map_or(-1, |g| g as i64))).into_pyarray(py),
    )?;
    d.set_item(
        "held",
        Array1::from_iter(s.iter().map(|x| x.held().map_or(-1, |g| g as i64))).into_pyarray(py),
    )?;
    d.set_item(
        "base",
        matrix_array(&scene.scene.base_pose).into_pyarray(py),
    )?;
    Ok(d)
}

/// What to play back, as a dict: `kind` ("plan", "trajectory" or "task"), `t` (n,) seconds,
/// `q` (n, dof), `rho` (n, k), `grasp` (n,) (-1 off the handle), `held` (n,) (the item in
/// the hand, -1 none), `base` (4x4) and `item_poses` (n, items, 4, 4): where the scene's
/// items are, picked up and put down as the motion holds them. `plan`
/// is a `cage.Plan` (steps 0.05 s apart, at its own base), None (the scene standing still: home,
/// the object at its start, the nominal base), the dict `cage.task` returns
/// (its timed trajectory, or without `period` its segments' waypoints 0.05 s apart, at its
/// base), or the path of a plan file or a trajectory file
/// (`cage plan --trajectory`; at the scene's nominal base). Every configuration is checked
/// against the scene (joint count, limits of the object). A file made for another scene
/// (or for this one before it changed) is refused unless `force`.
#[pyfunction]
#[pyo3(signature = (scene, plan=None, force=false))]
pub(crate) fn motion<'py>(
    py: Python<'py>,
    scene: &PyScene,
    plan: Option<&Bound<'py, PyAny>>,
    force: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let Some(plan) = plan else {
        let sc = &scene.scene;
        let d = PyDict::new(py);
        d.set_item("kind", "scene")?;
        d.set_item("t", Array1::from_elem(1, 0.0).into_pyarray(py))?;
        d.set_item(
            "q",
            Array2::from_shape_fn((1, sc.home.len()), |(_, j)| sc.home[j]).into_pyarray(py),
        )?;
        d.set_item(
            "rho",
            Array2::from_shape_fn((1, sc.start.len()), |(_, j)| sc.start[j]).into_pyarray(py),
        )?;
        d.set_item("grasp", Array1::from_elem(1, -1i64).into_pyarray(py))?;
        d.set_item("held", Array1::from_elem(1, -1i64).into_pyarray(py))?;
        d.set_item("base", matrix_array(&sc.base_pose).into_pyarray(py))?;
        add_item_poses(py, scene, &d)?;
        return Ok(d);
    };
    let d = if let Ok(p) = plan.cast::<PyPlan>() {
        from_plan(py, &p.get().plan)?
    } else if let Ok(task) = plan.cast::<PyDict>() {
        let d = PyDict::new(py);
        d.set_item("kind", "task")?;
        if let Some(traj) = task.get_item("trajectory")? {
            for key in ["t", "q", "rho", "grasp", "held"] {
                let v = traj.get_item(key).map_err(|_| {
                    invalid(py, "plan", format!("the task's trajectory has no `{key}`"))
                })?;
                d.set_item(key, v)?;
            }
        } else if let Some(segs) = task.get_item("segments")? {
            // An untimed task: its segments' waypoints one after another.
            let (mut q, mut rho, mut grasp, mut held) =
                (Vec::new(), Vec::new(), Vec::new(), Vec::new());
            for (i, seg) in segs.try_iter()?.enumerate() {
                let seg = seg?;
                let field = |key: &str| -> PyResult<Bound<'py, PyAny>> {
                    seg.get_item(key).map_err(|_| {
                        invalid(py, "plan", format!("the task's segment {i} has no `{key}`"))
                    })
                };
                let sq: numpy::PyReadonlyArray2<'_, f64> = field("q")?.extract()?;
                let sr: numpy::PyReadonlyArray2<'_, f64> = field("rho")?.extract()?;
                let sg: numpy::PyReadonlyArray1<'_, i64> = field("grasp")?.extract()?;
                q.extend(sq.as_array().rows().into_iter().map(|r| r.to_vec()));
                rho.extend(sr.as_array().rows().into_iter().map(|r| r.to_vec()));
                grasp.extend(sg.as_array().iter().copied());
                let h: Option<i64> = field("held")?.extract()?;
                held.extend(std::iter::repeat_n(h.unwrap_or(-1), sg.as_array().len()));
            }
            let n = q.len();
            let dof = q.first().map_or(0, |r| r.len());
            let k = rho.first().map_or(0, |r| r.len());
            if rho.len() != n
                || grasp.len() != n
                || q.iter().any(|r| r.len() != dof)
                || rho.iter().any(|r| r.len() != k)
            {
                return Err(invalid(
                    py,
                    "plan",
                    "the task's segments have rows of different lengths".into(),
                ));
            }
            let q: Vec<&[f64]> = q.iter().map(Vec::as_slice).collect();
            let rho: Vec<&[f64]> = rho.iter().map(Vec::as_slice).collect();
            set_steps(py, &d, &q, &rho, grasp, held)?;
        } else {
            return Err(invalid(
                py,
                "plan",
                "a dict without `trajectory` or `segments`: pass what cage.task returns, a cage.Plan or a file".into(),
            ));
        }
        let base = match task.get_item("base")? {
            Some(b) => b,
            None => matrix_array(&scene.scene.base_pose)
                .into_pyarray(py)
                .into_any(),
        };
        d.set_item("base", base)?;
        d
    } else {
        let path: PathBuf = plan.extract().map_err(|_| {
            invalid(
                py,
                "plan",
                format!(
                    "expected a cage.Plan, the dict cage.task returns, or a file path; got {}",
                    plan.get_type()
                        .name()
                        .map(|n| n.to_string())
                        .unwrap_or_default()
                ),
            )
        })?;
        match MotionFile::load_for(&scene.scene, &path, force).py(py)? {
            MotionFile::Trajectory(t) => from_trajectory(py, scene, &t)?,
            MotionFile::Plan(p) => from_plan(py, &p)?,
        }
    };
    check_against_scene(py, scene, &d)?;
    add_item_poses(py, scene, &d)?;
    Ok(d)
}

/// `item_poses` (n, items, 4, 4): where the scene's items are along the motion, the held
/// one in the hand (an empty second axis for a scene without items).
fn add_item_poses(py: Python<'_>, scene: &PyScene, d: &Bound<'_, PyDict>) -> PyResult<()> {
    let sc = &scene.scene;
    let q: numpy::PyReadonlyArray2<'_, f64> = field(py, d, "q")?;
    let held: numpy::PyReadonlyArray1<'_, i64> = field(py, d, "held")?;
    let base: numpy::PyReadonlyArray2<'_, f64> = field(py, d, "base")?;
    let base = crate::convert::pose_arg(py, &base, "base")?;
    let qs: Vec<Vec<f64>> = q
        .as_array()
        .rows()
        .into_iter()
        .map(|r| r.to_vec())
        .collect();
    let held: Vec<Option<usize>> = held
        .as_array()
        .iter()
        .map(|&h| usize::try_from(h).ok())
        .collect();
    let n = qs.len();
    let m = sc.items.len();
    let mut out = numpy::ndarray::Array4::<f64>::zeros((n, m, 4, 4));
    if m > 0 {
        let poses = py
            .detach(|| cage_core::planning::item_poses(sc, &base, &qs, &held))
            .py(py)?;
        for (i, row) in poses.iter().enumerate() {
            for (j, p) in row.iter().enumerate() {
                out.slice_mut(numpy::ndarray::s![i, j, .., ..])
                    .assign(&matrix_array(p));
            }
        }
    }
    d.set_item("item_poses", out.into_pyarray(py))?;
    Ok(())
}

/// Field `key` of a motion dict as `T`, or an error naming the field.
fn field<'py, T>(py: Python<'py>, d: &Bound<'py, PyDict>, key: &str) -> PyResult<T>
where
    T: for<'a> FromPyObject<'a, 'py, Error: Into<PyErr>>,
{
    let v = d
        .get_item(key)?
        .ok_or_else(|| invalid(py, "plan", format!("no `{key}`")))?;
    v.extract()
        .map_err(|e| invalid(py, "plan", format!("{key}: {}", Into::<PyErr>::into(e))))
}

/// Refuses motion made for another robot or object (joint counts), or outside the limits.
fn check_against_scene(py: Python<'_>, scene: &PyScene, d: &Bound<'_, PyDict>) -> PyResult<()> {
    let sc = &scene.scene;
    let q: numpy::PyReadonlyArray2<'_, f64> = field(py, d, "q")?;
    let rho: numpy::PyReadonlyArray2<'_, f64> = field(py, d, "rho")?;
    let (q, rho) = (q.as_array(), rho.as_array());
    if q.nrows() != rho.nrows() || q.nrows() == 0 {
        return Err(invalid(
            py,
            "plan",
            format!(
                "{} arm and {} object configurations; expected the same number, at least one",
                q.nrows(),
                rho.nrows()
            ),
        ));
    }
    for i in 0..q.nrows() {
        let qi: Vec<f64> = q.row(i).to_vec();
        sc.robot
            .tree
            .check_q(&qi, &format!("plan step {i}: q"))
            .py(py)?;
        let ri: Vec<f64> = rho.row(i).to_vec();
        sc.object
            .check_rho(&ri, &format!("plan step {i}: rho"))
            .py(py)?;
    }
    Ok(())
}
