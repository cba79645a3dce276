//! `cage.RobotModel` (URDF arms: FK, Jacobians, IK, batches) and `cage.IkResult`.

use std::path::PathBuf;
use std::sync::Arc;

use crate::convert::{ArrayArg1, ArrayArg2, ArrayArg3};
use crate::convert::{enum_arg, matrix_array, pose_arg, poses_arg, vec_arg};
use crate::errors::{IntoPy, exception_for};
use cage_core::ik::{Ik, IkOptions, IkReport, IkSolver, IkWorkspace, Solutions};
use cage_core::math::{Pose, pose_to_matrix};
use cage_core::model::{KinData, LoadOptions, RobotModel, RobotOptions};
use cage_core::scene::Scene;
use numpy::ndarray::{Array1, Array2, Array3, Array4};
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArray3, PyArray4, PyReadonlyArray1, PyReadonlyArray2,
};
use pyo3::prelude::*;
use rayon::prelude::*;

/// A robot arm loaded from URDF: planned joints from `base_link` to `tip_link`, a rigid hand.
#[pyclass(name = "RobotModel", module = "cage", frozen)]
pub(crate) struct PyRobot {
    pub(crate) model: Arc<RobotModel>,
    /// `None` for arms with fewer than 6 planned joints (IK calls then raise).
    pub(crate) ik: Option<Arc<Ik>>,
    /// The options `ik` was built with (a scene made from this robot uses them too).
    pub(crate) ik_options: IkOptions,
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
            exception_for(
                py,
                &cage_core::error::needs_six_joints(
                    &self.model.tree.source,
                    &self.model.tree.name,
                    self.model.dof(),
                ),
            )
        })
    }
}

/// The outcome of one IK call: `solved`, the configuration `q` (None when not solved), the
/// residual and the iterations spent.
#[pyclass(name = "IkResult", module = "cage", frozen, get_all)]
pub(crate) struct PyIkResult {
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

pub(crate) fn ik_result(py: Python<'_>, r: &IkReport, q: &[f64]) -> PyIkResult {
    PyIkResult {
        solved: r.solved,
        q: r.solved
            .then(|| Array1::from(q.to_vec()).into_pyarray(py).unbind()),
        position_error: r.position_error,
        orientation_error: r.orientation_error,
        iterations: r.iterations,
    }
}

/// (solutions (N, dof) with NaN rows where unsolved, solved (N,)).
type BatchIk<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<bool>>);

/// Shared IK entry points over any solver (robot-level and scene-level).
pub(crate) fn ik_near_impl(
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

pub(crate) fn ik_all_impl<'py>(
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
        let mesh_mode: cage_core::geometry::MeshMode = enum_arg(py, "mesh", mesh)?;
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
            solver: enum_arg(py, "solver", solver)?,
            free_joints,
            ..Default::default()
        };
        ik_opts.validate().py(py)?;
        let ik = if model.dof() >= 6 {
            Some(Arc::new(Ik::new(model.clone(), &ik_opts).py(py)?))
        } else {
            None
        };
        Ok(PyRobot {
            model,
            ik,
            ik_options: ik_opts,
        })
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
        q: ArrayArg1<'py>,
        base: Option<ArrayArg2<'py>>,
    ) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let q = q.get(py, "q")?;
        let base = base.map(|a| a.get(py, "base")).transpose()?;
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
        qs: ArrayArg2<'py>,
        base: Option<ArrayArg2<'py>>,
    ) -> PyResult<Bound<'py, PyArray4<f64>>> {
        let qs = qs.get(py, "qs")?;
        let base = base.map(|a| a.get(py, "base")).transpose()?;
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
        q: ArrayArg1<'py>,
        base: Option<ArrayArg2<'py>>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = q.get(py, "q")?;
        let base = base.map(|a| a.get(py, "base")).transpose()?;
        let (q, base, mut data) = self.fk_args(py, &q, base.as_ref())?;
        Ok(matrix_array(&self.model.forward_kinematics(&q, &base, &mut data)).into_pyarray(py))
    }

    /// The tip's geometric Jacobian (6, dof): rows (linear; angular) in world axes.
    #[pyo3(signature = (q, base=None))]
    fn jacobian<'py>(
        &self,
        py: Python<'py>,
        q: ArrayArg1<'py>,
        base: Option<ArrayArg2<'py>>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = q.get(py, "q")?;
        let base = base.map(|a| a.get(py, "base")).transpose()?;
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
        pose: ArrayArg2<'_>,
        q_seed: ArrayArg1<'_>,
    ) -> PyResult<PyIkResult> {
        let pose = pose.get(py, "pose")?;
        let q_seed = q_seed.get(py, "q_seed")?;
        let target = pose_arg(py, &pose, "pose")?;
        ik_near_impl(py, self.ik(py)?, target, vec_arg(&q_seed), None)
    }

    /// Every distinct IK solution (K, dof) for a 4x4 tip pose in the base frame (K = 0: none).
    fn ik_all<'py>(
        &self,
        py: Python<'py>,
        pose: ArrayArg2<'py>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let pose = pose.get(py, "pose")?;
        let target = pose_arg(py, &pose, "pose")?;
        ik_all_impl(py, self.ik(py)?, target, None)
    }

    /// `ik_near` for (N, 4, 4) poses and (N, dof) or (dof,) seeds: (q (N, dof) with NaN rows
    /// where unsolved, solved (N,) bool). Parallel, GIL released.
    fn ik_near_batch<'py>(
        &self,
        py: Python<'py>,
        poses: ArrayArg3<'py>,
        seeds: Bound<'py, PyAny>,
    ) -> PyResult<BatchIk<'py>> {
        let poses = poses.get(py, "poses")?;
        let targets = poses_arg(py, &poses)?;
        let dof = self.model.dof();
        let n = targets.len();
        let seeds: Vec<f64> = if let Some(s2) = seeds.extract::<ArrayArg2<'py>>()?.ok() {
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
            let s1 = seeds.extract::<ArrayArg1<'py>>()?.get(py, "seeds")?;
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
        poses: ArrayArg3<'py>,
    ) -> PyResult<Vec<Bound<'py, PyArray2<f64>>>> {
        let poses = poses.get(py, "poses")?;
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
