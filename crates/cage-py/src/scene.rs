//! `cage.Scene`: a loaded scene (or one made from models in memory) and its queries.

use std::path::PathBuf;
use std::sync::Arc;

use crate::convert::{ArrayArg1, ArrayArg2};
use crate::convert::{matrix_array, pose_arg, seed_arg, to_py, vec_arg};
use crate::errors::{IntoPy, exception_for};
use crate::object::{PyObjectModel, obstacle_from_dict};
use crate::robot::{PyIkResult, PyRobot, ik_all_impl, ik_near_impl};
use cage_core::collision::{CollisionData, Group};
use cage_core::geometry::ShapeKind;
use cage_core::math::Pose;
use cage_core::render::{PictureOptions, View, scene_picture, write_image};
use cage_core::scene::{Scene, SceneOptions};
use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};
use rayon::prelude::*;

/// A scene: robot, articulated object, obstacles and a task, loaded from a TOML file.
#[pyclass(name = "Scene", module = "cage", frozen)]
pub(crate) struct PyScene {
    pub(crate) scene: Arc<Scene>,
}

impl PyScene {
    fn rho_or_start(
        &self,
        py: Python<'_>,
        rho: Option<numpy::PyReadonlyArray1<'_, f64>>,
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
        rho: Option<numpy::PyReadonlyArray1<'_, f64>>,
        base: Option<Bound<'_, PyAny>>,
    ) -> PyResult<(Vec<f64>, Vec<f64>, Pose)> {
        let q = vec_arg(q);
        self.scene.robot.tree.check_q(&q, "q").py(py)?;
        Ok((
            q,
            self.rho_or_start(py, rho)?,
            self.base_or_nominal(py, base)?,
        ))
    }

    fn base_or_nominal(&self, py: Python<'_>, base: Option<Bound<'_, PyAny>>) -> PyResult<Pose> {
        Ok(base
            .map(|b| crate::convert::base_arg(py, &self.scene, &b))
            .transpose()?
            .unwrap_or(self.scene.base_pose))
    }
}

/// One shape as a dict: {group, owner, kind, pose (4x4), and radius/length/half_extents or
/// vertices/faces}.
fn shape_dict<'py>(
    py: Python<'py>,
    group: &str,
    owner: &str,
    kind: &ShapeKind,
    pose: &Pose,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("group", group)?;
    d.set_item("owner", owner)?;
    d.set_item("kind", kind.name())?;
    d.set_item("pose", matrix_array(pose).into_pyarray(py))?;
    match kind {
        ShapeKind::Box { half_extents } => d.set_item("half_extents", half_extents.to_vec())?,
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
    Ok(d)
}

pub(crate) fn group_name(g: Group) -> &'static str {
    match g {
        Group::Robot => "robot",
        Group::Object => "object",
        Group::Environment => "environment",
    }
}

/// `path` itself when it exists or is not a bare name; else the bundled scene of that name
/// (from the installed package's assets, through `cage.scenes`); a bare name that is
/// neither is an error listing the bundled scenes.
fn bundled_or(py: Python<'_>, path: PathBuf) -> PyResult<PathBuf> {
    if path.exists() || path.extension().is_some() || path.components().count() != 1 {
        return Ok(path);
    }
    let scenes = py.import("cage.scenes")?;
    if let Ok(p) = scenes.call_method1("path", (path.to_string_lossy().into_owned(),)) {
        return p.extract();
    }
    let names: Vec<String> = scenes.call_method0("names")?.extract()?;
    Err(crate::errors::exception_for(
        py,
        &cage_core::Error::Io {
            path: path.clone(),
            source: std::io::Error::new(
                std::io::ErrorKind::NotFound,
                format!("no such file, nor a bundled scene ({})", names.join(", ")),
            ),
        },
    ))
}

#[pymethods]
impl PyScene {
    /// Load a scene file, or a bundled scene by name (`Scene.load("wam-easy")`, as
    /// `cage.scenes.load`). `package_paths` adds `package://` search folders.
    #[staticmethod]
    #[pyo3(signature = (path, package_paths=None))]
    fn load(py: Python<'_>, path: PathBuf, package_paths: Option<Vec<PathBuf>>) -> PyResult<Self> {
        let path = bundled_or(py, path)?;
        let opts = SceneOptions {
            package_paths: package_paths.unwrap_or_default(),
        };
        let scene = py.detach(|| Scene::load(&path, &opts)).py(py)?;
        Ok(PyScene {
            scene: Arc::new(scene),
        })
    }

