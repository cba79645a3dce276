//! The planning problem: a robot where it stands, an articulated object, obstacles and the
//! task, with the collision world and IK solver built from them.
//!
//! Entry points: [`Problem::builder`] → [`ProblemBuilder`] (`robot`, `object`,
//! `obstacle`, `task`, `build`), [`Problem::ik`], [`Problem::levels`] (the object path at
//! the task's step), [`Problem::task_collision`] (does the object itself hit an obstacle
//! along the task?), [`Problem::placed_base`], [`Problem::grasp_in_world`].
//!
//! Every algorithm (grasp generation, the planners, the validator, experiments, pictures)
//! takes `&Problem` plus its own settings. Scene files are one way to build a problem
//! (`crate::scene`, at the edge); code is another:
//!
//! ```no_run
//! # use cage_core::{problem::Problem, model::{RobotModel, RobotOptions}, object::ArticulatedObject};
//! # use cage_core::collision::Obstacle;
//! # fn main() -> cage_core::Result<()> {
//! let robot = RobotModel::from_urdf_file("arm.urdf", &RobotOptions {
//!     base_link: "base".into(), tip_link: "grasp".into(), ..Default::default() })?;
//! let door = ArticulatedObject::from_urdf_file("door.urdf", &["hinge".into()], "handle",
//!     cage_core::Pose::identity(), &Default::default())?;
//! let problem = Problem::builder("door")
//!     .robot(robot, cage_core::Pose::identity())
//!     .object(door)
//!     .obstacle(Obstacle::cuboid("table", cage_core::Pose::identity(), [1.0, 1.0, 0.1])?)
//!     .task(vec![0.0], vec![1.2], 0.05)
//!     .build()?;
//! # Ok(()) }
//! ```

use std::sync::{Arc, Mutex, OnceLock};

use serde::Serialize;

use crate::collision::{
    CollisionData, CollisionOptions, CollisionWorld, Contact, Contacts, Obstacle,
};
use crate::error::{Error, Result, check_range};
use crate::hand::Hand;
use crate::ik::{Ik, IkOptions};
use crate::item::{Item, ItemState};
use crate::math::{Pose, Real, pose_from_xyz_rpy};
use crate::model::{KinData, RobotModel};
use crate::object::ArticulatedObject;
use crate::path::TaskPath;

/// Where along the task the object itself runs into an obstacle.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TaskCollision {
    /// The object configuration of the first contact found (from the start).
    pub rho: Vec<Real>,
    /// The object link.
    pub object_link: String,
    /// The obstacle.
    pub obstacle: String,
    /// Signed distance (m; negative: penetration).
    pub distance: Real,
}

impl std::fmt::Display for TaskCollision {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "the object's link `{}` runs into obstacle `{}` at rho = {} ({:.3} m deep)",
            self.object_link,
            self.obstacle,
            crate::math::fmt_rho(&self.rho),
            (-self.distance).max(0.0)
        )
    }
}

/// `world` keeping the gap `like` keeps.
fn keep_as(world: CollisionWorld, like: &CollisionWorld) -> CollisionWorld {
    if like.gap() > 0.0 {
        world.keeping(like.gap())
    } else {
        world
    }
}

