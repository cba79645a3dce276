//! `cage.seed`: seed grasps proposed from the hand and handle geometry (`cage seed`).
//!
//! Entry point: [`seed`].

use cage_core::seed::SeedOptions;
use numpy::IntoPyArray;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::convert::{count, matrix_array, seed_arg};
use crate::errors::IntoPy;
use crate::scene::PyScene;

/// Propose seed grasps around the scene's handle, best first (the module `cage.seed`'s
/// method: hand poses around the handle backed off to collision-free, caging at the task's
/// start, middle, waypoints and goal, robust, reachable at the start from the nominal base;
/// with `[robot] preshape_range`, also at `preshapes` hand openings across it). Returns a
/// dict: `candidates` (dicts with `grasp`, the 4x4 tip pose in the handle frame for
/// `[seed_grasp]` or `GraspSet.generate`; `coverage`, the share of task levels where it is
/// reachable collision-free; `robust`, the jittered copies of 24 that cage; `offset`, m from
/// the handle's centre; `preshape`, the range's joints' values it was found at, a dict) and
/// the counts `tried`, `backed_off`, `caged`, `robust`, `enterable`, `reachable`.
/// The GIL is released while it runs.
#[pyfunction]
#[pyo3(signature = (scene, top=5, seed=0, preshapes=4))]
pub(crate) fn seed<'py>(
    py: Python<'py>,
    scene: &PyScene,
    top: i128,
    seed: i128,
    preshapes: i128,
) -> PyResult<Bound<'py, PyDict>> {
    let (top, preshapes) = (count(py, "top", top)?, count(py, "preshapes", preshapes)?);
    let seed = seed_arg(py, "seed", seed)?;
    let sc = scene.scene.clone();
    let opts = SeedOptions {
        top,
        seed,
        preshapes,
        ..SeedOptions::default()
    };
    let p = py.detach(|| sc.propose_seeds(&opts)).py(py)?;
    let out = PyDict::new(py);
    let list = PyList::empty(py);
    for c in &p.candidates {
        let d = PyDict::new(py);
        d.set_item("grasp", matrix_array(&c.grasp).into_pyarray(py))?;
        d.set_item("coverage", c.coverage)?;
        d.set_item("robust", c.robust)?;
        d.set_item("offset", c.offset)?;
        let pre = PyDict::new(py);
        for (k, v) in &c.preshape {
            pre.set_item(k, v)?;
        }
        d.set_item("preshape", pre)?;
        list.append(d)?;
    }
    out.set_item("candidates", list)?;
    for (k, v) in [
        ("tried", p.tried),
        ("backed_off", p.backed_off),
        ("caged", p.caged),
        ("robust", p.robust),
        ("enterable", p.enterable),
        ("reachable", p.reachable),
    ] {
        out.set_item(k, v)?;
    }
    Ok(out)
}
