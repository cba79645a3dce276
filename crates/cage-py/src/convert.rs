//! numpy arrays in, core types out (and back).

use crate::errors::{IntoPy, exception_for};
use cage_core::math::{Pose, pose_from_matrix, pose_to_matrix};
use numpy::ndarray::Array2;
use numpy::{PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3};
use pyo3::prelude::*;

pub(crate) fn matrix_array(p: &Pose) -> Array2<f64> {
    let m = pose_to_matrix(p);
    Array2::from_shape_fn((4, 4), |(r, c)| m[r][c])
}

pub(crate) fn pose_arg(
    py: Python<'_>,
    a: &PyReadonlyArray2<'_, f64>,
    what: &str,
) -> PyResult<Pose> {
    let v = a.as_array();
    if v.shape() != [4, 4] {
        return Err(exception_for(
            py,
            &cage_core::Error::Invalid {
                what: what.into(),
                message: format!("expected a 4x4 array, got shape {:?}", v.shape()),
            },
        ));
    }
    let mut m = [[0.0; 4]; 4];
    for r in 0..4 {
        for c in 0..4 {
            m[r][c] = v[(r, c)];
        }
    }
    pose_from_matrix(&m)
        .map_err(|e| match e {
            cage_core::Error::Invalid { message, .. } => cage_core::Error::Invalid {
                what: what.into(),
                message,
            },
            other => other,
        })
        .py(py)
}

pub(crate) fn vec_arg(a: &PyReadonlyArray1<'_, f64>) -> Vec<f64> {
    a.as_array().iter().copied().collect()
}

pub(crate) fn poses_arg(py: Python<'_>, a: &PyReadonlyArray3<'_, f64>) -> PyResult<Vec<Pose>> {
    let v = a.as_array();
    if v.shape()[1..] != [4, 4] {
        return Err(exception_for(
            py,
            &cage_core::Error::Invalid {
                what: "poses".into(),
                message: format!("expected an (N, 4, 4) array, got shape {:?}", v.shape()),
            },
        ));
    }
    (0..v.shape()[0])
        .map(|i| {
            let mut m = [[0.0; 4]; 4];
            for r in 0..4 {
                for c in 0..4 {
                    m[r][c] = v[(i, r, c)];
                }
            }
            pose_from_matrix(&m).map_err(|e| {
                exception_for(
                    py,
                    &cage_core::Error::Invalid {
                        what: format!("poses[{i}]"),
                        message: e.to_string(),
                    },
                )
            })
        })
        .collect()
}

/// A serde value as Python objects (dicts, lists, numbers, strings, None), through pythonize.
pub(crate) fn to_py<'py>(
    py: Python<'py>,
    v: &impl serde::Serialize,
) -> PyResult<Bound<'py, PyAny>> {
    pythonize::pythonize(py, v).map_err(|e| pyo3::exceptions::PyException::new_err(e.to_string()))
}

/// A core enum from its serde name (the name scene files use), or an error naming `what`
/// and the value.
pub(crate) fn enum_arg<T: serde::de::DeserializeOwned>(
    py: Python<'_>,
    what: &str,
    s: &str,
) -> PyResult<T> {
    serde_json::from_value(serde_json::Value::String(s.to_string())).map_err(|e| {
        let msg = e.to_string();
        // serde says "unknown variant `x`, expected one of `a`, `b`": keep that part.
        let msg = msg.split(" at line").next().unwrap_or(&msg).to_string();
        exception_for(
            py,
            &cage_core::Error::Invalid {
                what: what.into(),
                message: msg,
            },
        )
    })
}