/// A robot, an object, obstacles and a task: what every algorithm plans for.
///
/// Immutable once built and cheap to share (models behind `Arc`); scratch space is per
/// thread (`world.data()`, `robot.data()`).
#[derive(Debug, Clone)]
pub struct Problem {
    /// Used in messages, files and figures.
    pub name: String,
    pub robot: Arc<RobotModel>,
    pub object: Arc<ArticulatedObject>,
    pub world: Arc<CollisionWorld>,
    /// Nominal pose of the robot's base link in the world.
    pub base_pose: Pose,
    /// Home configuration (the arm's rest; IK seeds start here).
    pub home: Vec<Real>,
    /// Object configuration at the start and the goal of the task.
    pub start: Vec<Real>,
    pub goal: Vec<Real>,
    /// Waypoints the object passes between start and goal, in order (none: the paper's
    /// straight path). See [`Problem::path`].
    pub via: Vec<Vec<Real>>,
    /// Path step of the discrete planners (rad or m per step).
    pub step: Real,
    /// The IK solver's options (the planners derive their local solvers from them).
    pub ik_options: IkOptions,
    /// The collision options the world was built with (margin, user-allowed pairs).
    pub collision: CollisionOptions,
    /// Movable items; `world` holds each as an obstacle at its first resting pose (after
    /// the static obstacles, in this order).
    pub items: Arc<Vec<Item>>,
    /// The hand's joints, its caging preshape (as `robot` holds it) and its open shape.
    pub hand: Arc<Hand>,
    ik: Option<Arc<Ik>>,
    task_collision: Arc<OnceLock<Option<TaskCollision>>>,
    /// This problem with the hand at other openings, built on first use.
    openings: Arc<Mutex<Vec<(u64, Problem)>>>,
    /// This problem's world keeping a gap, per gap, built on first use.
    kept: Arc<Mutex<Vec<(u64, Problem)>>>,
}

impl Problem {
    /// A hash (hex SHA-256) of what a plan or trajectory made for this problem depends on:
    /// the robot (links, shapes, joints, limits, hand preshape) and its nominal base, the
    /// object (and its pose), the obstacles, the items and the task (start, goal,
    /// waypoints, step). Not the file paths, names of files or planner settings. Files
    /// record it; readers refuse one whose problem has changed since
    /// ([`crate::planning::check_made_for`]).
    pub fn fingerprint(&self) -> String {
        use sha2::{Digest, Sha256};
        let mut h = Sha256::new();
        let mut feed = |s: &str| {
            h.update(s.as_bytes());
            h.update(b"\n");
        };
        self.robot.tree.fingerprint_into(&mut feed);
        feed(&format!("base {:?} home {:?}", self.base_pose, self.home));
        self.object.tree.fingerprint_into(&mut feed);
        feed(&format!(
            "object pose {:?} handle {}",
            self.object.pose, self.object.handle
        ));
        for o in &self.world.obstacles {
            feed(&format!("obstacle {} {:?}", o.name, o.pose));
            for c in &o.colliders {
                feed(&format!("{:?} {:?}", c.spec.kind, c.spec.origin));
            }
        }
        for it in self.items.iter() {
            feed(&format!("item {} {:?} {:?}", it.name, it.pose, it.grip));
            for c in &it.colliders {
                feed(&format!("{:?} {:?}", c.spec.kind, c.spec.origin));
            }
        }
        feed(&format!(
            "task {:?} {:?} via {:?} step {:?}",
            self.start, self.goal, self.via, self.step
        ));
        h.finalize().iter().map(|b| format!("{b:02x}")).collect()
    }

    /// A builder; every part but the obstacles, the home configuration and the options is
    /// required.
    pub fn builder(name: impl Into<String>) -> ProblemBuilder {
        ProblemBuilder {
            name: name.into(),
            robot: None,
            base_pose: Pose::identity(),
            home: None,
            object: None,
            obstacles: Vec::new(),
            task: None,
            collision: CollisionOptions::default(),
            ik: IkOptions::default(),
            items: Vec::new(),
            open_hand: Default::default(),
        }
    }

    /// Every item where it first rests (the states a task starts from).
    pub fn initial_item_states(&self) -> Vec<ItemState> {
        self.items
            .iter()
            .map(|i| ItemState::Resting(i.pose))
            .collect()
    }

    /// The static obstacles (the world's obstacles without the items resting among them).
    pub fn fixed_obstacles(&self) -> &[Obstacle] {
        let n = self.world.obstacles.len() - self.items.len();
        &self.world.obstacles[..n]
    }

