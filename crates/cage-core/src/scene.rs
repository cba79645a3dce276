//! Scene files: one task for one robot, as TOML — the loader at the edge.
//!
//! Entry points: [`Scene::load`] (read, resolve paths relative to the file, build the
//! [`Problem`] and read the settings of every algorithm), [`SceneFile`] (the serde schema,
//! `deny_unknown_fields`), [`Scene::check`] (the summary behind `cage check`),
//! [`Scene::grasp_set`] (the grasp set cached beside the file). A [`Scene`] is a
//! [`Problem`] (it dereferences to one) plus the seed grasp and the settings; nothing in
//! the algorithms imports this module. Every field and its default is documented in
//! `docs/scene-format.md`.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::collision::{AllowedPair, CollisionOptions, Contact, Obstacle};
use crate::error::{Error, Result, check_finite};
use crate::experiment::PlacementRegion;
use crate::geometry::{MeshMode, ShapeKind};
use crate::grasp::{GraspOptions, GraspSet, GraspSource, Progress};
use crate::ik::{IkOptions, IkSolver, IkWorkspace, collision_free};
use crate::item::Item;
use crate::math::{Pose, Real, pose_from_xyz_quat_wxyz, pose_from_xyz_rpy, quat_wxyz};
use crate::model::{KinematicTree, LoadOptions, RobotModel, RobotOptions};
use crate::object::ArticulatedObject;
use crate::planning::{MOVED_KEYS, PlannerSettings, Stage, StageKind, Target, TrajectorySettings};
use crate::problem::{Problem, TaskCollision};

/// A pose as written in a scene: `xyz` plus either `rpy` (URDF convention) or `quat_wxyz`.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PoseSpec {
    #[serde(default)]
    pub xyz: [Real; 3],
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rpy: Option<[Real; 3]>,
    /// Quaternion in w, x, y, z order.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub quat_wxyz: Option<[Real; 4]>,
}

impl PoseSpec {
    /// The pose, or an error naming `element` in `file`.
    pub fn to_pose(&self, file: &str, element: &str) -> Result<Pose> {
        check_finite(file, &format!("{element}.xyz"), &self.xyz)?;
        match (self.rpy, self.quat_wxyz) {
            (Some(_), Some(_)) => Err(Error::Scene {
                file: file.into(),
                message: format!("{element}: give `rpy` or `quat_wxyz`, not both"),
            }),
            (Some(rpy), None) => {
                check_finite(file, &format!("{element}.rpy"), &rpy)?;
                Ok(pose_from_xyz_rpy(self.xyz, rpy))
            }
            (None, Some(q)) => {
                check_finite(file, &format!("{element}.quat_wxyz"), &q)?;
                pose_from_xyz_quat_wxyz(self.xyz, q).map_err(|e| Error::Scene {
                    file: file.into(),
                    message: format!("{element}: {e}"),
                })
            }
            (None, None) => Ok(pose_from_xyz_rpy(self.xyz, [0.0; 3])),
        }
    }

    /// The spec of a pose (xyz + w,x,y,z quaternion).
    pub fn from_pose(p: &Pose) -> Self {
        let t = p.translation.vector;
        PoseSpec {
            xyz: [t.x, t.y, t.z],
            rpy: None,
            quat_wxyz: Some(quat_wxyz(p)),
        }
    }
}

/// `[robot]`: the arm, its hand and where it stands.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// URDF file, relative to the scene file.
    pub urdf: PathBuf,
    pub base_link: String,
    pub tip_link: String,
    /// Default: the tip link and every link below it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hand_links: Option<Vec<String>>,
    /// Hand joint values by name (the fingers stay at this shape while planning).
    #[serde(default)]
    pub preshape: HashMap<String, Real>,
    /// `[lower, upper]` of hand joints that `cage seed` may choose (it tries a few
    /// preshapes evenly across them, and `--write` keeps the best in `preshape`).
    #[serde(default, skip_serializing_if = "HashMap::is_empty")]
    pub preshape_range: HashMap<String, [Real; 2]>,
    /// Hand joint values of the open hand, which approaches and leaves a grasp (joints left
    /// out open to the limit that moves their geometry farthest from the approach axis, or
    /// stay; see [`crate::hand`]). The value of the preshape itself keeps a joint still: a
    /// hook that slides onto its handle.
    #[serde(default, skip_serializing_if = "HashMap::is_empty")]
    pub open_preshape: HashMap<String, Real>,
    /// Nominal pose of the base link in the world.
    #[serde(default)]
    pub base_pose: PoseSpec,
    /// Home configuration (default: zeros clamped into the limits).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub home: Option<Vec<Real>>,
}

/// `[object]`: the articulated object.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectSpec {
    pub urdf: PathBuf,
    /// Actuated joints, in the order of the configuration vector rho.
    pub joints: Vec<String>,
    /// The link whose frame is the task frame.
    pub handle_link: String,
    #[serde(default)]
    pub pose: PoseSpec,
}

/// A cylinder's size.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CylinderSpec {
    pub radius: Real,
    pub length: Real,
}

/// `[[obstacles]]`: one static obstacle; exactly one of `box`, `cylinder`, `sphere`,
/// `mesh`, `urdf`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleSpec {
    pub name: String,
    #[serde(default)]
    pub pose: PoseSpec,
    /// Full sizes (x, y, z), centred on the pose.
    #[serde(default, rename = "box", skip_serializing_if = "Option::is_none")]
    pub box_size: Option<[Real; 3]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cylinder: Option<CylinderSpec>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sphere: Option<Real>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mesh: Option<PathBuf>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scale: Option<[Real; 3]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub urdf: Option<PathBuf>,
}