    /// A scene made in memory, without a file: the robot (its base at `base`, 4x4, default
    /// identity; `home` default zeros clamped into the limits), the object, obstacles as
    /// dicts in the scene file's `[[obstacles]]` words (`{"name": ..., "box": [sx, sy, sz],
    /// "pose": 4x4 or {"xyz": ..., "rpy" | "quat_wxyz": ...}}`, or `sphere`, `cylinder`
    /// `{radius, length}` or [r, l], `mesh` path with `scale`, `urdf` path), the task from `start` to `goal` at `step` (through the object
    /// configurations `via`, in order, when given: a lever turned before the door opens), and the seed grasp
    /// (4x4, the tip frame in the handle frame; `None`: proposed from the geometry, as
    /// `cage.seed`'s best, and `seed_proposed` is true), `clearance` (m) the gap the whole
    /// task's free motions keep (default 0.01). Settings are the defaults; the
    /// grasp set is generated in memory (there is no file to cache it beside).
    #[staticmethod]
    #[pyo3(signature = (robot, object, start, goal, seed_grasp=None, step=0.05, obstacles=None, base=None, home=None, name="problem", margin=0.0, via=None, open_preshape=None, clearance=0.01))]
    #[allow(clippy::too_many_arguments)]
    fn from_models(
        py: Python<'_>,
        robot: &PyRobot,
        object: &PyObjectModel,
        start: ArrayArg1<'_>,
        goal: ArrayArg1<'_>,
        seed_grasp: Option<ArrayArg2<'_>>,
        step: f64,
        obstacles: Option<Vec<Bound<'_, PyDict>>>,
        base: Option<ArrayArg2<'_>>,
        home: Option<ArrayArg1<'_>>,
        name: &str,
        margin: f64,
        via: Option<ArrayArg2<'_>>,
        open_preshape: Option<std::collections::HashMap<String, f64>>,
        clearance: f64,
    ) -> PyResult<Self> {
        let seed_grasp = seed_grasp.map(|a| a.get(py, "seed_grasp")).transpose()?;
        let base = base.map(|a| a.get(py, "base")).transpose()?;
        let start = vec_arg(&start.get(py, "start")?);
        let goal = vec_arg(&goal.get(py, "goal")?);
        let home = home
            .map(|h| h.get(py, "home").map(|h| vec_arg(&h)))
            .transpose()?;
        let via: Option<Vec<Vec<f64>>> = via
            .map(|v| {
                v.get(py, "via").map(|v| {
                    v.as_array()
                        .rows()
                        .into_iter()
                        .map(|r| r.to_vec())
                        .collect()
                })
            })
            .transpose()?;
        let seed = seed_grasp
            .map(|g| pose_arg(py, &g, "seed_grasp"))
            .transpose()?;
        let base = base
            .map(|b| pose_arg(py, &b, "base"))
            .transpose()?
            .unwrap_or_else(Pose::identity);
        let obstacles = obstacles
            .unwrap_or_default()
            .iter()
            .enumerate()
            .map(|(i, d)| obstacle_from_dict(py, i, d))
            .collect::<PyResult<Vec<_>>>()?
            .concat();
        let mut b = cage_core::problem::Problem::builder(name)
            .robot(robot.model.clone(), base)
            .object(object.object.clone())
            .obstacles(obstacles)
            .ik(robot.ik_options.clone())
            .open_hand(open_preshape.unwrap_or_default())
            .collision(cage_core::collision::CollisionOptions {
                margin,
                clearance,
                ..Default::default()
            });
        if let Some(h) = home {
            b = b.home(h);
        }
        b = match via {
            Some(v) => {
                let mut points = vec![start];
                points.extend(v);
                points.push(goal);
                b.waypoints(points, step)
            }
            None => b.task(start, goal, step),
        };
        let problem = py.detach(|| b.build()).py(py)?;
        let scene = match seed {
            Some(g) => Scene::from_problem(problem, g),
            None => {
                let g = py
                    .detach(|| {
                        cage_core::seed::best(&problem, &cage_core::grasp::GraspOptions::default())
                    })
                    .py(py)?;
                Scene {
                    seed_proposed: true,
                    ..Scene::from_problem(problem, g)
                }
            }
        };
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
            ik_options: self.scene.ik_options.clone(),
        }
    }

    /// IK for a 4x4 tip pose **in the world** (the robot at the nominal base): the solution
    /// closest to `q_seed` (default: home); `collision_free` keeps only configurations free
    /// of collision with the object at `rho` (default: start).
    #[pyo3(signature = (pose, q_seed=None, rho=None, collision_free=false))]
    fn ik_near(
        &self,
        py: Python<'_>,
        pose: ArrayArg2<'_>,
        q_seed: Option<ArrayArg1<'_>>,
        rho: Option<ArrayArg1<'_>>,
        collision_free: bool,
    ) -> PyResult<PyIkResult> {
        let pose = pose.get(py, "pose")?;
        let q_seed = q_seed.map(|a| a.get(py, "q_seed")).transpose()?;
        let rho = rho.map(|a| a.get(py, "rho")).transpose()?;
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
        pose: ArrayArg2<'py>,
        rho: Option<ArrayArg1<'py>>,
        collision_free: bool,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let pose = pose.get(py, "pose")?;
        let rho = rho.map(|a| a.get(py, "rho")).transpose()?;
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
        grasp: ArrayArg2<'py>,
        rho: Option<ArrayArg1<'py>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let grasp = grasp.get(py, "grasp")?;
        let rho = rho.map(|a| a.get(py, "rho")).transpose()?;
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
                &mut cage_core::rng::stream(0, cage_core::rng::Stream::Query),
                &mut d,
            )
        });
        to_py(py, &v)
    }

    /// The robustness test: `copies` jittered copies of the grasp all cage (scene's [grasps] options).
    #[pyo3(signature = (grasp, rho=None, seed=0))]
    fn robust_test(
        &self,
        py: Python<'_>,
        grasp: ArrayArg2<'_>,
        rho: Option<ArrayArg1<'_>>,
        seed: i128,
    ) -> PyResult<bool> {
        let grasp = grasp.get(py, "grasp")?;
        let rho = rho.map(|a| a.get(py, "rho")).transpose()?;
        let seed = seed_arg(py, "seed", seed)?;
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
                &mut cage_core::rng::stream(seed, cage_core::rng::Stream::Query),
                &mut d,
            )
        }))
    }

    /// The contact test: every ±ε displacement of the object touches the hand.
    #[pyo3(signature = (grasp, rho=None))]
    fn contact_test(
        &self,
        py: Python<'_>,
        grasp: ArrayArg2<'_>,
        rho: Option<ArrayArg1<'_>>,
    ) -> PyResult<bool> {
        let grasp = grasp.get(py, "grasp")?;
        let rho = rho.map(|a| a.get(py, "rho")).transpose()?;
        let g = pose_arg(py, &grasp, "grasp")?;
        let rho = self.rho_or_start(py, rho)?;
        let sc = self.scene.clone();
        Ok(py.detach(|| {
            let mut d = sc.world.data();
            cage_core::caging::contact_test(&sc.world, &g, &rho, &sc.grasps.contact, &mut d)
        }))
    }

    /// The seed grasp's tip pose in the world at `rho` (default: start), 4x4.
    #[pyo3(signature = (rho=None))]
    fn seed_grasp_in_world<'py>(
        &self,
        py: Python<'py>,
        rho: Option<ArrayArg1<'py>>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let rho = rho.map(|a| a.get(py, "rho")).transpose()?;
        let rho = self.rho_or_start(py, rho)?;
        Ok(matrix_array(&self.scene.grasp_in_world(
            &self.scene.seed_grasp,
            &rho,
            &mut self.scene.object.data(),
        ))
        .into_pyarray(py))
    }

    /// The object's actuated joint names (the order of rho).
    /// The scene's `[[stages]]` (what `cage.task` plans by default), as dicts:
    /// `{name, <kind>: {...}}`; empty: one `open`.
    #[getter]
    fn stages<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        crate::convert::to_py(py, &self.scene.stages)
    }

    /// The scene's movable items' names.
    #[getter]
    fn items(&self) -> Vec<String> {
        self.scene.items.iter().map(|i| i.name.clone()).collect()
    }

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

    /// The object's path, (n, k): the start, the waypoints, the goal (n = 2 for a
    /// straight task).
    #[getter]
    fn waypoints<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let path = self.scene.path();
        let p = path.points();
        Array2::from_shape_fn((p.len(), p[0].len()), |(i, j)| p[i][j]).into_pyarray(py)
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

    /// Whether the scene file had no `[seed_grasp]` and the seed was proposed at load
    /// (`cage.seed`'s best).
    /// The hand: `joints` (the hand joints a task moves), `preshape` and `open` (their
    /// values at the caging preshape and open), `open_from` (per joint: `given`, `lower`,
    /// `upper` or `kept`: how the open value was decided).
    #[getter]
    fn hand<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let h = &self.scene.problem.hand;
        let d = PyDict::new(py);
        d.set_item("joints", h.joints.clone())?;
        d.set_item("preshape", h.preshape.clone())?;
        d.set_item("open", h.open.clone())?;
        let from: Vec<&str> = h.open_from.iter().map(|f| f.name()).collect();
        d.set_item("open_from", from)?;
        Ok(d)
    }

    #[getter]
    fn seed_proposed(&self) -> bool {
        self.scene.seed_proposed
    }

    /// The task frame T_rho: world pose of the handle link (4x4); default rho: the start.
    #[pyo3(signature = (rho=None))]
    fn task_frame<'py>(
        &self,
        py: Python<'py>,
        rho: Option<ArrayArg1<'py>>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let rho = rho.map(|a| a.get(py, "rho")).transpose()?;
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
        q: ArrayArg1<'_>,
        rho: Option<ArrayArg1<'_>>,
        base: Option<Bound<'_, PyAny>>,
    ) -> PyResult<bool> {
        let q = q.get(py, "q")?;
        let rho = rho.map(|a| a.get(py, "rho")).transpose()?;
        let (q, rho, base) = self.q_rho_base(py, &q, rho, base)?;
        let mut data = self.scene.world.data();
        Ok(self.scene.world.in_collision(&base, &q, &rho, &mut data))
    }

    /// `in_collision` for an (N, dof) array: a bool array, in parallel with the GIL released.
    #[pyo3(signature = (qs, rho=None, base=None))]
    fn in_collision_batch<'py>(
        &self,
        py: Python<'py>,
        qs: ArrayArg2<'py>,
        rho: Option<ArrayArg1<'py>>,
        base: Option<Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<bool>>> {
        let qs = qs.get(py, "qs")?;
        let rho = rho.map(|a| a.get(py, "rho")).transpose()?;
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

    /// Whether no arm configuration with its tip at `tip` (4x4, world) is collision-free:
    /// a shape that the tip's pose alone places (the hand, the flange, a ball at a
    /// spherical wrist's centre) lies deeper in an obstacle than the margin plus the IK
    /// tolerances. The planners skip such targets before solving; the object is not
    /// tested.
    fn tip_blocked(&self, py: Python<'_>, tip: ArrayArg2<'_>) -> PyResult<bool> {
        let tip = tip.get(py, "tip")?;
        let tip = pose_arg(py, &tip, "tip")?;
        let o = &self.scene.ik_options;
        Ok(self.scene.world.tip_blocked(
            &tip,
            cage_core::collision::Contacts::All,
            (o.position_tolerance, o.orientation_tolerance),
        ))
    }

    /// Every colliding pair at (q, rho): a list of dicts {a, a_group, b, b_group, distance}.
    #[pyo3(signature = (q, rho=None, base=None))]
    fn collision_report<'py>(
        &self,
        py: Python<'py>,
        q: ArrayArg1<'py>,
        rho: Option<ArrayArg1<'py>>,
        base: Option<Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyList>> {
        let q = q.get(py, "q")?;
        let rho = rho.map(|a| a.get(py, "rho")).transpose()?;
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
        q: ArrayArg1<'py>,
        rho: Option<ArrayArg1<'py>>,
        base: Option<Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyList>> {
        let q = q.get(py, "q")?;
        let rho = rho.map(|a| a.get(py, "rho")).transpose()?;
        let (q, rho, base) = self.q_rho_base(py, &q, rho, base)?;
        let mut data = self.scene.world.data();
        self.scene.world.place(&base, &q, &rho, &mut data);
        let list = PyList::empty(py);
        for s in self.scene.world.placed_shapes(&data) {
            list.append(shape_dict(
                py,
                group_name(s.group),
                &s.owner,
                s.kind,
                &s.pose,
            )?)?;
        }
        Ok(list)
    }

    /// The shapes of the scene's movable items (`[[items]]`), each in its item's frame: a
    /// list of dicts as `shapes` gives, with group "item", owner the item's name, and
    /// `pose` the shape's origin in the item frame (the item's world pose comes from
    /// `cage.motion`'s `item_poses`).
    fn item_shapes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for item in self.scene.items.iter() {
            for c in &item.colliders {
                list.append(shape_dict(
                    py,
                    "item",
                    &item.name,
                    &c.spec.kind,
                    &c.spec.origin,
                )?)?;
            }
        }
        Ok(list)
    }

    /// The pose of every shape `shapes` lists (same order) at each of N configurations:
    /// `qs` (N, dof), `rhos` (N, k) (default: start), one `base` (default: nominal). An
    /// (N, shapes, 4, 4) array: what a viewer or recording moves along a plan.
    #[pyo3(signature = (qs, rhos=None, base=None))]
    fn shape_poses<'py>(
        &self,
        py: Python<'py>,
        qs: ArrayArg2<'py>,
        rhos: Option<ArrayArg2<'py>>,
        base: Option<Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, numpy::PyArray4<f64>>> {
        let qs = qs.get(py, "qs")?;
        let rhos = rhos.map(|a| a.get(py, "rhos")).transpose()?;
        let qs = qs.as_array();
        let n = qs.nrows();
        let rhos: Vec<Vec<f64>> = match &rhos {
            Some(r) => {
                let r = r.as_array();
                if r.nrows() != n {
                    return Err(exception_for(
                        py,
                        &cage_core::Error::Dimension {
                            what: "rhos (N, k): rows, one per row of qs".into(),
                            expected: n,
                            got: r.nrows(),
                        },
                    ));
                }
                r.rows().into_iter().map(|x| x.to_vec()).collect()
            }
            None => vec![self.scene.start.clone(); n],
        };
        let base = self.base_or_nominal(py, base)?;
        let mut data = self.scene.world.data();
        let mut out: Option<numpy::ndarray::Array4<f64>> = None;
        for (i, rho) in rhos.iter().enumerate() {
            let q: Vec<f64> = qs.row(i).to_vec();
            self.scene
                .robot
                .tree
                .check_q(&q, &format!("qs[{i}]"))
                .py(py)?;
            self.scene
                .object
                .check_rho(rho, &format!("rhos[{i}]"))
                .py(py)?;
            self.scene.world.place(&base, &q, rho, &mut data);
            let placed = self.scene.world.placed_shapes(&data);
            let arr =
                out.get_or_insert_with(|| numpy::ndarray::Array4::zeros((n, placed.len(), 4, 4)));
            for (j, s) in placed.iter().enumerate() {
                arr.slice_mut(numpy::ndarray::s![i, j, .., ..])
                    .assign(&matrix_array(&s.pose));
            }
        }
        let count = self.scene.world.placed_shapes(&data).len();
        Ok(out
            .unwrap_or_else(|| numpy::ndarray::Array4::zeros((0, count, 4, 4)))
            .into_pyarray(py))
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
        self.scene.collision.allowed.clone()
    }

    /// Collision padding (m).
    #[getter]
    fn margin(&self) -> f64 {
        self.scene.world.margin
    }

    /// The gap (m) the whole task's free motions keep from the obstacles, the object and the
    /// items (`[collision] clearance`, `from_models(clearance=)`).
    #[getter]
    fn clearance(&self) -> f64 {
        self.scene.world.clearance()
    }

    /// The `cage check` summary as a dict.
    fn check<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let scene = self.scene.clone();
        let report = py.detach(move || scene.check());
        to_py(py, &report)
    }

    /// Draw the scene to `path` (.svg or .png). `seed` also draws the hand at the seed grasp.
    #[pyo3(signature = (path, q=None, rho=None, view="all", seed=false))]
    fn render(
        &self,
        py: Python<'_>,
        path: PathBuf,
        q: Option<ArrayArg1<'_>>,
        rho: Option<ArrayArg1<'_>>,
        view: &str,
        seed: bool,
    ) -> PyResult<()> {
        let q = q.map(|a| a.get(py, "q")).transpose()?;
        let rho = rho.map(|a| a.get(py, "rho")).transpose()?;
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