    /// The same problem with the object's task from `start` to `goal` (a stage of a
    /// multi-stage task: open, then close). When both lie on this problem's path and it
    /// has waypoints, the new task follows the path between them (backwards for a close);
    /// otherwise it is straight.
    pub fn with_task(&self, start: Vec<Real>, goal: Vec<Real>) -> Result<Problem> {
        self.object.check_rho(&start, "task.start")?;
        self.object.check_rho(&goal, "task.goal")?;
        let via = if self.via.is_empty() {
            vec![]
        } else {
            self.path()
                .between(&start, &goal)
                .map(|p| p.via().to_vec())
                .unwrap_or_default()
        };
        Ok(Problem {
            start,
            goal,
            via,
            task_collision: Arc::new(OnceLock::new()),
            openings: Arc::default(),
            kept: Arc::default(),
            ..self.clone()
        })
    }

    /// The problem with every item in `states` (one per item, in order): resting items are
    /// obstacles at their poses; a held item's shapes join the tip link. Only this
    /// problem's own items move: call it on the problem as built, not on one it returned.
    /// The world keeps the allowed-collision matrix (no sampling again).
    pub fn with_items(&self, states: &[ItemState]) -> Result<Problem> {
        if states.len() != self.items.len() {
            return Err(Error::Dimension {
                what: "item states".into(),
                expected: self.items.len(),
                got: states.len(),
            });
        }
        let mut obstacles = self.fixed_obstacles().to_vec();
        let mut robot = self.robot.clone();
        let mut held = 0;
        for (item, state) in self.items.iter().zip(states) {
            match state {
                ItemState::Resting(p) => obstacles.push(item.obstacle_at(*p)),
                ItemState::Held => {
                    held += 1;
                    let mut r = (*self.robot).clone();
                    let tip = r.tip;
                    r.tree.links[tip].colliders.extend(item.held_colliders());
                    robot = Arc::new(r);
                }
            }
        }
        if held > 1 {
            return Err(Error::Invalid {
                what: "item states".into(),
                message: format!("{held} items are held; the hand holds one at a time"),
            });
        }
        let world = keep_as(self.world.rebuilt(robot, obstacles)?, &self.world);
        Ok(Problem {
            robot: world.robot.clone(),
            world: Arc::new(world),
            task_collision: Arc::new(OnceLock::new()),
            openings: Arc::default(),
            kept: Arc::default(),
            ..self.clone()
        })
    }

    /// The same problem with the hand at `opening` (0: the caging preshape, this problem
    /// itself; 1: open; see [`Hand`]): the robot's hand links moved, the world rebuilt
    /// around them (the allowed-collision matrix kept). Built once per opening and kept.
    /// Call it on a problem whose hand is at the preshape (as built, or from
    /// [`Problem::with_items`] / [`Problem::with_task`]).
    pub fn at_opening(&self, opening: Real) -> Result<Problem> {
        if opening == 0.0 || !self.hand.opens() {
            return Ok(self.clone());
        }
        check_range("<hand>", "opening", opening, 0.0, 1.0)?;
        let key = opening.to_bits();
        let mut cache = self.openings.lock().unwrap_or_else(|e| e.into_inner());
        if let Some((_, p)) = cache.iter().find(|(k, _)| *k == key) {
            return Ok(p.clone());
        }
        let values = self.hand.map(&self.hand.values(opening));
        let robot = Arc::new(self.robot.with_hand(&values, "the hand's shape")?);
        let world = keep_as(
            self.world.rebuilt(robot, self.world.obstacles.clone())?,
            &self.world,
        );
        let p = Problem {
            robot: world.robot.clone(),
            world: Arc::new(world),
            task_collision: Arc::new(OnceLock::new()),
            openings: Arc::default(),
            kept: Arc::default(),
            ..self.clone()
        };
        cache.push((key, p.clone()));
        Ok(p)
    }