/// `[[items]]`: a movable item (a cup): the keys of an obstacle (its shapes; `pose` where it
/// first rests) and `grip`, the hand's tip frame in the item's frame while it is held.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ItemSpec {
    pub grip: PoseSpec,
    #[serde(flatten)]
    pub body: ObstacleSpec,
}

/// `[[stages]]`: one stage of the whole task (`cage task`). `kind` is `open`, `close`,
/// `move`, `carry` or `release`; `to` is the object's joint values (`open`, default the
/// task's goal; `close`, default its start), `"home"`, joint values or a tip pose
/// `{ xyz, rpy | quat_wxyz }` (`move`), the item's pose (`carry`, with `item`).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StageSpec {
    pub kind: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub to: Option<TargetSpec>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub item: Option<String>,
}

/// A stage's `to`: a word (`home`), numbers, or a pose.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(untagged)]
pub enum TargetSpec {
    Word(String),
    Values(Vec<Real>),
    Pose(PoseSpec),
}

impl StageSpec {
    /// The stage, or an error naming `stages[k]` in `file` and the field. `problem` gives
    /// the defaults of `open` and `close`.
    pub fn to_stage(&self, file: &str, k: usize, problem: &Problem) -> Result<Stage> {
        let element = format!("stages[{k}] ({})", self.kind);
        let bad = |message: String| Error::Scene {
            file: file.into(),
            message: format!("{element}: {message}"),
        };
        let no_item = || match &self.item {
            Some(_) => Err(bad("`item` belongs to a `carry` stage".into())),
            None => Ok(()),
        };
        let values = |default: &[Real]| -> Result<Vec<Real>> {
            match &self.to {
                None => Ok(default.to_vec()),
                Some(TargetSpec::Values(v)) => {
                    check_finite(file, &format!("{element}.to"), v)?;
                    Ok(v.clone())
                }
                Some(_) => Err(bad(
                    "`to` must be the object's joint values, e.g. [1.2]".into()
                )),
            }
        };
        let pose = |p: &PoseSpec| p.to_pose(file, &format!("{element}.to"));
        let kind = match self.kind.as_str() {
            "open" => {
                no_item()?;
                StageKind::Open {
                    to: values(&problem.goal)?,
                }
            }
            "close" => {
                no_item()?;
                StageKind::Close {
                    to: values(&problem.start)?,
                }
            }
            "move" => {
                no_item()?;
                let to = match &self.to {
                    None => {
                        return Err(bad(
                            "needs `to`: \"home\", joint values or a tip pose".into()
                        ));
                    }
                    Some(TargetSpec::Word(w)) if w == "home" => Target::Home,
                    Some(TargetSpec::Word(w)) => {
                        return Err(bad(format!("to = \"{w}\": the one word is \"home\"")));
                    }
                    Some(TargetSpec::Values(v)) => {
                        check_finite(file, &format!("{element}.to"), v)?;
                        Target::Joints(v.clone())
                    }
                    Some(TargetSpec::Pose(p)) => Target::Tip(pose(p)?),
                };
                StageKind::Move { to }
            }
            "carry" => {
                let item = self
                    .item
                    .clone()
                    .ok_or_else(|| bad("needs `item`: the name of one of [[items]]".into()))?;
                let to = match &self.to {
                    Some(TargetSpec::Pose(p)) => pose(p)?,
                    _ => {
                        return Err(bad(
                            "needs `to`: the item's pose { xyz = [..], rpy = [..] }".into(),
                        ));
                    }
                };
                StageKind::Carry { item, to }
            }
            "release" => {
                no_item()?;
                if self.to.is_some() {
                    return Err(bad("a `release` stage takes no `to`".into()));
                }
                StageKind::Release
            }
            other => {
                return Err(Error::UnknownName {
                    file: format!("{file}: {element}.kind"),
                    kind: "stage kind",
                    name: other.to_string(),
                    known: ["open", "close", "move", "carry", "release"]
                        .iter()
                        .map(|s| s.to_string())
                        .collect(),
                });
            }
        };
        let mut stage = Stage {
            name: String::new(),
            kind,
        };
        stage.name = match &self.name {
            Some(n) => n.clone(),
            None => match &stage.kind {
                StageKind::Carry { item, .. } => format!("carry {item}"),
                k => k.label().to_string(),
            },
        };
        Ok(stage)
    }
}

/// `[task]`: move the object from `start` to `goal`, or along `waypoints` (the first is
/// the start, the last the goal: `[[0, 0], [0.8, 0], [0.8, 1.0]]` turns a lever, then
/// opens the door holding it).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskSpec {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start: Option<Vec<Real>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub goal: Option<Vec<Real>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub waypoints: Option<Vec<Vec<Real>>>,
    /// Path step of the discrete planner (rad or m per step). Default 0.05.
    #[serde(default = "default_step")]
    pub step: Real,
}

impl TaskSpec {
    /// The task's points: `[start, goal]`, or the waypoints. Errors name the file and the
    /// field: neither or both forms given, or fewer than two waypoints.
    pub fn points(&self, file: &str) -> Result<Vec<Vec<Real>>> {
        let bad = |message: &str| Error::Scene {
            file: file.into(),
            message: format!("[task]: {message}"),
        };
        match (&self.start, &self.goal, &self.waypoints) {
            (Some(s), Some(g), None) => Ok(vec![s.clone(), g.clone()]),
            (None, None, Some(w)) if w.len() >= 2 => Ok(w.clone()),
            (None, None, Some(w)) => Err(bad(&format!(
                "`waypoints` has {} point(s); give at least two (the start and the goal)",
                w.len()
            ))),
            (_, _, Some(_)) => Err(bad(
                "give either `start` and `goal`, or `waypoints` (its first point is the start, its last the goal), not both",
            )),
            (None, _, None) => Err(bad("needs `start` (or `waypoints`)")),
            (_, None, None) => Err(bad("needs `goal` (or `waypoints`)")),
        }
    }
}

