//! Python bindings of cage (module `cage._cage`, re-exported by the `cage` package).
//!
//! Inputs are copied out of numpy arrays into core types, the work runs with the GIL
//! released, results come back as new numpy arrays (structured results through
//! pythonize). Modules by role: `errors` (the exception tree), `convert` (arrays and
//! poses), `robot` (`RobotModel`, `IkResult`), `scene` (`Scene`), `grasps` (`GraspSet`),
//! `plan` (`Plan`, `plan`), `task` (`task`, `time_parameterize`), `sim` (`simulate`),
//! `experiment` (`experiment`, `place`, `run_shard`), `playback` (`motion`).

mod convert;
mod errors;
mod experiment;
mod grasps;
mod interrupt;
mod object;
mod plan;
mod playback;
mod progress;
mod robot;
mod scene;
mod seed;
mod sim;
mod task;

use crate::convert::ArrayArg2;
use crate::convert::pose_arg;
use crate::errors::EXCEPTIONS;
use crate::grasps::PyGraspSet;
use crate::robot::{PyIkResult, PyRobot};
use crate::scene::PyScene;
use pyo3::PyTypeInfo;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

/// Convert a 4x4 pose to (xyz, quaternion w, x, y, z) — the order cage uses everywhere.
#[pyfunction]
fn matrix_to_xyz_quat_wxyz(py: Python<'_>, m: ArrayArg2<'_>) -> PyResult<(Vec<f64>, Vec<f64>)> {
    let m = m.get(py, "m")?;
    let p = pose_arg(py, &m, "matrix")?;
    let t = p.translation.vector;
    Ok((vec![t.x, t.y, t.z], cage_core::math::quat_wxyz(&p).to_vec()))
}

#[pymodule]
fn _cage(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    let builtins = py.import("builtins")?;
    let base = PyException::type_object(py);
    let type_fn = builtins.getattr("type")?;
    let cage_error = type_fn.call1(("CageError", (base,), PyDict::new(py)))?;
    cage_error.setattr("__module__", "cage")?;
    cage_error.setattr(
        "__doc__",
        "Base class of every error cage raises for bad input.",
    )?;
    m.add("CageError", &cage_error)?;
    for (_, name, extra) in EXCEPTIONS {
        let bases = match extra {
            Some(b) => PyTuple::new(py, [cage_error.clone(), builtins.getattr(*b)?])?,
            None => PyTuple::new(py, [cage_error.clone()])?,
        };
        let cls = type_fn.call1((*name, bases, PyDict::new(py)))?;
        cls.setattr("__module__", "cage")?;
        m.add(*name, cls)?;
    }
    m.add_class::<PyRobot>()?;
    m.add_class::<PyScene>()?;
    m.add_class::<object::PyObjectModel>()?;
    m.add_class::<PyIkResult>()?;
    m.add_class::<PyGraspSet>()?;
    m.add_class::<plan::PyPlan>()?;
    m.add_function(wrap_pyfunction!(plan::plan, m)?)?;
    m.add_function(wrap_pyfunction!(task::task, m)?)?;
    m.add_function(wrap_pyfunction!(sim::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(task::time_parameterize, m)?)?;
    m.add_function(wrap_pyfunction!(experiment::experiment, m)?)?;
    m.add_function(wrap_pyfunction!(experiment::place, m)?)?;
    m.add_function(wrap_pyfunction!(experiment::run_shard, m)?)?;
    m.add_function(wrap_pyfunction!(playback::motion, m)?)?;
    m.add_function(wrap_pyfunction!(seed::seed, m)?)?;
    m.add_function(wrap_pyfunction!(matrix_to_xyz_quat_wxyz, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
