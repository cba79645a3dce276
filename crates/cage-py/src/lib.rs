//! Python bindings of cage (module `cage._cage`, re-exported by the `cage` package).
//!
//! Inputs are copied out of numpy arrays into core types, the work runs with the GIL
//! released, results come back as new numpy arrays. Core errors map to a tree of Python
//! exceptions rooted at `cage.CageError` (see `exception_for`). Planning is in `plan`.

mod plan;

use std::path::PathBuf;
use std::sync::Arc;

use cage_core::collision::{CollisionData, Group};
use cage_core::geometry::ShapeKind;
use cage_core::grasp::{GraspSet, NoProgress};
use cage_core::ik::{Ik, IkOptions, IkReport, IkSolver, IkWorkspace, Solutions, SolverKind};
use cage_core::math::{Pose, pose_from_matrix, pose_to_matrix};
use cage_core::model::{KinData, LoadOptions, RobotModel, RobotOptions};
use cage_core::render::{PictureOptions, View, scene_picture, write_image};
use cage_core::scene::{Scene, SceneOptions};
use numpy::ndarray::{Array1, Array2, Array3, Array4};
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArray3, PyArray4, PyReadonlyArray1, PyReadonlyArray2,
    PyReadonlyArray3,
};
use pyo3::PyTypeInfo;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple, PyType};
use rayon::prelude::*;

/// (class name, extra builtin base) for each core error kind.
const EXCEPTIONS: &[(&str, &str, Option<&str>)] = &[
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

fn vec_arg(a: &PyReadonlyArray1<'_, f64>) -> Vec<f64> {
    a.as_array().iter().copied().collect()
}

/// A robot arm loaded from URDF: planned joints from `base_link` to `tip_link`, a rigid hand.
#[pyclass(name = "RobotModel", module = "cage", frozen)]
struct PyRobot {
    model: Arc<RobotModel>,
    /// `None` for arms with fewer than 6 planned joints (IK calls then raise).
    ik: Option<Arc<Ik>>,
}

impl PyRobot {
    /// Checked joints, the base pose (default identity) and fresh FK data for one call.
    fn fk_args(
        &self,
        py: Python<'_>,
        q: &PyReadonlyArray1<'_, f64>,
        base: Option<&PyReadonlyArray2<'_, f64>>,
    ) -> PyResult<(Vec<f64>, Pose, KinData)> {
        let q = vec_arg(q);
        self.model.tree.check_q(&q, "q").py(py)?;
        let base = base
            .map(|b| pose_arg(py, b, "base"))
            .transpose()?
            .unwrap_or_else(Pose::identity);
        Ok((q, base, self.model.data()))
    }

    fn ik(&self, py: Python<'_>) -> PyResult<&Arc<Ik>> {
        self.ik.as_ref().ok_or_else(|| {
            exception_for(py, &cage_core::Error::Model {
                file: self.model.tree.source.clone(),
                element: "chain",
                name: self.model.tree.name.clone(),
                message: format!("has {} planned joints; inverse kinematics for a full 6-D pose needs at least 6", self.model.dof()),
            })
        })
    }
}

/// The outcome of one IK call: `solved`, the configuration `q` (None when not solved), the
/// residual and the iterations spent.
#[pyclass(name = "IkResult", module = "cage", frozen, get_all)]
struct PyIkResult {
    solved: bool,
    q: Option<Py<PyArray1<f64>>>,
    position_error: f64,
    orientation_error: f64,
    iterations: usize,
}

#[pymethods]
impl PyIkResult {
    fn __repr__(&self) -> String {
        format!(
            "IkResult(solved={}, position_error={:.3e}, orientation_error={:.3e}, iterations={})",
            self.solved, self.position_error, self.orientation_error, self.iterations
        )
    }
    fn __bool__(&self) -> bool {
        self.solved
    }
}

fn ik_result(py: Python<'_>, r: &IkReport, q: &[f64]) -> PyIkResult {
    PyIkResult {
        solved: r.solved,
        q: r.solved
            .then(|| Array1::from(q.to_vec()).into_pyarray(py).unbind()),
        position_error: r.position_error,
        orientation_error: r.orientation_error,
        iterations: r.iterations,
    }
}

fn poses_arg(py: Python<'_>, a: &PyReadonlyArray3<'_, f64>) -> PyResult<Vec<Pose>> {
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

/// (solutions (N, dof) with NaN rows where unsolved, solved (N,)).
type BatchIk<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<bool>>);

/// Shared IK entry points over any solver (robot-level and scene-level).
fn ik_near_impl(
    py: Python<'_>,
    ik: &Ik,
    target: Pose,
    seed: Vec<f64>,
    accept: Option<(Arc<Scene>, Vec<f64>)>,
) -> PyResult<PyIkResult> {
    let model = ik.model();
    cage_core::ik::check_inputs(model, &target, Some(&seed)).py(py)?;
    let dof = model.dof();
    let (r, q) = py.detach(|| {
        let mut ws = IkWorkspace::new(model);
        let mut q = vec![0.0; dof];
        let r = match &accept {
            Some((scene, rho)) => {
                let mut cd = scene.world.data();
                let mut f =
                    cage_core::ik::collision_free(&scene.world, &scene.base_pose, rho, &mut cd);
                ik.solve_near(&target, &seed, &mut ws, &mut f, &mut q)
            }
            None => ik.solve_near(&target, &seed, &mut ws, &mut |_| true, &mut q),
        };
        (r, q)
    });
    Ok(ik_result(py, &r, &q))
}

fn ik_all_impl<'py>(
    py: Python<'py>,
    ik: &Ik,
    target: Pose,
    accept: Option<(Arc<Scene>, Vec<f64>)>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let model = ik.model();
    cage_core::ik::check_inputs(model, &target, None).py(py)?;
    let dof = model.dof();
    let sols = py.detach(|| {
        let mut ws = IkWorkspace::new(model);
        let mut sols = Solutions::new(dof);
        match &accept {
            Some((scene, rho)) => {
                let mut cd = scene.world.data();
                let mut f =
                    cage_core::ik::collision_free(&scene.world, &scene.base_pose, rho, &mut cd);
                ik.solve_all(&target, &mut ws, &mut f, &mut sols)
            }
            None => ik.solve_all(&target, &mut ws, &mut |_| true, &mut sols),
        };
        sols
    });
    let flat: Vec<f64> = sols.iter().flat_map(|q| q.iter().copied()).collect();
    Ok(Array2::from_shape_vec((sols.len(), dof), flat)
        .expect("shape")
        .into_pyarray(py))
}

