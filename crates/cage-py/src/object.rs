//! `cage.ObjectModel`: an articulated object (door, drawer, cupboard) loaded from URDF, and
//! obstacles given as Python dicts — the parts of a scene made in memory.

use std::path::PathBuf;
use std::sync::Arc;

use cage_core::collision::Obstacle;
use cage_core::geometry::{MeshMode, ShapeKind};
use cage_core::math::Pose;
use cage_core::model::LoadOptions;
use cage_core::object::ArticulatedObject;
use numpy::PyUntypedArrayMethods;
use numpy::{AllowTypeChange, PyArrayLike2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{matrix_array, pose_arg};
use crate::errors::{IntoPy, exception_for};

/// An articulated object loaded from URDF: the task joints (in the order of rho), the
/// handle link (the task frame) and the root's pose in the world.
#[pyclass(name = "ObjectModel", module = "cage", frozen)]
pub(crate) struct PyObjectModel {
    pub(crate) object: Arc<ArticulatedObject>,
}

#[pymethods]
impl PyObjectModel {
    /// Load an object from a URDF file. `pose` (4x4, default identity) places its root link.
    #[staticmethod]
    #[pyo3(signature = (path, joints, handle_link, pose=None, package_paths=None))]
    fn from_urdf(
        py: Python<'_>,
        path: PathBuf,
        joints: Vec<String>,
        handle_link: String,
        pose: Option<PyArrayLike2<'_, f64, AllowTypeChange>>,
        package_paths: Option<Vec<PathBuf>>,
    ) -> PyResult<Self> {
        let pose = pose
            .map(|p| pose_arg(py, &p, "pose"))
            .transpose()?
            .unwrap_or_else(Pose::identity);
        let load = LoadOptions {
            package_paths: package_paths.unwrap_or_default(),
            ..Default::default()
        };
        let object = py
            .detach(|| ArticulatedObject::from_urdf_file(&path, &joints, &handle_link, pose, &load))
            .py(py)?;
        Ok(PyObjectModel {
            object: Arc::new(object),
        })
    }

    /// The task joints' names, in the order of rho.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.object.tree.joint_names()
    }

    /// (k, 2) lower and upper limits of the task joints.
    #[getter]
    fn limits(&self) -> Vec<(f64, f64)> {
        self.object.range()
    }

    /// The root link's pose in the world (4x4).
    #[getter]
    fn pose<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray2<f64>> {
        numpy::IntoPyArray::into_pyarray(matrix_array(&self.object.pose), py)
    }
}

fn invalid(what: String, message: String) -> cage_core::Error {
    cage_core::Error::Invalid { what, message }
}

/// An obstacle from a dict: `name`, `pose` (4x4, default identity) and exactly one of
/// `box` ([sx, sy, sz] full sizes), `sphere` (radius), `cylinder` ([radius, length], along z),
/// `mesh` (a file path; `scale` [sx, sy, sz]).
pub(crate) fn obstacle_from_dict(
    py: Python<'_>,
    i: usize,
    d: &Bound<'_, PyDict>,
) -> PyResult<Obstacle> {
    let what = |k: &str| format!("obstacles[{i}].{k}");
    let name: String = match d.get_item("name")? {
        Some(v) => v.extract()?,
        None => {
            return Err(exception_for(
                py,
                &invalid(what("name"), "is missing".into()),
            ));
        }
    };
    let pose = match d.get_item("pose")? {
        Some(v) => {
            let a: PyArrayLike2<'_, f64, AllowTypeChange> = v.extract()?;
            if a.shape() != [4, 4] {
                return Err(exception_for(
                    py,
                    &invalid(
                        what("pose"),
                        format!("expected a 4x4 array, got shape {:?}", a.shape()),
                    ),
                ));
            }
            pose_arg(py, &a, &what("pose"))?
        }
        None => Pose::identity(),
    };
    let kinds = ["box", "sphere", "cylinder", "mesh"];
    let given: Vec<&str> = kinds
        .iter()
        .copied()
        .filter(|k| d.contains(*k).unwrap_or(false))
        .collect();
    if given.len() != 1 {
        return Err(exception_for(
            py,
            &invalid(
                format!("obstacles[{i}] `{name}`"),
                format!(
                    "give exactly one of box, sphere, cylinder, mesh (found {})",
                    given.len()
                ),
            ),
        ));
    }
    let item = d.get_item(given[0])?.expect("present");
    let o = match given[0] {
        "box" => {
            let s: [f64; 3] = item.extract()?;
            Obstacle::cuboid(name, pose, s)
        }
        "sphere" => Obstacle::shape(
            name,
            pose,
            ShapeKind::Sphere {
                radius: item.extract()?,
            },
        ),
        "cylinder" => {
            let [radius, length]: [f64; 2] = item.extract()?;
            Obstacle::shape(name, pose, ShapeKind::Cylinder { radius, length })
        }
        _ => {
            let path: PathBuf = item.extract()?;
            let scale: [f64; 3] = match d.get_item("scale")? {
                Some(v) => v.extract()?,
                None => [1.0; 3],
            };
            Obstacle::mesh_file(name, pose, &path, scale, MeshMode::ConvexHull)
        }
    };
    o.py(py)
}