    /// The same problem in the world where the robot keeps `gap` (m) from the obstacles,
    /// the object and the items ([`CollisionWorld::keeping`]; 0: the exact check). Built
    /// once per gap and kept.
    pub fn keeping(&self, gap: Real) -> Problem {
        if gap == self.world.gap() {
            return self.clone();
        }
        let key = gap.to_bits();
        let mut cache = self.kept.lock().unwrap_or_else(|e| e.into_inner());
        if let Some((_, p)) = cache.iter().find(|(k, _)| *k == key) {
            return p.clone();
        }
        let p = Problem {
            world: Arc::new(self.world.keeping(gap)),
            task_collision: Arc::new(OnceLock::new()),
            openings: Arc::default(),
            kept: Arc::default(),
            ..self.clone()
        };
        cache.push((key, p.clone()));
        p
    }

    /// The world index of a resting item's obstacle (by name), in a problem from
    /// [`Problem::with_items`].
    pub fn item_obstacle(&self, item: usize) -> Option<usize> {
        let name = &self.items.get(item)?.name;
        self.world.obstacles.iter().position(|o| &o.name == name)
    }

    /// The IK solver, or an error when the arm is too short for full-pose IK.
    pub fn ik(&self) -> Result<&Arc<Ik>> {
        self.ik.as_ref().ok_or_else(|| {
            crate::error::needs_six_joints(
                &self.robot.tree.source,
                &self.robot.tree.name,
                self.robot.dof(),
            )
        })
    }

    /// A base placement: the robot's base at world `x`, `y` (m) turned to `yaw` (rad) about
    /// world z, keeping the nominal base's height, roll and pitch.
    pub fn placed_base(&self, x: Real, y: Real, yaw: Real) -> Pose {
        let z = self.base_pose.translation.vector.z;
        let (r, p, _) = self.base_pose.rotation.euler_angles();
        pose_from_xyz_rpy([x, y, z], [r, p, yaw])
    }

    /// The world pose of a grasp `g` (tip frame in the handle frame) at object configuration `rho`.
    pub fn grasp_in_world(&self, g: &Pose, rho: &[Real], data: &mut KinData) -> Pose {
        self.object.task_frame(rho, data) * g
    }

    /// The object's path: start, the waypoints, goal.
    pub fn path(&self) -> TaskPath {
        TaskPath::through(&self.start, &self.via, &self.goal)
    }

    /// The object path at the task's step, start to goal (every waypoint exact).
    pub fn levels(&self) -> Vec<Vec<Real>> {
        self.path().sampled(self.step)
    }

    /// The object against the obstacles along the task path, checked at every
    /// `resolution` (rad or m) of its joints: the first contact, if any. Computed once per
    /// problem at 0.01 (the planners' default edge resolution), whatever the base placement.
    pub fn task_collision(&self) -> Option<&TaskCollision> {
        self.task_collision
            .get_or_init(|| self.task_collision_at(0.01))
            .as_ref()
    }

    /// As [`Problem::task_collision`] at a given resolution (not cached).
    pub fn task_collision_at(&self, resolution: Real) -> Option<TaskCollision> {
        let mut cd = self.world.data();
        self.path()
            .sampled(resolution.max(1e-4))
            .into_iter()
            .find_map(|rho| {
                let c: Contact = self.world.object_report(&rho, &mut cd).into_iter().next()?;
                Some(TaskCollision {
                    rho,
                    object_link: c.a,
                    obstacle: c.b,
                    distance: c.distance,
                })
            })
    }