#[pymethods]
impl PyRobot {
    /// Load a robot from a URDF file.
    #[staticmethod]
    #[pyo3(signature = (path, base_link, tip_link, hand_links=None, preshape=None, package_paths=None, mesh="convex_hull", solver="auto", free_joints=None))]
    #[allow(clippy::too_many_arguments)]
    fn from_urdf(
        py: Python<'_>,
        path: PathBuf,
        base_link: String,
        tip_link: String,
        hand_links: Option<Vec<String>>,
        preshape: Option<std::collections::HashMap<String, f64>>,
        package_paths: Option<Vec<PathBuf>>,
        mesh: &str,
        solver: &str,
        free_joints: Option<Vec<String>>,
    ) -> PyResult<Self> {
        let mesh_mode = match mesh {
            "convex_hull" => cage_core::geometry::MeshMode::ConvexHull,
            "trimesh" => cage_core::geometry::MeshMode::Trimesh,
            other => {
                return Err(exception_for(
                    py,
                    &cage_core::Error::Invalid {
                        what: "mesh".into(),
                        message: format!("`{other}` is not convex_hull or trimesh"),
                    },
                ));
            }
        };
        let opts = RobotOptions {
            base_link,
            tip_link,
            hand_links,
            load: LoadOptions {
                frozen: preshape.unwrap_or_default(),
                package_paths: package_paths.unwrap_or_default(),
                mesh_mode,
            },
        };
        let model = Arc::new(
            py.detach(|| RobotModel::from_urdf_file(&path, &opts))
                .py(py)?,
        );
        let ik_opts = IkOptions {
            solver: parse_solver(py, solver)?,
            free_joints,
            ..Default::default()
        };
        ik_opts.validate().py(py)?;
        let ik = if model.dof() >= 6 {
            Some(Arc::new(Ik::new(model.clone(), &ik_opts).py(py)?))
        } else {
            None
        };
        Ok(PyRobot { model, ik })
    }

    /// Number of planned joints.
    #[getter]
    fn dof(&self) -> usize {
        self.model.dof()
    }

