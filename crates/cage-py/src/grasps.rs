//! `cage.GraspSet`: generation, files, the caging tests on one grasp.

use std::path::PathBuf;
use std::sync::Arc;

use crate::convert::{count_opt, matrix_array, seed_arg, to_py};
use crate::errors::IntoPy;
use crate::scene::PyScene;
use cage_core::grasp::{GraspSet, NoProgress};
use cage_core::scene::Scene;
use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3};
use pyo3::exceptions::PyException;
use pyo3::prelude::*;

/// A grasp set: hand (tip-frame) poses in the handle frame, and which are contact grasps.
#[pyclass(name = "GraspSet", module = "cage", frozen)]
pub(crate) struct PyGraspSet {
    pub(crate) set: GraspSet,
    pub(crate) scene: Arc<Scene>,
}

#[pymethods]
impl PyGraspSet {
    /// Grow the scene's grasp set from its seed grasp (GIL released; `threads` workers, default
    /// all cores). The same seed gives the same set whatever the thread count. `progress`:
    /// a tqdm bar or a line on stderr (default: on a terminal or in a notebook).
    #[staticmethod]
    #[pyo3(signature = (scene, seed=0, size=None, contact_size=None, threads=None, progress=None))]
    fn generate(
        py: Python<'_>,
        scene: &PyScene,
        seed: i128,
        size: Option<i128>,
        contact_size: Option<i128>,
        threads: Option<i128>,
        progress: Option<bool>,
    ) -> PyResult<Self> {
        let seed = seed_arg(py, "seed", seed)?;
        let (size, contact_size) = (
            count_opt(py, "size", size)?,
            count_opt(py, "contact_size", contact_size)?,
        );
        let threads = count_opt(py, "threads", threads)?;
        let sc = scene.scene.clone();
        let mut opts = sc.grasps.clone();
        if let Some(n) = size {
            opts.size = n;
        }
        if let Some(n) = contact_size {
            opts.contact_size = n;
        }
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads.unwrap_or(0))
            .build()
            .map_err(|e| PyException::new_err(e.to_string()))?;
        let shown = crate::progress::progress_arg(py, "GraspSet.generate", progress)?;
        let shown_ref: &dyn cage_core::grasp::Progress = shown.as_ref().map_or(&NoProgress, |p| p);
        let made = py.detach(|| {
            pool.install(|| GraspSet::generate(&sc, &sc.seed_grasp, &opts, seed, shown_ref))
        });
        if let Some(p) = &shown {
            p.close(py);
        }
        let set = made.py(py)?;
        Ok(PyGraspSet { set, scene: sc })
    }

    /// Read a grasp file made for this scene's geometry (refused otherwise, with the reason).
    #[staticmethod]
    fn load(py: Python<'_>, scene: &PyScene, path: PathBuf) -> PyResult<Self> {
        let set = GraspSet::load(&scene.scene, &path).py(py)?;
        Ok(PyGraspSet {
            set,
            scene: scene.scene.clone(),
        })
    }

    /// The set as the text `save` writes (to send it to another process).
    fn to_json(&self) -> String {
        self.set.to_json(&self.scene)
    }

    /// A set from `to_json`'s text, refused when made for other geometry than `scene`'s.
    #[staticmethod]
    fn from_json(py: Python<'_>, scene: &PyScene, text: &str) -> PyResult<Self> {
        let set = GraspSet::from_json(&scene.scene, text, "<grasp set text>").py(py)?;
        Ok(PyGraspSet {
            set,
            scene: scene.scene.clone(),
        })
    }

    /// Write the set (versioned JSON, quaternions w, x, y, z).
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        self.set.save(&self.scene, &path).py(py)
    }

    /// The grasps as an (N, 4, 4) array of tip poses in the handle frame.
    #[getter]
    fn poses<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray3<f64>> {
        let n = self.set.grasps.len();
        let mut out = Array3::zeros((n, 4, 4));
        for (i, g) in self.set.grasps.iter().enumerate() {
            out.slice_mut(numpy::ndarray::s![i, .., ..])
                .assign(&matrix_array(g));
        }
        out.into_pyarray(py)
    }

    /// Indices of the contact grasps.
    #[getter]
    fn contact<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        Array1::from(
            self.set
                .contact
                .iter()
                .map(|&i| i as i64)
                .collect::<Vec<_>>(),
        )
        .into_pyarray(py)
    }

    /// Counts from generation (explored, caging, robust_tested, robust, contact_candidates, kept, contact).
    #[getter]
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.set.stats)
    }

    #[getter]
    fn seed(&self) -> u64 {
        self.set.seed
    }

    /// The object configurations the trees were grown at, as a (C, k) array.
    #[getter]
    fn configurations<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let c = &self.set.configurations;
        let k = c.first().map(|r| r.len()).unwrap_or(0);
        Array2::from_shape_fn((c.len(), k), |(i, j)| c[i][j]).into_pyarray(py)
    }

    /// Per grasp, (configuration index, node index) where it was grown: an (N, 2) array.
    #[getter]
    fn origins<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<i64>> {
        let o = &self.set.origins;
        Array2::from_shape_fn((o.len(), 2), |(i, j)| {
            if j == 0 { o[i].0 as i64 } else { o[i].1 as i64 }
        })
        .into_pyarray(py)
    }

    fn __len__(&self) -> usize {
        self.set.grasps.len()
    }

    fn __repr__(&self) -> String {
        format!(
            "GraspSet(scene={:?}, grasps={}, contact={}, seed={})",
            self.set.scene,
            self.set.grasps.len(),
            self.set.contact.len(),
            self.set.seed
        )
    }
}