fn default_step() -> Real {
    0.05
}

/// `[seed_grasp]`: the one human-given grasp, the tip frame's pose in the handle frame.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SeedGraspSpec {
    #[serde(flatten)]
    pub pose: PoseSpec,
}

/// `[collision]`: collision options.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CollisionSpec {
    /// Padding (m): closer than this counts as contact. Default 0.
    #[serde(default)]
    pub margin: Real,
    /// Random configurations sampled for always-colliding link pairs. Default 1000.
    #[serde(default = "default_acm_samples")]
    pub acm_samples: usize,
    /// Pairs never checked: [robot link, robot link | object link | obstacle].
    #[serde(default)]
    pub allowed: Vec<[String; 2]>,
    /// Mesh representation: "convex_hull" (default) or "trimesh".
    #[serde(default)]
    pub mesh: MeshMode,
    /// The gap (m, in [0, 0.1]) the whole task's free motions keep from the obstacles, the
    /// object and the items, and its straight lines for every link but the hand (see
    /// [`CollisionOptions::clearance`]). Default 0.01.
    #[serde(default = "default_clearance")]
    pub clearance: Real,
}

fn default_clearance() -> Real {
    crate::collision::DEFAULT_CLEARANCE
}

fn default_acm_samples() -> usize {
    1000
}

impl Default for CollisionSpec {
    fn default() -> Self {
        CollisionSpec {
            margin: 0.0,
            acm_samples: default_acm_samples(),
            allowed: Vec::new(),
            mesh: MeshMode::ConvexHull,
            clearance: default_clearance(),
        }
    }
}

/// The whole scene file.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    /// Default: the file's stem.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    #[serde(default)]
    pub description: String,
    /// Folders searched for `package://` URIs, relative to the scene file.
    #[serde(default)]
    pub package_paths: Vec<PathBuf>,
    pub robot: RobotSpec,
    pub object: ObjectSpec,
    #[serde(default)]
    pub obstacles: Vec<ObstacleSpec>,
    /// Movable items (a cup a `carry` stage moves).
    #[serde(default)]
    pub items: Vec<ItemSpec>,
    pub task: TaskSpec,
    /// The stages of the whole task (`cage task`); none: open the object to the task's goal.
    #[serde(default)]
    pub stages: Vec<StageSpec>,
    /// Limits and sampling of timed trajectories (see [`TrajectorySettings`]).
    #[serde(default)]
    pub limits: TrajectorySettings,
    /// How plans are played in physics (see [`crate::sim::SimSettings`]).
    #[serde(default)]
    pub sim: crate::sim::SimSettings,
    /// Optional: without it, a seed is proposed from the geometry ([`crate::seed`]).
    #[serde(default)]
    pub seed_grasp: Option<SeedGraspSpec>,
    #[serde(default)]
    pub placement: PlacementRegion,
    #[serde(default)]
    pub collision: CollisionSpec,
    /// Inverse kinematics options (see [`IkOptions`]).
    #[serde(default)]
    pub ik: IkOptions,
    /// Grasp-set generation options (see [`GraspOptions`]).
    #[serde(default)]
    pub grasps: GraspOptions,
    /// Planner settings (see [`PlannerSettings`]): `[planner]` and its `[planner.discrete]`,
    /// `[planner.randomized]`, `[planner.fixed]` tables.
    #[serde(default)]
    pub planner: PlannerSettings,
}

/// Options that come from outside the scene file (CLI flags, Python arguments).
#[derive(Debug, Clone, Default)]
pub struct SceneOptions {
    /// Extra `package://` search folders, searched after the scene's own.
    pub package_paths: Vec<PathBuf>,
}

/// A loaded scene: the [`Problem`] it describes, the seed grasp and the settings of every
/// algorithm. Dereferences to its problem, so `&scene` is accepted wherever a `&Problem` is.
#[derive(Debug, Clone)]
pub struct Scene {
    pub name: String,
    /// The scene file (`None` for a scene made in code, [`Scene::from_problem`]).
    pub path: Option<PathBuf>,
    pub problem: Problem,
    /// The seed grasp: tip frame in the handle frame.
    pub seed_grasp: Pose,
    /// Whether the file had no `[seed_grasp]` and the seed was proposed at load
    /// ([`crate::seed::propose`], its best).
    pub seed_proposed: bool,
    /// `[grasps]`.
    pub grasps: GraspOptions,
    /// `[planner]`.
    pub planner: PlannerSettings,
    /// `[placement]`.
    pub placement: PlacementRegion,
    /// `[[stages]]` (empty: the task's one `open`).
    pub stages: Vec<Stage>,
    /// `[limits]`: limits and sampling of timed trajectories.
    pub limits: TrajectorySettings,
    /// `[sim]`: physics execution.
    pub sim: crate::sim::SimSettings,
    /// `[robot] preshape_range`: hand joints `cage seed` may set, by name (sorted).
    pub preshape_range: std::collections::BTreeMap<String, (Real, Real)>,
    /// The options the scene was loaded with (to load it again at another preshape).
    pub options: SceneOptions,
}

impl std::ops::Deref for Scene {
    type Target = Problem;
    fn deref(&self) -> &Problem {
        &self.problem
    }
}

impl Scene {
    /// Loads a scene file and everything it names.
    pub fn load(path: impl AsRef<Path>, opts: &SceneOptions) -> Result<Self> {
        let path = path.as_ref();
        let text = crate::io::read_text(path, crate::io::MAX_MODEL_FILE_BYTES)?;
        Self::from_toml(&text, path, opts)
    }