    /// Planned joint names, in `q` order.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.model.tree.joint_names()
    }

    /// Every link name, in the order of `fk`'s first axis.
    #[getter]
    fn link_names(&self) -> Vec<String> {
        self.model.tree.link_names()
    }

    /// Joint limits as a (dof, 2) array of (lower, upper).
    #[getter]
    fn limits<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let l = self.model.tree.limits();
        Array2::from_shape_fn((l.len(), 2), |(i, k)| if k == 0 { l[i].0 } else { l[i].1 })
            .into_pyarray(py)
    }

    /// Name of the tip link (the grasp frame).
    #[getter]
    fn tip_link(&self) -> String {
        self.model.tree.links[self.model.tip].name.clone()
    }

    /// Hand links (rigid on the tip).
    #[getter]
    fn hand_links(&self) -> Vec<String> {
        self.model
            .hand
            .iter()
            .map(|&l| self.model.tree.links[l].name.clone())
            .collect()
    }

    /// Values of every joint that is not planned (the preshape and mimic joints).
    #[getter]
    fn frozen_joints(&self) -> std::collections::HashMap<String, f64> {
        self.model.tree.frozen.iter().cloned().collect()
    }

    /// World pose of every link for joints `q`, as a (links, 4, 4) array; `base` is the
    /// base link's 4x4 pose (default identity).
    #[pyo3(signature = (q, base=None))]
    fn fk<'py>(
        &self,
        py: Python<'py>,
        q: PyReadonlyArray1<'py, f64>,
        base: Option<PyReadonlyArray2<'py, f64>>,
    ) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let (q, base, mut data) = self.fk_args(py, &q, base.as_ref())?;
        self.model.forward_kinematics(&q, &base, &mut data);
        let n = data.poses.len();
        let mut out = Array3::zeros((n, 4, 4));
        for (i, p) in data.poses.iter().enumerate() {
            out.slice_mut(numpy::ndarray::s![i, .., ..])
                .assign(&matrix_array(p));
        }
        Ok(out.into_pyarray(py))
    }

    /// FK for an (N, dof) array of configurations: an (N, links, 4, 4) array. Runs in
    /// parallel with the GIL released.
    #[pyo3(signature = (qs, base=None))]
    fn fk_batch<'py>(
        &self,
        py: Python<'py>,
        qs: PyReadonlyArray2<'py, f64>,
        base: Option<PyReadonlyArray2<'py, f64>>,
    ) -> PyResult<Bound<'py, PyArray4<f64>>> {
        let arr = qs.as_array();
        let (n, d) = (arr.shape()[0], arr.shape()[1]);
        if d != self.model.dof() {
            return Err(exception_for(
                py,
                &cage_core::Error::Dimension {
                    what: "qs (N, dof)".into(),
                    expected: self.model.dof(),
                    got: d,
                },
            ));
        }
        let flat: Vec<f64> = arr.iter().copied().collect();
        cage_core::error::check_finite_pub("qs", &flat).py(py)?;
        let base = base
            .map(|b| pose_arg(py, &b, "base"))
            .transpose()?
            .unwrap_or_else(Pose::identity);
        let model = self.model.clone();
        let links = model.tree.links.len();
        let out = py.detach(move || {
            let mut out = vec![0.0; n * links * 16];
            out.par_chunks_mut((links * 16).max(1))
                .zip(flat.par_chunks(d.max(1)))
                .for_each_init(
                    || model.data(),
                    |data, (dst, q)| {
                        model.forward_kinematics(q, &base, data);
                        for (i, p) in data.poses.iter().enumerate() {
                            let m = pose_to_matrix(p);
                            for r in 0..4 {
                                dst[i * 16 + r * 4..i * 16 + r * 4 + 4].copy_from_slice(&m[r]);
                            }
                        }
                    },
                );
            out
        });
        Ok(Array4::from_shape_vec((n, links, 4, 4), out)
            .expect("shape")
            .into_pyarray(py))
    }

    /// Tip pose (4x4) for joints `q`.
    #[pyo3(signature = (q, base=None))]
    fn tip_pose<'py>(
        &self,
        py: Python<'py>,
        q: PyReadonlyArray1<'py, f64>,
        base: Option<PyReadonlyArray2<'py, f64>>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (q, base, mut data) = self.fk_args(py, &q, base.as_ref())?;
        Ok(matrix_array(&self.model.forward_kinematics(&q, &base, &mut data)).into_pyarray(py))
    }

    /// The tip's geometric Jacobian (6, dof): rows (linear; angular) in world axes.
    #[pyo3(signature = (q, base=None))]
    fn jacobian<'py>(
        &self,
        py: Python<'py>,
        q: PyReadonlyArray1<'py, f64>,
        base: Option<PyReadonlyArray2<'py, f64>>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (q, base, mut data) = self.fk_args(py, &q, base.as_ref())?;
        self.model.forward_kinematics(&q, &base, &mut data);
        self.model.tip_jacobian(&mut data);
        let j = &data.jacobian;
        Ok(Array2::from_shape_fn((6, j.ncols()), |(r, c)| j[(r, c)]).into_pyarray(py))
    }

    /// "analytic", "numeric", or "none" (fewer than 6 planned joints): the IK solver used.
    #[getter]
    fn ik_solver(&self) -> &'static str {
        self.ik.as_ref().map(|ik| ik.kind()).unwrap_or("none")
    }

    /// Names of the joints the IK holds and sweeps (redundant arms).
    #[getter]
    fn ik_free_joints(&self) -> Vec<String> {
        self.ik
            .as_ref()
            .map(|ik| {
                ik.free_joints()
                    .iter()
                    .map(|&i| self.model.tree.active[i].name.clone())
                    .collect()
            })
            .unwrap_or_default()
    }

    /// The IK solution closest to `q_seed` for a 4x4 tip pose in the base frame.
    fn ik_near(
        &self,
        py: Python<'_>,
        pose: PyReadonlyArray2<'_, f64>,
        q_seed: PyReadonlyArray1<'_, f64>,
    ) -> PyResult<PyIkResult> {
        let target = pose_arg(py, &pose, "pose")?;
        ik_near_impl(py, self.ik(py)?, target, vec_arg(&q_seed), None)
    }

    /// Every distinct IK solution (K, dof) for a 4x4 tip pose in the base frame (K = 0: none).
    fn ik_all<'py>(
        &self,
        py: Python<'py>,
        pose: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let target = pose_arg(py, &pose, "pose")?;
        ik_all_impl(py, self.ik(py)?, target, None)
    }

    /// `ik_near` for (N, 4, 4) poses and (N, dof) or (dof,) seeds: (q (N, dof) with NaN rows
    /// where unsolved, solved (N,) bool). Parallel, GIL released.
    fn ik_near_batch<'py>(
        &self,
        py: Python<'py>,
        poses: PyReadonlyArray3<'py, f64>,
        seeds: Bound<'py, PyAny>,
    ) -> PyResult<BatchIk<'py>> {
        let targets = poses_arg(py, &poses)?;
        let dof = self.model.dof();
        let n = targets.len();
        let seeds: Vec<f64> = if let Ok(s2) = seeds.extract::<PyReadonlyArray2<'py, f64>>() {
            let a = s2.as_array();
            if a.shape() != [n, dof] {
                return Err(exception_for(
                    py,
                    &cage_core::Error::Invalid {
                        what: "seeds".into(),
                        message: format!("expected ({n}, {dof}) or ({dof},), got {:?}", a.shape()),
                    },
                ));
            }
            a.iter().copied().collect()
        } else {
            let s1: PyReadonlyArray1<'py, f64> = seeds.extract()?;
            let one = vec_arg(&s1);
            self.model.tree.check_q(&one, "seeds").py(py)?;
            (0..n).flat_map(|_| one.iter().copied()).collect()
        };
        cage_core::error::check_finite_pub("seeds", &seeds).py(py)?;
        let ik = self.ik(py)?.clone();
        let model = self.model.clone();
        let (qs, ok) = py.detach(move || {
            let mut qs = vec![f64::NAN; n * dof];
            let mut ok = vec![false; n];
            qs.par_chunks_mut(dof.max(1))
                .zip(ok.par_iter_mut())
                .enumerate()
                .for_each_init(
                    || IkWorkspace::new(&model),
                    |ws, (i, (q, flag))| {
                        let r = ik.solve_near(
                            &targets[i],
                            &seeds[i * dof..(i + 1) * dof],
                            ws,
                            &mut |_| true,
                            q,
                        );
                        *flag = r.solved;
                        if !r.solved {
                            q.fill(f64::NAN);
                        }
                    },
                );
            (qs, ok)
        });
        Ok((
            Array2::from_shape_vec((n, dof), qs)
                .expect("shape")
                .into_pyarray(py),
            Array1::from(ok).into_pyarray(py),
        ))
    }

    /// `ik_all` for (N, 4, 4) poses: a list of (K_i, dof) arrays. Parallel, GIL released.
    fn ik_all_batch<'py>(
        &self,
        py: Python<'py>,
        poses: PyReadonlyArray3<'py, f64>,
    ) -> PyResult<Vec<Bound<'py, PyArray2<f64>>>> {
        let targets = poses_arg(py, &poses)?;
        let dof = self.model.dof();
        let ik = self.ik(py)?.clone();
        let model = self.model.clone();
        let all: Vec<Vec<f64>> = py.detach(move || {
            targets
                .par_iter()
                .map_init(
                    || (IkWorkspace::new(&model), Solutions::new(dof)),
                    |(ws, sols), t| {
                        ik.solve_all(t, ws, &mut |_| true, sols);
                        sols.iter().flat_map(|q| q.iter().copied()).collect()
                    },
                )
                .collect()
        });
        Ok(all
            .into_iter()
            .map(|f| {
                let k = f.len() / dof.max(1);
                Array2::from_shape_vec((k, dof), f)
                    .expect("shape")
                    .into_pyarray(py)
            })
            .collect())
    }

    fn __repr__(&self) -> String {
        format!(
            "RobotModel(name={:?}, dof={}, tip={:?})",
            self.model.tree.name,
            self.model.dof(),
            self.tip_link()
        )
    }
}