    /// An upper bound on the arm's reach: the sum of distances between successive joint
    /// origins along the chain, from the first planned joint to the tip.
    pub fn chain_length(&self) -> Real {
        let robot = &self.robot;
        let mut data = robot.data();
        let q: Vec<Real> = robot
            .tree
            .limits()
            .iter()
            .map(|(lo, hi)| 0.0_f64.clamp(*lo, *hi))
            .collect();
        robot.forward_kinematics(&q, &Pose::identity(), &mut data);
        let mut pts: Vec<_> = robot
            .tree
            .active
            .iter()
            .map(|j| data.poses[j.link].translation.vector)
            .collect();
        pts.push(data.poses[robot.tip].translation.vector);
        pts.windows(2).map(|w| (w[1] - w[0]).norm()).sum()
    }
}

/// Scratch space of [`Problem::edge_free`] (one per thread), with a count of the
/// configurations it checked.
#[derive(Debug, Clone)]
pub struct EdgeScratch {
    q: Vec<Real>,
    rho: Vec<Real>,
    cd: CollisionData,
    /// Configurations checked so far.
    pub checks: usize,
    /// Contacts the checks ignore (default none).
    pub allow: Contacts,
}

impl Problem {
    /// Fresh scratch space for [`Problem::edge_free`].
    pub fn edge_scratch(&self) -> EdgeScratch {
        EdgeScratch {
            q: vec![0.0; self.robot.dof()],
            rho: vec![0.0; self.object.dof()],
            cd: self.world.data(),
            checks: 0,
            allow: Contacts::All,
        }
    }

    /// Whether the robot at (q, rho), base at `base`, is collision-free (counted in `s`).
    pub fn config_free(&self, base: &Pose, q: &[Real], rho: &[Real], s: &mut EdgeScratch) -> bool {
        s.checks += 1;
        !self
            .world
            .in_collision_with(base, q, rho, &mut s.cd, s.allow)
    }

    /// Whether the straight edge from (qa, rho_a) to (qb, rho_b), arm and object moved
    /// together with the base at `base`, is collision-free at every interior point spaced
    /// at most `resolution` apart in every joint (the points the validator checks), visited
    /// coarse to fine so that a collision is found early. The endpoints are not checked.
    /// The edge check every planner and free motion uses.
    #[allow(clippy::too_many_arguments)]
    pub fn edge_free(
        &self,
        base: &Pose,
        qa: &[Real],
        rho_a: &[Real],
        qb: &[Real],
        rho_b: &[Real],
        resolution: Real,
        s: &mut EdgeScratch,
    ) -> bool {
        let span = qa
            .iter()
            .zip(qb)
            .chain(rho_a.iter().zip(rho_b))
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, Real::max);
        let n = (span / resolution).ceil() as usize;
        if n < 2 {
            return true;
        }
        for m in CoarseToFine::new(n) {
            let t = m as Real / n as Real;
            for (v, (x, y)) in s.q.iter_mut().zip(qa.iter().zip(qb)) {
                *v = x + t * (y - x);
            }
            for (v, (x, y)) in s.rho.iter_mut().zip(rho_a.iter().zip(rho_b)) {
                *v = x + t * (y - x);
            }
            s.checks += 1;
            if self
                .world
                .in_collision_with(base, &s.q, &s.rho, &mut s.cd, s.allow)
            {
                return false;
            }
        }
        true
    }
}

/// The interior points `1..n` of an edge cut into `n` equal pieces, coarse to fine: every
/// `stride`-th point first (the largest power of two below `n`), then the points halfway
/// between those, and so on down to every point, each once. A collision along an edge is
/// found early this way.
pub(crate) struct CoarseToFine {
    n: usize,
    stride: usize,
    step: usize,
    m: usize,
}

impl CoarseToFine {
    pub(crate) fn new(n: usize) -> Self {
        let mut stride = 1usize;
        while stride * 2 < n {
            stride *= 2;
        }
        CoarseToFine {
            n,
            stride: if n < 2 { 0 } else { stride },
            step: stride,
            m: stride,
        }
    }
}