    /// A scene from TOML text, as if it were the file `path` (relative paths in it resolve
    /// from `path`'s folder; the file itself is not read).
    pub fn from_toml(text: &str, path: impl AsRef<Path>, opts: &SceneOptions) -> Result<Self> {
        let path = path.as_ref();
        let file = path.display().to_string();
        let spec = parse_scene(text, &file)?;
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        let name = spec.name.clone().unwrap_or_else(|| {
            path.file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default()
        });
        Self::from_spec(spec, name, path.to_path_buf(), &dir, opts)
    }

    fn from_spec(
        spec: SceneFile,
        name: String,
        path: PathBuf,
        dir: &Path,
        opts: &SceneOptions,
    ) -> Result<Self> {
        let file = path.display().to_string();
        let mut package_paths: Vec<PathBuf> =
            spec.package_paths.iter().map(|p| dir.join(p)).collect();
        package_paths.extend(opts.package_paths.iter().cloned());
        let load = |frozen: HashMap<String, Real>| LoadOptions {
            frozen,
            package_paths: package_paths.clone(),
            mesh_mode: spec.collision.mesh,
        };
        let robot = RobotModel::from_urdf_file(
            named_file(&file, "[robot] urdf", dir, &spec.robot.urdf)?,
            &RobotOptions {
                base_link: spec.robot.base_link.clone(),
                tip_link: spec.robot.tip_link.clone(),
                hand_links: spec.robot.hand_links.clone(),
                load: load(spec.robot.preshape.clone()),
            },
        )?;
        let mut preshape_range = std::collections::BTreeMap::new();
        for (joint, [lo, hi]) in &spec.robot.preshape_range {
            let bad = |message: String| Error::Scene {
                file: file.clone(),
                message: format!("[robot] preshape_range.{joint}: {message}"),
            };
            if !robot.tree.frozen.iter().any(|(n, _)| n == joint) {
                return Err(bad(format!(
                    "is not a hand joint of `{}` (frozen joints: {:?})",
                    robot.tree.name,
                    robot.tree.frozen.iter().map(|f| &f.0).collect::<Vec<_>>()
                )));
            }
            if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                return Err(bad(format!(
                    "[{lo}, {hi}] is not a range (finite, lower <= upper)"
                )));
            }
            preshape_range.insert(joint.clone(), (*lo, *hi));
        }
        let base_pose = spec.robot.base_pose.to_pose(&file, "robot.base_pose")?;
        let object_pose = spec.object.pose.to_pose(&file, "object.pose")?;
        let object = ArticulatedObject::from_urdf_file(
            named_file(&file, "[object] urdf", dir, &spec.object.urdf)?,
            &spec.object.joints,
            &spec.object.handle_link,
            object_pose,
            &load(HashMap::new()),
        )?;
        let mut obstacles = Vec::new();
        for (i, o) in spec.obstacles.iter().enumerate() {
            let element = format!("obstacles[{i}] `{}`", o.name);
            obstacles.extend(o.build(&element, &file, dir, &load(HashMap::new()))?);
        }
        let mut items = Vec::new();
        for (i, it) in spec.items.iter().enumerate() {
            let element = format!("items[{i}] `{}`", it.body.name);
            let parts = it.body.build(&element, &file, dir, &load(HashMap::new()))?;
            let pose = it.body.pose.to_pose(&file, &format!("{element}.pose"))?;
            let grip = it.grip.to_pose(&file, &format!("{element}.grip"))?;
            let inv = pose.inverse();
            let colliders = parts
                .iter()
                .flat_map(|o| o.colliders.iter().map(move |c| c.moved(&(inv * o.pose))))
                .collect();
            let body = Obstacle {
                name: it.body.name.clone(),
                pose,
                colliders,
            };
            items.push(Item::new(it.body.name.clone(), body, grip)?);
        }
        let seed_grasp = spec
            .seed_grasp
            .as_ref()
            .map(|sg| sg.pose.to_pose(&file, "seed_grasp"))
            .transpose()?;
        spec.placement
            .validate()
            .map_err(|e| in_section(e, &file, "placement"))?;
        spec.ik.validate().map_err(|e| in_section(e, &file, "ik"))?;
        spec.grasps
            .validate()
            .map_err(|e| in_section(e, &file, "grasps"))?;
        spec.planner
            .validate(robot.dof())
            .map_err(|e| in_section(e, &file, "planner"))?;
        let mut builder = Problem::builder(name.clone())
            .robot(robot, base_pose)
            .object(object)
            .obstacles(obstacles)
            .items(items)
            .collision(CollisionOptions {
                margin: spec.collision.margin,
                allowed: spec
                    .collision
                    .allowed
                    .iter()
                    .map(|[a, b]| (a.clone(), b.clone()))
                    .collect(),
                acm_samples: spec.collision.acm_samples,
                clearance: spec.collision.clearance,
            })
            .ik(spec.ik.clone())
            .open_hand(spec.robot.open_preshape.clone());
        if let Some(h) = &spec.robot.home {
            builder = builder.home(h.clone());
        }
        let mut points = spec.task.points(&file)?;
        builder = if spec.task.waypoints.is_some() {
            builder.waypoints(points, spec.task.step)
        } else {
            let goal = points.pop().expect("two points");
            let start = points.pop().expect("two points");
            builder.task(start, goal, spec.task.step)
        };
        let problem = builder.build().map_err(|e| {
            if e.to_string().contains("open_preshape") {
                Error::Scene {
                    file: file.clone(),
                    message: format!("[robot] {e}"),
                }
            } else {
                problem_error(e, &file)
            }
        })?;
        spec.limits
            .validate(problem.robot.dof())
            .map_err(|e| in_section(e, &file, "limits"))?;
        spec.sim
            .validate(&problem)
            .map_err(|e| in_section(e, &file, "sim"))?;
        let stages = spec
            .stages
            .iter()
            .enumerate()
            .map(|(k, st)| st.to_stage(&file, k, &problem))
            .collect::<Result<Vec<_>>>()?;
        crate::planning::check_stages(&problem, &stages).map_err(|e| Error::Scene {
            file: file.clone(),
            message: e.to_string(),
        })?;
        let seed_proposed = seed_grasp.is_none();
        let seed_grasp = match seed_grasp {
            Some(g) => g,
            None => crate::seed::best(&problem, &spec.grasps).map_err(|e| Error::Scene {
                file: file.clone(),
                message: format!("no [seed_grasp]: {e}"),
            })?,
        };
        Ok(Scene {
            stages,
            limits: spec.limits,
            sim: spec.sim,
            name,
            path: Some(path),
            seed_grasp,
            seed_proposed,
            grasps: spec.grasps,
            planner: spec.planner,
            placement: spec.placement,
            problem,
            preshape_range,
            options: opts.clone(),
        })
    }

    /// A scene made in code: a problem and its seed grasp, every setting at its default
    /// (change the public fields to set them). It has no file, so no grasp cache.
    pub fn from_problem(problem: Problem, seed_grasp: Pose) -> Scene {
        Scene {
            name: problem.name.clone(),
            path: None,
            problem,
            seed_grasp,
            seed_proposed: false,
            grasps: GraspOptions::default(),
            planner: PlannerSettings::default(),
            placement: PlacementRegion::default(),
            stages: Vec::new(),
            limits: TrajectorySettings::default(),
            sim: crate::sim::SimSettings::default(),
            preshape_range: Default::default(),
            options: SceneOptions::default(),
        }
    }

    /// The scene loaded again from its file with the hand joints in `values` set (the rest
    /// of the preshape as the file has it); its seed is this scene's. For `cage seed`
    /// across `[robot] preshape_range`.
    pub fn with_preshape(
        &self,
        values: &std::collections::BTreeMap<String, Real>,
    ) -> Result<Scene> {
        let path = self.path.as_ref().ok_or_else(|| Error::Invalid {
            what: "preshape".into(),
            message: "a scene made in code cannot be loaded at another preshape".into(),
        })?;
        let file = path.display().to_string();
        let text = crate::io::read_text(path, crate::io::MAX_MODEL_FILE_BYTES)?;
        let mut spec = parse_scene(&text, &file)?;
        for (k, v) in values {
            spec.robot.preshape.insert(k.clone(), *v);
        }
        // The seed is not what is asked for here: keep this one rather than propose again.
        spec.seed_grasp = Some(SeedGraspSpec {
            pose: PoseSpec::from_pose(&self.seed_grasp),
        });
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        let mut s = Self::from_spec(spec, self.name.clone(), path.clone(), &dir, &self.options)?;
        s.seed_proposed = self.seed_proposed;
        Ok(s)
    }

    /// Seed proposals ([`crate::seed::propose`]) at the scene's preshape and, with a
    /// `[robot] preshape_range`, at `opts.preshapes` more preshapes evenly across it (its
    /// ends included), ranked together; each candidate names its preshape. The stage
    /// counts add up over the preshapes.
    pub fn propose_seeds(
        &self,
        opts: &crate::seed::SeedOptions,
    ) -> Result<crate::seed::SeedProposal> {
        let own: std::collections::BTreeMap<String, Real> = self
            .preshape_range
            .keys()
            .map(|k| {
                let v = self
                    .robot
                    .tree
                    .frozen
                    .iter()
                    .find(|(n, _)| n == k)
                    .map_or(0.0, |f| f.1);
                (k.clone(), v)
            })
            .collect();
        let mut out = crate::seed::propose(self, &self.grasps, opts)?;
        out.candidates
            .iter_mut()
            .for_each(|c| c.preshape = own.clone());
        if self.preshape_range.is_empty() {
            return Ok(out);
        }
        let n = opts.preshapes;
        for i in 0..n {
            let f = if n == 1 {
                0.5
            } else {
                i as Real / (n - 1) as Real
            };
            let values: std::collections::BTreeMap<String, Real> = self
                .preshape_range
                .iter()
                .map(|(k, (lo, hi))| (k.clone(), lo + f * (hi - lo)))
                .collect();
            if values == own {
                continue;
            }
            let variant = self.with_preshape(&values)?;
            let mut p = crate::seed::propose(&variant, &variant.grasps, opts)?;
            p.candidates
                .iter_mut()
                .for_each(|c| c.preshape = values.clone());
            out.tried += p.tried;
            out.backed_off += p.backed_off;
            out.caged += p.caged;
            out.robust += p.robust;
            out.enterable += p.enterable;
            out.reachable += p.reachable;
            out.candidates.extend(p.candidates);
        }
        out.candidates.sort_by(crate::seed::rank);
        out.candidates.truncate(opts.top);
        Ok(out)
    }

    /// The scene file's path for messages, or `<in memory>`.
    pub fn source(&self) -> String {
        self.path
            .as_ref()
            .map_or_else(|| "<in memory>".to_string(), |p| p.display().to_string())
    }

    /// `defaults` (e.g. [`crate::experiment::ExperimentOptions::default`] or
    /// [`crate::experiment::ExperimentOptions::place_defaults`]) over the scene's
    /// `[placement]` region.
    pub fn experiment_options(
        &self,
        defaults: crate::experiment::ExperimentOptions,
    ) -> crate::experiment::ExperimentOptions {
        crate::experiment::ExperimentOptions {
            region: self.placement.clone(),
            ..defaults
        }
    }

    /// Where the scene's grasp set is cached: `<scene file stem>.grasps.json` beside the
    /// file (`None` for a scene made in code).
    pub fn grasp_cache_path(&self) -> Option<PathBuf> {
        let path = self.path.as_ref()?;
        let stem = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| self.name.clone());
        Some(path.with_file_name(format!("{stem}.grasps.json")))
    }

    /// The scene's grasp set (its seed grasp and `[grasps]` options, `seed`) under the one
    /// cache policy ([`GraspSet::cached`]) at [`Scene::grasp_cache_path`]; generated in
    /// memory for a scene without a file.
    pub fn grasp_set(
        &self,
        seed: u64,
        force: bool,
        progress: &dyn Progress,
    ) -> Result<(GraspSet, GraspSource)> {
        match self.grasp_cache_path() {
            Some(path) => GraspSet::cached(
                &self.problem,
                &self.seed_grasp,
                &self.grasps,
                seed,
                &path,
                force,
                progress,
            ),
            None => Ok((
                GraspSet::generate(
                    &self.problem,
                    &self.seed_grasp,
                    &self.grasps,
                    seed,
                    progress,
                )?,
                GraspSource::InMemory,
            )),
        }
    }

    /// The summary behind `cage check`.
    pub fn check(&self) -> CheckReport {
        let rt = &self.robot.tree;
        let mut data = self.world.data();
        let home_report = self
            .world
            .report(&self.base_pose, &self.home, &self.start, &mut data);
        let target = self.grasp_in_world(&self.seed_grasp, &self.start, &mut self.object.data());
        let (clearance, hand_link, object_link) =
            self.world.hand_clearance(&target, &self.start, &mut data);
        let seed_hits_env = self.world.hand_hits_environment(&target, &mut data);
        // Reach: distance from the first planned joint to the target, against the chain length.
        self.world
            .place(&self.base_pose, &self.home, &self.start, &mut data);
        let first = rt
            .active
            .first()
            .map(|j| data.robot_poses()[j.link].translation.vector)
            .unwrap_or_default();
        let reach = self.chain_length();
        let reach_q = {
            let base_target = self.base_pose.inverse() * target;
            let mut ws = IkWorkspace::new(&self.robot);
            let mut out = vec![0.0; self.robot.dof()];
            let mut cd = self.world.data();
            let mut accept = collision_free(&self.world, &self.base_pose, &self.start, &mut cd);
            self.ik().ok().and_then(|ik| {
                ik.solve_near(&base_target, &self.home, &mut ws, &mut accept, &mut out)
                    .solved
                    .then_some(out)
            })
        };
        let t = target.translation.vector;
        let shapes =
            |tree: &KinematicTree| tree.links.iter().map(|l| l.colliders.len()).sum::<usize>();
        let (n_self, n_env, n_obj) = self.world.pair_counts();
        CheckReport {
            scene: self.name.clone(),
            file: self.source(),
            robot: RobotSummary {
                name: rt.name.clone(),
                urdf: rt.source.clone(),
                dof: rt.dof(),
                base_link: rt.links[rt.reference].name.clone(),
                tip_link: rt.links[self.robot.tip].name.clone(),
                joints: rt
                    .active
                    .iter()
                    .map(|j| JointSummary {
                        name: j.name.clone(),
                        kind: j.kind.name().into(),
                        lower: j.lower,
                        upper: j.upper,
                    })
                    .collect(),
                links: rt.links.len(),
                collision_shapes: shapes(rt),
                hand_links: self
                    .robot
                    .hand
                    .iter()
                    .map(|&l| rt.links[l].name.clone())
                    .collect(),
                frozen_joints: rt.frozen.clone(),
                hand_joints: self
                    .hand
                    .joints
                    .iter()
                    .enumerate()
                    .map(|(k, name)| HandJointSummary {
                        name: name.clone(),
                        preshape: self.hand.preshape[k],
                        open: self.hand.open[k],
                        open_from: self.hand.open_from[k],
                    })
                    .collect(),
                base_pose: PoseSpec::from_pose(&self.base_pose),
            },
            object: ObjectSummary {
                name: self.object.tree.name.clone(),
                urdf: self.object.tree.source.clone(),
                joints: self
                    .object
                    .tree
                    .active
                    .iter()
                    .map(|j| JointSummary {
                        name: j.name.clone(),
                        kind: j.kind.name().into(),
                        lower: j.lower,
                        upper: j.upper,
                    })
                    .collect(),
                handle_link: self.object.tree.links[self.object.handle].name.clone(),
                links: self.object.tree.links.len(),
                collision_shapes: shapes(&self.object.tree),
            },
            obstacles: self.world.obstacles.len(),
            obstacle_shapes: self.world.obstacles.iter().map(|o| o.colliders.len()).sum(),
            task: TaskSummary {
                start: self.start.clone(),
                goal: self.goal.clone(),
                via: self.via.clone(),
                step: self.step,
                object_environment_pairs_checked: self.world.object_environment_pairs(),
                collision: self.task_collision().cloned(),
                stages: self
                    .stages
                    .iter()
                    .map(|st| format!("{} ({})", st.name, st.kind.label()))
                    .collect(),
                items: self.items.iter().map(|i| i.name.clone()).collect(),
            },
            collision: CollisionSummary {
                margin: self.world.margin,
                self_pairs_checked: n_self,
                environment_pairs_checked: n_env,
                object_pairs_checked: n_obj,
                allowed: self.world.allowed().to_vec(),
            },
            home: HomeSummary {
                q: self.home.clone(),
                in_collision: home_report.in_collision(),
                contacts: home_report.contacts,
            },
            seed_grasp: SeedSummary {
                proposed: self.seed_proposed,
                pose_in_handle: PoseSpec::from_pose(&self.seed_grasp),
                pose_in_world: PoseSpec::from_pose(&target),
                clearance,
                closest_hand_link: hand_link,
                closest_object_link: object_link,
                hits_environment: seed_hits_env,
                distance_from_first_joint: (t - first).norm(),
                chain_length: reach,
                ik_solver: self.ik().map(|ik| ik.kind()).unwrap_or("none").into(),
                ik_free_joints: self
                    .ik()
                    .map(|ik| {
                        ik.free_joints()
                            .iter()
                            .map(|&i| rt.active[i].name.clone())
                            .collect()
                    })
                    .unwrap_or_default(),
                reach_q,
            },
        }
    }
}