/// A scene: robot, articulated object, obstacles and a task, loaded from a TOML file.
#[pyclass(name = "Scene", module = "cage", frozen)]
pub(crate) struct PyScene {
    pub(crate) scene: Arc<Scene>,
}

impl PyScene {
    fn rho_or_start(
        &self,
        py: Python<'_>,
        rho: Option<PyReadonlyArray1<'_, f64>>,
    ) -> PyResult<Vec<f64>> {
        let rho = rho
            .map(|r| vec_arg(&r))
            .unwrap_or_else(|| self.scene.start.clone());
        self.scene.object.check_rho(&rho, "rho").py(py)?;
        Ok(rho)
    }
    /// Checked joints, rho (default: start) and base (default: nominal) for one call.
    fn q_rho_base(
        &self,
        py: Python<'_>,
        q: &PyReadonlyArray1<'_, f64>,
        rho: Option<PyReadonlyArray1<'_, f64>>,
        base: Option<PyReadonlyArray2<'_, f64>>,
    ) -> PyResult<(Vec<f64>, Vec<f64>, Pose)> {
        let q = vec_arg(q);
        self.scene.robot.tree.check_q(&q, "q").py(py)?;
        Ok((
            q,
            self.rho_or_start(py, rho)?,
            self.base_or_nominal(py, base)?,
        ))
    }

