//! `cage.ObjectModel`: an articulated object (door, drawer, cupboard) loaded from URDF, and
//! obstacles given as Python dicts — the parts of a scene made in memory.

use std::path::PathBuf;
use std::sync::Arc;

use cage_core::collision::Obstacle;
use cage_core::geometry::MeshMode;
use cage_core::math::Pose;
use cage_core::model::LoadOptions;
use cage_core::object::ArticulatedObject;
use cage_core::scene::ObstacleSpec;
use numpy::PyUntypedArrayMethods;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::ArrayArg2;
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
        pose: Option<ArrayArg2<'_>>,
        package_paths: Option<Vec<PathBuf>>,
    ) -> PyResult<Self> {
        let pose = pose.map(|a| a.get(py, "pose")).transpose()?;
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

/// The obstacle(s) a dict describes, in the scene file's own words (`[[obstacles]]`): `name`,
/// `pose` (a 4x4 array, or the file's `{xyz, rpy | quat_wxyz}`; default identity) and exactly
/// one of `box` ([sx, sy, sz] full sizes), `sphere` (radius), `cylinder` (`{radius, length}`
/// or [radius, length], along z), `mesh` (a file; `scale` [sx, sy, sz]) or `urdf` (every link
/// of a URDF file). Relative paths resolve against the working directory. Errors name
/// `obstacles[i]` and the key.
pub(crate) fn obstacle_from_dict(
    py: Python<'_>,
    i: usize,
    d: &Bound<'_, PyDict>,
) -> PyResult<Vec<Obstacle>> {
    let what = |k: &str| format!("obstacles[{i}].{k}");
    let bad = |k: &str, m: String| exception_for(py, &invalid(what(k), m));
    let spec = d.copy()?;
    // A 4x4 matrix is this module's pose; a dict is the file's and goes through serde.
    let mut matrix = None;
    if let Some(v) = d.get_item("pose")?
        && !v.is_instance_of::<PyDict>()
    {
        let a = v.extract::<ArrayArg2<'_>>()?.get(py, &what("pose"))?;
        if a.shape() != [4, 4] {
            return Err(bad(
                "pose",
                format!("expected a 4x4 array, got shape {:?}", a.shape()),
            ));
        }
        matrix = Some(pose_arg(py, &a, &what("pose"))?);
        spec.del_item("pose")?;
    }
    if let Some(v) = d.get_item("cylinder")?
        && !v.is_instance_of::<PyDict>()
    {
        let [radius, length]: [f64; 2] = v.extract().map_err(|e| {
            bad(
                "cylinder",
                format!("expected {{radius, length}} or [radius, length]: {e}"),
            )
        })?;
        let c = PyDict::new(py);
        c.set_item("radius", radius)?;
        c.set_item("length", length)?;
        spec.set_item("cylinder", c)?;
    }
    let mut spec: ObstacleSpec = pythonize::depythonize(spec.as_any())
        .map_err(|e| exception_for(py, &invalid(format!("obstacles[{i}]"), e.to_string())))?;
    // A mesh is read from where the user points, not confined to a scene's folders.
    let mut dir = PathBuf::new();
    if let Some(m) = &spec.mesh {
        let abs = std::path::absolute(m).unwrap_or_else(|_| m.clone());
        if let (Some(parent), Some(name)) = (abs.parent(), abs.file_name()) {
            dir = parent.to_path_buf();
            spec.mesh = Some(PathBuf::from(name));
        }
    }
    let element = format!("obstacles[{i}] `{}`", spec.name);
    let load = LoadOptions {
        mesh_mode: MeshMode::ConvexHull,
        ..Default::default()
    };
    // The core names the scene file and calls it a malformed scene; here it is an argument.
    let mut parts = spec
        .build(&element, "from_models", &dir, &load)
        .map_err(|e| match e {
            cage_core::Error::Scene { message, .. } => invalid("from_models".into(), message),
            other => other,
        })
        .py(py)?;
    if let Some(m) = matrix {
        for o in &mut parts {
            o.pose = m * o.pose;
        }
    }
    Ok(parts)
}