/// Names the scene file and the section in an error raised by a component built from it
/// (the collision world, the IK solver).
fn in_section(e: Error, file: &str, section: &str) -> Error {
    match e {
        Error::UnknownName {
            kind, name, known, ..
        } => Error::UnknownName {
            file: format!("{file}: {section}"),
            kind,
            name,
            known,
        },
        Error::OutOfRange {
            element,
            value,
            lower,
            upper,
            ..
        } => Error::OutOfRange {
            file: file.to_string(),
            element: format!("{section}.{element}"),
            value,
            lower,
            upper,
        },
        other => other,
    }
}

/// Names the scene file and section in an error of [`crate::problem::ProblemBuilder::build`].
fn problem_error(e: Error, file: &str) -> Error {
    let section = match &e {
        Error::UnknownName { file: f, .. } if f == "<allowed_collisions>" => Some("collision"),
        Error::OutOfRange { file: f, .. } if f == "<collision options>" => Some("collision"),
        Error::OutOfRange { file: f, .. } if f == "<ik options>" => Some("ik"),
        _ => None,
    };
    match (section, e) {
        (Some(s), e) => in_section(e, file, s),
        (
            None,
            Error::OutOfRange {
                file: f,
                element,
                value,
                lower,
                upper,
            },
        ) if f == "<problem>" || element.starts_with("task.") => Error::OutOfRange {
            file: file.to_string(),
            element,
            value,
            lower,
            upper,
        },
        (None, e @ (Error::Dimension { .. } | Error::Invalid { .. } | Error::NonFinite { .. }))
            if e.to_string().starts_with("task.") =>
        {
            Error::Scene {
                file: file.to_string(),
                message: e.to_string(),
            }
        }
        (None, Error::Invalid { what, message }) if what == "obstacles" => Error::Scene {
            file: file.to_string(),
            message: format!("obstacles: {message}"),
        },
        (None, e) => e,
    }
}