    fn base_or_nominal(
        &self,
        py: Python<'_>,
        base: Option<PyReadonlyArray2<'_, f64>>,
    ) -> PyResult<Pose> {
        Ok(base
            .map(|b| pose_arg(py, &b, "base"))
            .transpose()?
            .unwrap_or(self.scene.base_pose))
    }
}

fn group_name(g: Group) -> &'static str {
    match g {
        Group::Robot => "robot",
        Group::Object => "object",
        Group::Environment => "environment",
    }
}

#[pymethods]
impl PyScene {
    /// Load a scene file. `package_paths` adds `package://` search folders.
    #[staticmethod]
    #[pyo3(signature = (path, package_paths=None))]
    fn load(py: Python<'_>, path: PathBuf, package_paths: Option<Vec<PathBuf>>) -> PyResult<Self> {
        let opts = SceneOptions {
            package_paths: package_paths.unwrap_or_default(),
        };
        let scene = py.detach(|| Scene::load(&path, &opts)).py(py)?;
        Ok(PyScene {
            scene: Arc::new(scene),
        })
    }

    #[getter]
    fn name(&self) -> String {
        self.scene.name.clone()
    }

    /// The robot model.
    #[getter]
    fn robot(&self) -> PyRobot {
        PyRobot {
            model: self.scene.robot.clone(),
            ik: self.scene.ik().ok().cloned(),
        }
    }

    /// IK for a 4x4 tip pose **in the world** (the robot at the nominal base): the solution
    /// closest to `q_seed` (default: home); `collision_free` keeps only configurations free
    /// of collision with the object at `rho` (default: start).
    #[pyo3(signature = (pose, q_seed=None, rho=None, collision_free=false))]
    fn ik_near(
        &self,
        py: Python<'_>,
        pose: PyReadonlyArray2<'_, f64>,
        q_seed: Option<PyReadonlyArray1<'_, f64>>,
        rho: Option<PyReadonlyArray1<'_, f64>>,
        collision_free: bool,
    ) -> PyResult<PyIkResult> {
        let target = self.scene.base_pose.inverse() * pose_arg(py, &pose, "pose")?;
        let seed = q_seed
            .map(|s| vec_arg(&s))
            .unwrap_or_else(|| self.scene.home.clone());
        let rho = self.rho_or_start(py, rho)?;
        ik_near_impl(
            py,
            self.scene.ik().py(py)?,
            target,
            seed,
            collision_free.then(|| (self.scene.clone(), rho)),
        )
    }