impl Iterator for CoarseToFine {
    type Item = usize;
    fn next(&mut self) -> Option<usize> {
        loop {
            if self.stride == 0 {
                return None;
            }
            if self.m < self.n {
                let m = self.m;
                self.m += self.step;
                return Some(m);
            }
            if self.stride == 1 {
                self.stride = 0;
                return None;
            }
            self.stride /= 2;
            self.m = self.stride;
            self.step = 2 * self.stride;
        }
    }
}

/// Builds a [`Problem`] in code (see the module example).
#[derive(Debug, Clone)]
pub struct ProblemBuilder {
    name: String,
    robot: Option<Arc<RobotModel>>,
    base_pose: Pose,
    home: Option<Vec<Real>>,
    object: Option<Arc<ArticulatedObject>>,
    obstacles: Vec<Obstacle>,
    /// The waypoints (start first, goal last) and the step.
    task: Option<(Vec<Vec<Real>>, Real, bool)>,
    collision: CollisionOptions,
    ik: IkOptions,
    items: Vec<Item>,
    open_hand: std::collections::HashMap<String, Real>,
}

impl ProblemBuilder {
    /// The open hand's joint values, by name (joints left out open to the limit that opens
    /// them; see [`Hand`]). The robot as given holds the caging preshape.
    pub fn open_hand(mut self, values: std::collections::HashMap<String, Real>) -> Self {
        self.open_hand = values;
        self
    }

    /// One more movable item (resting at its pose until a task picks it up).
    pub fn item(mut self, item: Item) -> Self {
        self.items.push(item);
        self
    }

    /// More movable items.
    pub fn items(mut self, items: impl IntoIterator<Item = Item>) -> Self {
        self.items.extend(items);
        self
    }

    /// The robot and the pose of its base link in the world.
    pub fn robot(mut self, robot: impl Into<Arc<RobotModel>>, base_pose: Pose) -> Self {
        self.robot = Some(robot.into());
        self.base_pose = base_pose;
        self
    }

    /// The home configuration (default: zeros clamped into the joint limits).
    pub fn home(mut self, q: Vec<Real>) -> Self {
        self.home = Some(q);
        self
    }

    /// The articulated object (its pose in the world is part of it).
    pub fn object(mut self, object: impl Into<Arc<ArticulatedObject>>) -> Self {
        self.object = Some(object.into());
        self
    }

    /// One more static obstacle.
    pub fn obstacle(mut self, o: Obstacle) -> Self {
        self.obstacles.push(o);
        self
    }

    /// More static obstacles.
    pub fn obstacles(mut self, o: impl IntoIterator<Item = Obstacle>) -> Self {
        self.obstacles.extend(o);
        self
    }

    /// Move the object from `start` to `goal`; `step` is the discrete planners' path step.
    pub fn task(mut self, start: Vec<Real>, goal: Vec<Real>, step: Real) -> Self {
        self.task = Some((vec![start, goal], step, false));
        self
    }

    /// A task along a polyline of object configurations: `waypoints[0]` is the start,
    /// the last the goal; the object passes through the others in order (a lever turned,
    /// then the door opened holding it). `step` as in [`ProblemBuilder::task`].
    pub fn waypoints(mut self, waypoints: Vec<Vec<Real>>, step: Real) -> Self {
        self.task = Some((waypoints, step, true));
        self
    }

    /// Collision margin, allowed pairs, allowed-collision-matrix samples.
    pub fn collision(mut self, opts: CollisionOptions) -> Self {
        self.collision = opts;
        self
    }

    /// IK solver options (default: [`IkOptions::default`]).
    pub fn ik(mut self, opts: IkOptions) -> Self {
        self.ik = opts;
        self
    }