/// Parses scene TOML; `[planner]` keys that moved to a sub-table are refused with their
/// new place.
fn parse_scene(text: &str, file: &str) -> Result<SceneFile> {
    let scene_err = |message: String| Error::Scene {
        file: file.into(),
        message,
    };
    let value: toml::Table = toml::from_str(text).map_err(|e| scene_err(e.to_string()))?;
    if let Some(toml::Value::Table(l)) = value.get("limits")
        && let Some(c) = l.get("clearance")
    {
        return Err(scene_err(format!(
            "[limits] `clearance = {c}`: the clearance is a collision setting; write it as [collision] clearance"
        )));
    }
    if let Some(toml::Value::Table(p)) = value.get("planner") {
        for (old, new) in MOVED_KEYS {
            if p.contains_key(old) {
                return Err(scene_err(format!(
                    "[planner] `{old}` has moved: write it as {new}"
                )));
            }
        }
    }
    toml::from_str(text).map_err(|e| scene_err(e.to_string()))
}

impl ObstacleSpec {
    /// The obstacle(s) this entry describes (a `urdf` entry gives one per link), relative
    /// paths resolved against `dir`; errors name `file` and `element` (`obstacles[2] \`shelf\``).
    pub fn build(
        &self,
        element: &str,
        file: &str,
        dir: &Path,
        load: &LoadOptions,
    ) -> Result<Vec<Obstacle>> {
        build_obstacle(self, element, file, dir, load)
    }
}