    /// Every IK solution (K, dof) for a 4x4 tip pose in the world; `collision_free` as in `ik_near`.
    #[pyo3(signature = (pose, rho=None, collision_free=false))]
    fn ik_all<'py>(
        &self,
        py: Python<'py>,
        pose: PyReadonlyArray2<'py, f64>,
        rho: Option<PyReadonlyArray1<'py, f64>>,
        collision_free: bool,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let target = self.scene.base_pose.inverse() * pose_arg(py, &pose, "pose")?;
        let rho = self.rho_or_start(py, rho)?;
        ik_all_impl(
            py,
            self.scene.ik().py(py)?,
            target,
            collision_free.then(|| (self.scene.clone(), rho)),
        )
    }

    /// The cage test of a grasp (4x4 tip pose in the handle frame) at `rho` (default: start):
    /// a dict {caged, starts_in_collision, escaped, directions: [{direction, blocked_at}], extent}.
    #[pyo3(signature = (grasp, rho=None))]
    fn cage_test<'py>(
        &self,
        py: Python<'py>,
        grasp: PyReadonlyArray2<'py, f64>,
        rho: Option<PyReadonlyArray1<'py, f64>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let g = pose_arg(py, &grasp, "grasp")?;
        let rho = self.rho_or_start(py, rho)?;
        let sc = self.scene.clone();
        let opts = sc.grasps.cage.clone();
        let v = py.detach(|| {
            let mut d = sc.world.data();
            cage_core::caging::cage_test(
                &sc.world,
                &g,
                &rho,
                &opts,
                &mut rand_pcg::Pcg64Mcg::new(0xcafe),
                &mut d,
            )
        });
        py.import("json")?.call_method1(
            "loads",
            (serde_json::to_string(&v).map_err(|e| PyException::new_err(e.to_string()))?,),
        )
    }

    /// The robustness test: `copies` jittered copies of the grasp all cage (scene's [grasps] options).
    #[pyo3(signature = (grasp, rho=None, seed=0))]
    fn robust_test(
        &self,
        py: Python<'_>,
        grasp: PyReadonlyArray2<'_, f64>,
        rho: Option<PyReadonlyArray1<'_, f64>>,
        seed: u64,
    ) -> PyResult<bool> {
        let g = pose_arg(py, &grasp, "grasp")?;
        let rho = self.rho_or_start(py, rho)?;
        let sc = self.scene.clone();
        Ok(py.detach(|| {
            let mut d = sc.world.data();
            let o = &sc.grasps;
            cage_core::caging::robust_test(
                &sc.world,
                &g,
                &rho,
                &o.cage,
                &o.robust,
                &mut rand_pcg::Pcg64Mcg::new(seed as u128),
                &mut d,
            )
        }))
    }

    /// The contact test: every ±ε displacement of the object touches the hand.
    #[pyo3(signature = (grasp, rho=None))]
    fn contact_test(
        &self,
        py: Python<'_>,
        grasp: PyReadonlyArray2<'_, f64>,
        rho: Option<PyReadonlyArray1<'_, f64>>,
    ) -> PyResult<bool> {
        let g = pose_arg(py, &grasp, "grasp")?;
        let rho = self.rho_or_start(py, rho)?;
        let mut d = self.scene.world.data();
        Ok(cage_core::caging::contact_test(
            &self.scene.world,
            &g,
            &rho,
            &self.scene.grasps.contact,
            &mut d,
        ))
    }

    /// The seed grasp's tip pose in the world at `rho` (default: start), 4x4.
    #[pyo3(signature = (rho=None))]
    fn seed_grasp_in_world<'py>(
        &self,
        py: Python<'py>,
        rho: Option<PyReadonlyArray1<'py, f64>>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let rho = self.rho_or_start(py, rho)?;
        Ok(matrix_array(&self.scene.grasp_in_world(
            &self.scene.seed_grasp,
            &rho,
            &mut self.scene.object.data(),
        ))
        .into_pyarray(py))
    }

    /// The object's actuated joint names (the order of rho).
    #[getter]
    fn object_joint_names(&self) -> Vec<String> {
        self.scene.object.tree.joint_names()
    }

    /// The object's configuration range as a (k, 2) array.
    #[getter]
    fn object_range<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let l = self.scene.object.range();
        Array2::from_shape_fn((l.len(), 2), |(i, k)| if k == 0 { l[i].0 } else { l[i].1 })
            .into_pyarray(py)
    }

    #[getter]
    fn home<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        Array1::from(self.scene.home.clone()).into_pyarray(py)
    }

    #[getter]
    fn start<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        Array1::from(self.scene.start.clone()).into_pyarray(py)
    }

    #[getter]
    fn goal<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        Array1::from(self.scene.goal.clone()).into_pyarray(py)
    }

    /// Nominal base pose (4x4).
    #[getter]
    fn base_pose<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix_array(&self.scene.base_pose).into_pyarray(py)
    }

    /// The seed grasp: tip frame in the handle frame (4x4).
    #[getter]
    fn seed_grasp<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix_array(&self.scene.seed_grasp).into_pyarray(py)
    }

    /// The task frame T_rho: world pose of the handle link (4x4); default rho: the start.
    #[pyo3(signature = (rho=None))]
    fn task_frame<'py>(
        &self,
        py: Python<'py>,
        rho: Option<PyReadonlyArray1<'py, f64>>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let rho = self.rho_or_start(py, rho)?;
        let mut d = self.scene.object.data();
        Ok(matrix_array(&self.scene.object.task_frame(&rho, &mut d)).into_pyarray(py))
    }

    /// Whether the robot (joints q, at `base`, default nominal) collides with the obstacles,
    /// the object at rho (default: start) or itself.
    #[pyo3(signature = (q, rho=None, base=None))]
    fn in_collision(
        &self,
        py: Python<'_>,
        q: PyReadonlyArray1<'_, f64>,
        rho: Option<PyReadonlyArray1<'_, f64>>,
        base: Option<PyReadonlyArray2<'_, f64>>,
    ) -> PyResult<bool> {
        let (q, rho, base) = self.q_rho_base(py, &q, rho, base)?;
        let mut data = self.scene.world.data();
        Ok(self.scene.world.in_collision(&base, &q, &rho, &mut data))
    }

    /// `in_collision` for an (N, dof) array: a bool array, in parallel with the GIL released.
    #[pyo3(signature = (qs, rho=None, base=None))]
    fn in_collision_batch<'py>(
        &self,
        py: Python<'py>,
        qs: PyReadonlyArray2<'py, f64>,
        rho: Option<PyReadonlyArray1<'py, f64>>,
        base: Option<PyReadonlyArray2<'py, f64>>,
    ) -> PyResult<Bound<'py, PyArray1<bool>>> {
        let arr = qs.as_array();
        let d = arr.shape()[1];
        let dof = self.scene.robot.dof();
        if d != dof {
            return Err(exception_for(
                py,
                &cage_core::Error::Dimension {
                    what: "qs (N, dof)".into(),
                    expected: dof,
                    got: d,
                },
            ));
        }
        let flat: Vec<f64> = arr.iter().copied().collect();
        cage_core::error::check_finite_pub("qs", &flat).py(py)?;
        let rho = self.rho_or_start(py, rho)?;
        let base = self.base_or_nominal(py, base)?;
        let scene = self.scene.clone();
        let out: Vec<bool> = py.detach(move || {
            flat.par_chunks(d.max(1))
                .map_init(
                    || scene.world.data(),
                    |data: &mut CollisionData, q| scene.world.in_collision(&base, q, &rho, data),
                )
                .collect()
        });
        Ok(Array1::from(out).into_pyarray(py))
    }

    /// Every colliding pair at (q, rho): a list of dicts {a, a_group, b, b_group, distance}.
    #[pyo3(signature = (q, rho=None, base=None))]
    fn collision_report<'py>(
        &self,
        py: Python<'py>,
        q: PyReadonlyArray1<'py, f64>,
        rho: Option<PyReadonlyArray1<'py, f64>>,
        base: Option<PyReadonlyArray2<'py, f64>>,
    ) -> PyResult<Bound<'py, PyList>> {
        let (q, rho, base) = self.q_rho_base(py, &q, rho, base)?;
        let mut data = self.scene.world.data();
        let r = self.scene.world.report(&base, &q, &rho, &mut data);
        let list = PyList::empty(py);
        for c in r.contacts {
            let d = PyDict::new(py);
            d.set_item("a", c.a)?;
            d.set_item("a_group", group_name(c.a_group))?;
            d.set_item("b", c.b)?;
            d.set_item("b_group", group_name(c.b_group))?;
            d.set_item("distance", c.distance)?;
            list.append(d)?;
        }
        Ok(list)
    }

    /// Every collision shape placed at (q, rho), in the URDF convention (cylinders along z):
    /// a list of dicts {group, owner, kind, pose (4x4), and radius/length/half_extents or
    /// vertices/faces}. For independent checkers and custom pictures.
    #[pyo3(signature = (q, rho=None, base=None))]
    fn shapes<'py>(
        &self,
        py: Python<'py>,
        q: PyReadonlyArray1<'py, f64>,
        rho: Option<PyReadonlyArray1<'py, f64>>,
        base: Option<PyReadonlyArray2<'py, f64>>,
    ) -> PyResult<Bound<'py, PyList>> {
        let (q, rho, base) = self.q_rho_base(py, &q, rho, base)?;
        let mut data = self.scene.world.data();
        self.scene.world.place(&base, &q, &rho, &mut data);
        let list = PyList::empty(py);
        for s in self.scene.world.placed_shapes(&data) {
            let d = PyDict::new(py);
            d.set_item("group", group_name(s.group))?;
            d.set_item("owner", &s.owner)?;
            d.set_item("kind", s.kind.name())?;
            d.set_item("pose", matrix_array(&s.pose).into_pyarray(py))?;
            match s.kind {
                ShapeKind::Box { half_extents } => {
                    d.set_item("half_extents", half_extents.to_vec())?
                }
                ShapeKind::Cylinder { radius, length } | ShapeKind::Capsule { radius, length } => {
                    d.set_item("radius", radius)?;
                    d.set_item("length", length)?;
                }
                ShapeKind::Sphere { radius } => d.set_item("radius", radius)?,
                ShapeKind::Convex { vertices, faces } | ShapeKind::Trimesh { vertices, faces } => {
                    d.set_item(
                        "vertices",
                        vertices.iter().map(|v| v.to_vec()).collect::<Vec<_>>(),
                    )?;
                    d.set_item(
                        "faces",
                        faces.iter().map(|f| f.to_vec()).collect::<Vec<_>>(),
                    )?;
                }
            }
            list.append(d)?;
        }
        Ok(list)
    }

    /// The allowed-collision matrix: (link, link, reason) tuples never checked.
    #[getter]
    fn allowed_pairs<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyTuple>>> {
        self.scene
            .world
            .allowed()
            .iter()
            .map(|a| {
                let reason = serde_json::to_value(a.reason)
                    .ok()
                    .and_then(|v| v.as_str().map(String::from))
                    .unwrap_or_default();
                PyTuple::new(py, [a.a.clone(), a.b.clone(), reason])
            })
            .collect()
    }

    /// Extra pairs the scene allows (robot link, robot/object link or obstacle).
    #[getter]
    fn user_allowed_pairs(&self) -> Vec<(String, String)> {
        self.scene
            .spec
            .collision
            .allowed
            .iter()
            .map(|[a, b]| (a.clone(), b.clone()))
            .collect()
    }

    /// Collision padding (m).
    #[getter]
    fn margin(&self) -> f64 {
        self.scene.world.margin
    }

    /// The `cage check` summary as a dict.
    fn check<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let scene = self.scene.clone();
        let text = py
            .detach(move || serde_json::to_string(&scene.check()))
            .map_err(|e| PyException::new_err(e.to_string()))?;
        py.import("json")?.call_method1("loads", (text,))
    }

    /// Draw the scene to `path` (.svg or .png). `seed` also draws the hand at the seed grasp.
    #[pyo3(signature = (path, q=None, rho=None, view="all", seed=false))]
    fn render(
        &self,
        py: Python<'_>,
        path: PathBuf,
        q: Option<PyReadonlyArray1<'_, f64>>,
        rho: Option<PyReadonlyArray1<'_, f64>>,
        view: &str,
        seed: bool,
    ) -> PyResult<()> {
        let q = q
            .map(|q| vec_arg(&q))
            .unwrap_or_else(|| self.scene.home.clone());
        self.scene.robot.tree.check_q(&q, "q").py(py)?;
        let rho = self.rho_or_start(py, rho)?;
        let views = View::parse_list(view).py(py)?;
        let svg = scene_picture(
            &self.scene,
            &q,
            &rho,
            &PictureOptions {
                views,
                ghost: seed.then_some(self.scene.seed_grasp),
                hand_only: false,
            },
        )
        .py(py)?;
        py.detach(|| write_image(&svg, &path)).py(py)
    }

    fn __repr__(&self) -> String {
        format!(
            "Scene(name={:?}, robot={:?}, object={:?})",
            self.scene.name, self.scene.robot.tree.name, self.scene.object.tree.name
        )
    }
}