    /// Checks every part and builds the collision world and the IK solver. Errors name the
    /// element (`task.start`, `robot.home`, `obstacles`, ...) and the value.
    pub fn build(self) -> Result<Problem> {
        let missing = |what: &str| Error::Invalid {
            what: format!("problem `{}`", self.name),
            message: format!("has no {what}; give it with `.{what}(...)`"),
        };
        let robot = self.robot.clone().ok_or_else(|| missing("robot"))?;
        let object = self.object.clone().ok_or_else(|| missing("object"))?;
        let (points, step, as_waypoints) = self.task.clone().ok_or_else(|| missing("task"))?;
        let home = match self.home {
            Some(h) => {
                robot.tree.check_q(&h, "robot.home")?;
                h
            }
            None => robot
                .tree
                .limits()
                .iter()
                .map(|(lo, hi)| 0.0_f64.clamp(*lo, *hi))
                .collect(),
        };
        if self
            .base_pose
            .to_homogeneous()
            .iter()
            .any(|v| !v.is_finite())
        {
            return Err(Error::Invalid {
                what: "robot.base_pose".into(),
                message: "has a non-finite value".into(),
            });
        }
        let (start, via, goal) = if !as_waypoints {
            object.check_rho(&points[0], "task.start")?;
            object.check_rho(&points[1], "task.goal")?;
            (points[0].clone(), vec![], points[1].clone())
        } else {
            for (i, p) in points.iter().enumerate() {
                object.check_rho(p, &format!("task.waypoints[{i}]"))?;
            }
            let path = TaskPath::new(points, "task.waypoints")?;
            (
                path.start().to_vec(),
                path.via().to_vec(),
                path.goal().to_vec(),
            )
        };
        check_range("<problem>", "task.step", step, 1e-6, 10.0)?;
        let mut names = std::collections::HashSet::new();
        for o in &self.obstacles {
            if !names.insert(o.name.as_str()) {
                return Err(Error::Invalid {
                    what: "obstacles".into(),
                    message: format!("name `{}` is used twice", o.name),
                });
            }
        }
        for it in &self.items {
            if !names.insert(it.name.as_str()) {
                return Err(Error::Invalid {
                    what: "items".into(),
                    message: format!(
                        "name `{}` is used twice (items and obstacles share names)",
                        it.name
                    ),
                });
            }
        }
        let mut obstacles = self.obstacles;
        obstacles.extend(self.items.iter().map(|i| i.obstacle_at(i.pose)));
        let world = CollisionWorld::new(robot, object, obstacles, &self.collision)?;
        let collision = self.collision;
        let robot = world.robot.clone();
        let object = world.object.clone();
        let hand = Arc::new(Hand::new(&robot, &self.open_hand, "open_preshape")?);
        self.ik.validate()?;
        let ik = if robot.dof() >= 6 {
            Some(Arc::new(Ik::new(robot.clone(), &self.ik)?))
        } else {
            None
        };
        Ok(Problem {
            name: self.name,
            robot,
            object,
            world: Arc::new(world),
            base_pose: self.base_pose,
            home,
            start,
            goal,
            via,
            step,
            ik_options: self.ik,
            collision,
            items: Arc::new(self.items),
            hand,
            ik,
            task_collision: Arc::new(OnceLock::new()),
            openings: Arc::default(),
            kept: Arc::default(),
        })
    }
}

#[cfg(test)]
mod coarse_to_fine {
    use super::CoarseToFine;

    #[test]
    fn every_interior_point_once_coarse_first() {
        assert_eq!(CoarseToFine::new(0).count(), 0);
        assert_eq!(CoarseToFine::new(1).count(), 0);
        assert_eq!(CoarseToFine::new(2).collect::<Vec<_>>(), vec![1]);
        assert_eq!(CoarseToFine::new(5).collect::<Vec<_>>(), vec![4, 2, 1, 3]);
        assert_eq!(
            CoarseToFine::new(8).collect::<Vec<_>>(),
            vec![4, 2, 6, 1, 3, 5, 7]
        );
        for n in 2..300 {
            let mut v: Vec<usize> = CoarseToFine::new(n).collect();
            v.sort();
            assert_eq!(v, (1..n).collect::<Vec<_>>(), "n = {n}");
        }
    }
}
