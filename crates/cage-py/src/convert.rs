//! numpy arrays in, core types out (and back).

use crate::errors::{IntoPy, exception_for};
use cage_core::math::{Pose, pose_from_matrix, pose_to_matrix};
use numpy::PyArrayMethods;
use numpy::ndarray::Array2;
use numpy::{PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3};
use pyo3::prelude::*;
use pyo3::types::IntoPyDict;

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
            if !m[r][c].is_finite() {
                return Err(exception_for(
                    py,
                    &cage_core::Error::Invalid {
                        what: what.into(),
                        message: format!("element [{r}, {c}] is {}, not finite", m[r][c]),
                    },
                ));
            }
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

/// A count argument: a Python int of at least 1 (taken as i128 so that no int overflows
/// on the way in); anything less is an `InvalidValueError` naming the argument.
pub(crate) fn count(py: Python<'_>, name: &str, v: i128) -> PyResult<usize> {
    match usize::try_from(v) {
        Ok(n) if n >= 1 => Ok(n),
        _ => Err(crate::errors::invalid(
            py,
            name,
            format!("{v}: must be at least 1"),
        )),
    }
}

/// [`count`] for an optional argument.
pub(crate) fn count_opt(py: Python<'_>, name: &str, v: Option<i128>) -> PyResult<Option<usize>> {
    v.map(|v| count(py, name, v)).transpose()
}

/// A seed argument: a Python int in [0, 2^64); anything else is an `InvalidValueError`
/// naming the argument.
pub(crate) fn seed_arg(py: Python<'_>, name: &str, v: i128) -> PyResult<u64> {
    u64::try_from(v).map_err(|_| {
        crate::errors::invalid(py, name, format!("{v}: must be an integer in [0, 2^64)"))
    })
}

/// An array argument read the way `np.asarray(x, dtype=float)` reads it (any sequence or
/// array, ints and floats alike), with its dimension checked. Reading never fails in the
/// argument parser: the failure is kept until [`ArrayArg::get`] names the argument, so a
/// bad value is an `InvalidValueError` such as "q: expected a 1-D array, got shape (2, 6)"
/// rather than pyo3's nameless cast error.
pub(crate) struct ArrayArg<'py, D: numpy::ndarray::Dimension>(
    Result<numpy::PyReadonlyArray<'py, f64, D>, String>,
);

pub(crate) type ArrayArg1<'py> = ArrayArg<'py, numpy::Ix1>;
pub(crate) type ArrayArg2<'py> = ArrayArg<'py, numpy::Ix2>;
pub(crate) type ArrayArg3<'py> = ArrayArg<'py, numpy::Ix3>;

impl<'py, D: numpy::ndarray::Dimension> FromPyObject<'_, 'py> for ArrayArg<'py, D> {
    type Error = PyErr;

    fn extract(ob: pyo3::Borrowed<'_, 'py, PyAny>) -> PyResult<Self> {
        let py = ob.py();
        let np = py.import("numpy")?;
        let read = np
            .getattr("asarray")?
            .call((ob,), Some(&[("dtype", "float64")].into_py_dict(py)?));
        let a = match read {
            Ok(a) => a,
            Err(e) => {
                return Ok(ArrayArg(Err(format!(
                    "cannot be read as an array of numbers ({})",
                    e.value(py)
                ))));
            }
        };
        let mut shape: Vec<usize> = a.getattr("shape")?.extract()?;
        let want = D::NDIM.unwrap_or(shape.len());
        // An empty list is an empty array of any dimension (`via=[]`: no waypoints).
        let a = if shape == [0] && want > 1 {
            shape = vec![0; want];
            a.call_method1("reshape", (shape.clone(),))?
        } else {
            a
        };
        if shape.len() != want {
            let shown = match shape.len() {
                0 => "a scalar".to_string(),
                1 => format!("shape ({},)", shape[0]),
                _ => format!(
                    "shape ({})",
                    shape
                        .iter()
                        .map(|n| n.to_string())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            };
            return Ok(ArrayArg(Err(format!(
                "expected a {want}-D array, got {shown}"
            ))));
        }
        let arr = a
            .cast_into::<numpy::PyArray<f64, D>>()
            .map_err(PyErr::from)?;
        Ok(ArrayArg(arr.try_readonly().map_err(|e| e.to_string())))
    }
}

impl<'py, D: numpy::ndarray::Dimension> ArrayArg<'py, D> {
    /// The array, or an `InvalidValueError` naming the argument `name`.
    pub(crate) fn get(
        self,
        py: Python<'_>,
        name: &str,
    ) -> PyResult<numpy::PyReadonlyArray<'py, f64, D>> {
        self.0.map_err(|m| crate::errors::invalid(py, name, m))
    }

    /// The array, if it could be read with this dimension.
    pub(crate) fn ok(self) -> Option<numpy::PyReadonlyArray<'py, f64, D>> {
        self.0.ok()
    }
}

/// The base argument: a 4x4 pose, or (x, y, yaw) with the scene's height, roll and pitch.
pub(crate) fn base_arg(
    py: Python<'_>,
    scene: &cage_core::scene::Scene,
    base: &Bound<'_, PyAny>,
) -> PyResult<cage_core::Pose> {
    if let Some(m) = base.extract::<ArrayArg2<'_>>()?.ok() {
        return pose_arg(py, &m, "base");
    }
    let v: Vec<f64> = match base.extract::<ArrayArg1<'_>>()?.ok() {
        Some(a) => a.as_array().iter().copied().collect(),
        None => {
            return Err(crate::errors::invalid(
                py,
                "base",
                "expected a 4x4 pose or (x, y, yaw)".into(),
            ));
        }
    };
    if v.len() != 3 || v.iter().any(|x| !x.is_finite()) {
        return Err(crate::errors::invalid(
            py,
            "base",
            format!("expected (x, y, yaw) of finite numbers, got {v:?}"),
        ));
    }
    Ok(scene.placed_base(v[0], v[1], v[2]))
}