fn build_obstacle(
    o: &ObstacleSpec,
    element: &str,
    file: &str,
    dir: &Path,
    load: &LoadOptions,
) -> Result<Vec<Obstacle>> {
    let element = element.to_string();
    let pose = o.pose.to_pose(file, &format!("{element}.pose"))?;
    let given = [
        o.box_size.is_some(),
        o.cylinder.is_some(),
        o.sphere.is_some(),
        o.mesh.is_some(),
        o.urdf.is_some(),
    ]
    .iter()
    .filter(|b| **b)
    .count();
    if given != 1 {
        return Err(Error::Scene {
            file: file.into(),
            message: format!(
                "{element}: give exactly one of box, cylinder, sphere, mesh, urdf (found {given})"
            ),
        });
    }
    let named = |e: Error| match e {
        Error::Invalid { message, .. } => Error::Invalid {
            what: format!("{file}: {element}"),
            message,
        },
        Error::NonFinite {
            element: el, value, ..
        } => Error::NonFinite {
            file: file.into(),
            element: format!("{element}.{el}"),
            value,
        },
        other => other,
    };
    let single = |kind: ShapeKind| Obstacle::shape(o.name.clone(), pose, kind).map(|o| vec![o]);
    if let Some(b) = o.box_size {
        return Obstacle::cuboid(o.name.clone(), pose, b)
            .map(|o| vec![o])
            .map_err(named);
    }
    if let Some(c) = &o.cylinder {
        return single(ShapeKind::Cylinder {
            radius: c.radius,
            length: c.length,
        })
        .map_err(named);
    }
    if let Some(r) = o.sphere {
        return single(ShapeKind::Sphere { radius: r }).map_err(named);
    }
    if let Some(m) = &o.mesh {
        let mesh_err = |message| Error::Mesh {
            file: file.into(),
            link: element.clone(),
            mesh: m.display().to_string(),
            message,
        };
        let mut roots = vec![dir.to_path_buf()];
        roots.extend(crate::geometry::package_roots(&load.package_paths));
        let path = crate::geometry::confined(&dir.join(m), &roots).map_err(mesh_err)?;
        let kind = crate::geometry::mesh_shape(&path, o.scale.unwrap_or([1.0; 3]), load.mesh_mode)
            .map_err(mesh_err)?;
        return single(kind).map_err(named);
    }
    let urdf = o.urdf.as_ref().expect("one kind given");
    let path = named_file(file, &format!("{element}.urdf"), dir, urdf)?;
    Obstacle::urdf_file(&o.name, pose, &path, load)
}