/// A grasp set: hand (tip-frame) poses in the handle frame, and which are contact grasps.
#[pyclass(name = "GraspSet", module = "cage", frozen)]
pub(crate) struct PyGraspSet {
    pub(crate) set: GraspSet,
    pub(crate) scene: Arc<Scene>,
}

#[pymethods]
impl PyGraspSet {
    /// Grow the scene's grasp set from its seed grasp (GIL released; `threads` workers, default
    /// all cores). The same seed gives the same set whatever the thread count.
    #[staticmethod]
    #[pyo3(signature = (scene, seed=0, size=None, contact_size=None, threads=None))]
    fn generate(
        py: Python<'_>,
        scene: &PyScene,
        seed: u64,
        size: Option<usize>,
        contact_size: Option<usize>,
        threads: Option<usize>,
    ) -> PyResult<Self> {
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
        let set = py
            .detach(|| {
                pool.install(|| GraspSet::generate(&sc, &sc.seed_grasp, &opts, seed, &NoProgress))
            })
            .py(py)?;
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
        py.import("json")?.call_method1(
            "loads",
            (serde_json::to_string(&self.set.stats)
                .map_err(|e| PyException::new_err(e.to_string()))?,),
        )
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

/// Convert a 4x4 pose to (xyz, quaternion w, x, y, z) — the order cage uses everywhere.
#[pyfunction]
fn matrix_to_xyz_quat_wxyz(
    py: Python<'_>,
    m: PyReadonlyArray2<'_, f64>,
) -> PyResult<(Vec<f64>, Vec<f64>)> {
    let p = pose_arg(py, &m, "matrix")?;
    let t = p.translation.vector;
    Ok((vec![t.x, t.y, t.z], cage_core::math::quat_wxyz(&p).to_vec()))
}

fn parse_solver(py: Python<'_>, s: &str) -> PyResult<SolverKind> {
    match s {
        "auto" => Ok(SolverKind::Auto),
        "numeric" => Ok(SolverKind::Numeric),
        "analytic" => Ok(SolverKind::Analytic),
        other => Err(exception_for(
            py,
            &cage_core::Error::Invalid {
                what: "solver".into(),
                message: format!("`{other}` is not auto, numeric or analytic"),
            },
        )),
    }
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
    m.add_class::<PyIkResult>()?;
    m.add_class::<PyGraspSet>()?;
    m.add_class::<plan::PyPlan>()?;
    m.add_function(wrap_pyfunction!(plan::plan, m)?)?;
    m.add_function(wrap_pyfunction!(plan::experiment, m)?)?;
    m.add_function(wrap_pyfunction!(plan::place, m)?)?;
    m.add_function(wrap_pyfunction!(matrix_to_xyz_quat_wxyz, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
