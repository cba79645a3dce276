//! Core errors as Python exceptions: the tree rooted at `cage.CageError`, and the
//! `.py(py)` conversion every call uses.

use pyo3::prelude::*;
use pyo3::types::PyType;

/// (class name, extra builtin base) for each core error kind.
pub(crate) const EXCEPTIONS: &[(&str, &str, Option<&str>)] = &[
    ("io", "CageIOError", Some("OSError")),
    ("urdf", "UrdfError", None),
    ("scene", "SceneError", None),
    ("mesh", "MeshError", None),
    ("unknown_name", "UnknownNameError", Some("LookupError")),
    ("model", "ModelError", None),
    ("value", "InvalidValueError", Some("ValueError")),
    ("grasp_file", "GraspFileError", Some("ValueError")),
    ("plan_file", "PlanFileError", Some("ValueError")),
];

pub(crate) fn exception_for(py: Python<'_>, e: &cage_core::Error) -> PyErr {
    let module = match py.import("cage._cage") {
        Ok(m) => m,
        Err(err) => return err,
    };
    let name = EXCEPTIONS
        .iter()
        .find(|(k, _, _)| *k == e.kind())
        .map(|(_, n, _)| *n)
        .unwrap_or("CageError");
    match module
        .getattr(name)
        .and_then(|c| c.cast_into::<PyType>().map_err(PyErr::from))
    {
        Ok(cls) => PyErr::from_type(cls, e.to_string()),
        Err(err) => err,
    }
}

pub(crate) trait IntoPy<T> {
    fn py(self, py: Python<'_>) -> PyResult<T>;
}

impl<T> IntoPy<T> for cage_core::Result<T> {
    fn py(self, py: Python<'_>) -> PyResult<T> {
        self.map_err(|e| exception_for(py, &e))
    }
}

/// An `InvalidValueError` naming the argument `what`.
pub(crate) fn invalid(py: Python<'_>, what: &str, message: String) -> PyErr {
    exception_for(
        py,
        &cage_core::Error::Invalid {
            what: what.into(),
            message,
        },
    )
}