/// The file a scene key names, resolved against the scene's folder; one that is not there
/// is [`Error::MissingFile`], naming the key and the folder (a bare "No such file" names
/// neither, and a scene copied away from the models it points at is the usual cause).
fn named_file(file: &str, key: &str, dir: &Path, value: &Path) -> Result<PathBuf> {
    let path = dir.join(value);
    let message = match std::fs::metadata(&path) {
        Ok(m) if m.is_file() => return Ok(path),
        Ok(_) => "not a file".to_string(),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => "no such file".to_string(),
        Err(e) => e.to_string(),
    };
    let folder = std::fs::canonicalize(if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    })
    .unwrap_or_else(|_| dir.to_path_buf());
    Err(Error::MissingFile {
        file: file.into(),
        entry: format!("{key} = `{}`", value.display()),
        folder: folder.display().to_string(),
        message,
    })
}

/// One joint in a summary.
#[derive(Debug, Clone, Serialize)]
pub struct JointSummary {
    pub name: String,
    pub kind: String,
    pub lower: Real,
    pub upper: Real,
}

#[derive(Debug, Clone, Serialize)]
pub struct RobotSummary {
    pub name: String,
    pub urdf: String,
    pub dof: usize,
    pub base_link: String,
    pub tip_link: String,
    pub joints: Vec<JointSummary>,
    pub links: usize,
    pub collision_shapes: usize,
    pub hand_links: Vec<String>,
    pub frozen_joints: Vec<(String, Real)>,
    /// The hand joints a task moves: their preshape and open values.
    pub hand_joints: Vec<HandJointSummary>,
    pub base_pose: PoseSpec,
}

/// A hand joint in [`RobotSummary`].
#[derive(Debug, Clone, Serialize)]
pub struct HandJointSummary {
    pub name: String,
    pub preshape: Real,
    pub open: Real,
    /// How the open value was decided (`given`, `lower`, `upper`, `kept`).
    pub open_from: crate::hand::OpenFrom,
}

#[derive(Debug, Clone, Serialize)]
pub struct ObjectSummary {
    pub name: String,
    pub urdf: String,
    pub joints: Vec<JointSummary>,
    pub handle_link: String,
    pub links: usize,
    pub collision_shapes: usize,
}

#[derive(Debug, Clone, Serialize)]
pub struct TaskSummary {
    pub start: Vec<Real>,
    pub goal: Vec<Real>,
    /// The waypoints between start and goal (none: a straight path).
    pub via: Vec<Vec<Real>>,
    pub step: Real,
    /// (moving object link, obstacle) pairs checked along the task.
    pub object_environment_pairs_checked: usize,
    /// Where the object itself runs into an obstacle along the task (none: it moves freely).
    pub collision: Option<TaskCollision>,
    /// The whole task's stages (`[[stages]]`, names and kinds) and the movable items.
    pub stages: Vec<String>,
    pub items: Vec<String>,
}

#[derive(Debug, Clone, Serialize)]
pub struct CollisionSummary {
    pub margin: Real,
    pub self_pairs_checked: usize,
    pub environment_pairs_checked: usize,
    pub object_pairs_checked: usize,
    pub allowed: Vec<AllowedPair>,
}

#[derive(Debug, Clone, Serialize)]
pub struct HomeSummary {
    pub q: Vec<Real>,
    pub in_collision: bool,
    pub contacts: Vec<Contact>,
}

#[derive(Debug, Clone, Serialize)]
pub struct SeedSummary {
    /// The file had no `[seed_grasp]`: this one was proposed at load (`cage seed`).
    pub proposed: bool,
    pub pose_in_handle: PoseSpec,
    pub pose_in_world: PoseSpec,
    /// Smallest hand–object signed distance at the start configuration (m).
    pub clearance: Real,
    pub closest_hand_link: String,
    pub closest_object_link: String,
    pub hits_environment: bool,
    /// Distance from the first planned joint (at home) to the seed grasp's tip position (m).
    pub distance_from_first_joint: Real,
    /// Upper bound on reach along the chain (m).
    pub chain_length: Real,
    /// The IK solver used ("analytic" or "numeric") and its free joints.
    pub ik_solver: String,
    pub ik_free_joints: Vec<String>,
    /// A collision-free arm configuration reaching the seed grasp at the start, if IK found one.
    pub reach_q: Option<Vec<Real>>,
}

/// What `cage check` reports.
#[derive(Debug, Clone, Serialize)]
pub struct CheckReport {
    pub scene: String,
    pub file: String,
    pub robot: RobotSummary,
    pub object: ObjectSummary,
    pub obstacles: usize,
    pub obstacle_shapes: usize,
    pub task: TaskSummary,
    pub collision: CollisionSummary,
    pub home: HomeSummary,
    pub seed_grasp: SeedSummary,
}
