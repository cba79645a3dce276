//! The whole task from where the robot stands, in stages: for each caging stage (`open`,
//! `close`) a free motion to a pre-grasp pose, the straight approach onto the first caging
//! grasp, the caging plan (smoothed) and, when a stage follows, the straight retreat off the
//! last grasp; `move` a free motion; `carry` the pick (free motion, straight approach onto
//! the item's grip), the lift, the carrying free motion and the straight placing; `release`
//! the straight retreat off the item, which then rests where it was put.
//!
//! Entry points: [`plan_task`] with a [`TaskRequest`] (its [`Stage`]s, or without them the
//! problem's task, and an [`End`]; [`TaskSettings`]) → [`TaskPlan`] (segments of
//! [`SegmentKind`], each a path of (q, rho, grasp) with its stage and the item in the
//! hand); [`super::validate_task`] (the independent re-check); [`TaskPlan::to_json`].
//! Without a start configuration and stages, and with [`End::Stay`], the task is the caging
//! plan alone.

use serde::{Deserialize, Serialize};

use super::hand_motion::hand_motion;
use super::motion::plan_motion;
use super::search::{Search, dist};
use super::stage::{Stage, StageKind, Target, check_stages};
use super::straight::{Release, Releases, back_off, back_off_directions};
pub use super::task_settings::TaskSettings;
use super::{Plan, PlanRequest, PlanStatus, SmoothReport, Termination, plan, smooth};
use crate::caging::cages;
use crate::error::{Error, Result};
use crate::grasp::GraspSet;
use crate::ik::Solutions;
use crate::item::ItemState;
use crate::math::{Pose, Real};
use crate::problem::Problem;
use crate::rng::{Stream, stream};

/// Where the robot ends the task.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum End {
    /// Where the last stage leaves it (after a caging stage: holding the last grasp).
    #[default]
    Stay,
    /// Back off the handle and move to the home configuration (a last `move` stage).
    Home,
    /// Back off the handle and move to this configuration (a last `move` stage).
    At(Vec<Real>),
}

/// A whole task: the caging plans' request, where the arm is, the stages and where it
/// should end.
#[derive(Debug, Clone)]
pub struct TaskRequest {
    pub plan: PlanRequest,
    /// The robot's configuration now (`None`: start at the first caging plan's first
    /// configuration, as a caging plan alone does; at home when the first stage is not a
    /// caging stage).
    pub q_start: Option<Vec<Real>>,
    /// The stages in order (empty: one `open` stage, the problem's task).
    pub stages: Vec<Stage>,
    /// A last `move` stage (home, or a configuration) unless [`End::Stay`].
    pub end: End,
    pub settings: TaskSettings,
}

impl TaskRequest {
    /// The stages planned: the request's (or the problem's task as one `open`), then the
    /// end's `move`.
    pub fn effective_stages(&self, problem: &Problem) -> Vec<Stage> {
        let mut stages = if self.stages.is_empty() {
            vec![Stage::open(problem.goal.clone())]
        } else {
            self.stages.clone()
        };
        match &self.end {
            End::Stay => {}
            End::Home => stages.push(Stage::move_to(Target::Home).named("home")),
            End::At(q) => stages.push(Stage::move_to(Target::Joints(q.clone())).named("end")),
        }
        stages
    }
}

/// What a segment of a task does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SegmentKind {
    /// Free motion (the object still; the held item, if any, in the hand).
    Free,
    /// The straight line from the pre-grasp pose onto the first caging grasp.
    Approach,
    /// A caging plan: the object moves with the hand.
    Caging,
    /// The straight line off the last caging grasp.
    Retreat,
    /// The straight line onto an item's grip.
    Pick,
    /// The straight line lifting the item off where it rested.
    Lift,
    /// The straight line putting the item where it goes.
    Place,
    /// The straight line off the item left there.
    Release,
    /// The hand opens, the arm still (off a caging grasp, off an item put down).
    OpenHand,
    /// The hand closes, the arm still (onto a caging grasp, around an item's grip).
    CloseHand,
}

impl SegmentKind {
    /// Whether only the hand moves.
    pub fn moves_hand(self) -> bool {
        matches!(self, SegmentKind::OpenHand | SegmentKind::CloseHand)
    }

    /// Whether a segment of this kind keeps the clearance from the obstacles, the object
    /// and the items ([`crate::collision::CollisionOptions::clearance`];
    /// [`super::motion_gap`]): free motions do; the other segments are checked exactly — a
    /// straight line ends or starts with the hand on what it grasps and the arm reaching in
    /// beside it (its far end, where a free motion joins, keeps the clearance where it can),
    /// caging is the paper's exact check, and only the hand moves on `open_hand` and
    /// `close_hand`.
    pub fn keeps_clearance(self) -> bool {
        self == SegmentKind::Free
    }
}

/// A segment: waypoints (q, rho, grasp); straight edges between them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Segment {
    pub kind: SegmentKind,
    /// Index of the stage it belongs to.
    #[serde(default)]
    pub stage: usize,
    /// The item the segment moves or touches (an index into the problem's items): in the
    /// hand on `lift`, `place` and a carrying `free`; resting on `pick` (the hand reaching
    /// it) and `release` (the hand leaving it).
    #[serde(default)]
    pub item: Option<usize>,
    pub q: Vec<Vec<Real>>,
    pub rho: Vec<Vec<Real>>,
    /// The caging grasp per waypoint (caging segments only).
    pub grasp: Vec<Option<usize>>,
    /// The hand's opening per waypoint (0: the caging preshape, 1: open; see
    /// [`crate::hand::Hand`]): constant along every segment but `open_hand` and
    /// `close_hand`, where only it changes.
    pub hand: Vec<Real>,
}

impl Segment {
    /// The gap the segment keeps from the obstacles, the object and the items in `world`
    /// (the world along it, the hand at its opening): a free motion keeps
    /// [`super::motion_gap`] of its ends; the other kinds are checked exactly.
    pub fn gap(&self, world: &Problem, base: &Pose) -> super::MotionGap {
        match (self.kind.keeps_clearance(), self.q.first(), self.q.last()) {
            (true, Some(a), Some(b)) => super::motion_gap(world, base, &self.rho[0], a, b),
            _ => super::MotionGap::NONE,
        }
    }

    /// The collision checks along the segment in `world` (see [`Segment::gap`]).
    pub fn checks(&self, world: &Problem, base: &Pose) -> super::GapCheck {
        let (a, b) = (&self.q[0], &self.q[self.q.len() - 1]);
        super::GapCheck::with_gap(world, self.gap(world, base), a, b)
    }

    /// The item in the hand along the segment.
    pub fn held(&self) -> Option<usize> {
        match self.kind {
            SegmentKind::Lift | SegmentKind::Place | SegmentKind::Free => self.item,
            _ => None,
        }
    }

    /// A segment that keeps the object still and the hand at `opening`.
    fn free(
        kind: SegmentKind,
        stage: usize,
        item: Option<usize>,
        q: Vec<Vec<Real>>,
        rho: &[Real],
        opening: Real,
    ) -> Segment {
        let n = q.len();
        Segment {
            kind,
            stage,
            item,
            rho: vec![rho.to_vec(); n],
            grasp: vec![None; n],
            hand: vec![opening; n],
            q,
        }
    }

    /// The hand through `openings` with the arm at `q` and the object at `rho`: `open_hand`
    /// when it ends more open than it starts, else `close_hand`.
    fn hand_motion(
        stage: usize,
        item: Option<usize>,
        q: &[Real],
        rho: &[Real],
        openings: Vec<Real>,
    ) -> Segment {
        let n = openings.len();
        let opens = openings.last() > openings.first();
        Segment {
            kind: if opens {
                SegmentKind::OpenHand
            } else {
                SegmentKind::CloseHand
            },
            stage,
            item,
            q: vec![q.to_vec(); n],
            rho: vec![rho.to_vec(); n],
            grasp: vec![None; n],
            hand: openings,
        }
    }

    /// The caging segment of a plan's steps (the hand at the preshape).
    fn caging(stage: usize, steps: &[super::Step]) -> Segment {
        Segment {
            kind: SegmentKind::Caging,
            stage,
            item: None,
            q: steps.iter().map(|s| s.q.clone()).collect(),
            rho: steps.iter().map(|s| s.rho.clone()).collect(),
            grasp: steps.iter().map(|s| Some(s.grasp)).collect(),
            hand: vec![0.0; steps.len()],
        }
    }
}

/// The openings a straight line onto or off a grasp is tried with, in order
/// ([`crate::hand::OPENINGS`]; only the preshape for a hand that does not open).
fn line_openings(problem: &Problem) -> &'static [Real] {
    if problem.hand.opens() {
        &crate::hand::OPENINGS
    } else {
        &[0.0]
    }
}

/// The hand's opening at the start of a task: open, or the preshape for a hand that does
/// not open.
fn start_opening(problem: &Problem) -> Real {
    if problem.hand.opens() { 1.0 } else { 0.0 }
}

/// A planned task: the status, the stages planned, one caging plan per caging segment (in
/// order, smoothed when asked), and the segments in order (a caging plan's steps are its
/// caging segment).
#[derive(Debug, Clone, PartialEq)]
pub struct TaskPlan {
    pub status: PlanStatus,
    pub stages: Vec<Stage>,
    pub caging: Vec<Plan>,
    /// Grasp switches and path length of each caging plan before and after smoothing.
    pub smoothing: Vec<Option<SmoothReport>>,
    pub segments: Vec<Segment>,
    /// The robot's base in the world.
    pub base: Pose,
    pub planner: String,
    pub seed: u64,
    pub joint_names: Vec<String>,
    pub seconds: Real,
}

impl TaskPlan {
    /// Joint-space length of every segment, in order.
    pub fn segment_lengths(&self) -> Vec<Real> {
        self.segments
            .iter()
            .map(|s| s.q.windows(2).map(|w| dist(&w[0], &w[1])).sum())
            .collect()
    }
}

/// A solved caging plan as a task that starts at its pre-grasp pose: the straight approach
/// onto the plan's first grasp (or a nearby grasp of it, a regrasp step), then the plan —
/// what a robot that already stands at the pre-grasp pose executes, and what
/// [`crate::sim`] plays for a plan file. The plan's own base and planner; the status says
/// why when no straight approach works. `planner_settings` gives the bounds (ε1, ε2) of a
/// regrasp step.
pub fn task_from_plan(
    problem: &Problem,
    grasps: &GraspSet,
    plan: &Plan,
    planner_settings: &super::PlannerSettings,
    settings: &TaskSettings,
) -> Result<TaskPlan> {
    settings.validate()?;
    let started = std::time::Instant::now();
    let planner = super::PlannerKind::parse(&plan.planner)?;
    let preq = PlanRequest {
        planner,
        base: Some(plan.base),
        seed: plan.seed,
        settings: planner_settings.clone(),
    };
    let goal = plan
        .steps
        .last()
        .map(|s| s.rho.clone())
        .unwrap_or_else(|| problem.goal.clone());
    let mut task = TaskPlan {
        status: plan.status.clone(),
        stages: vec![Stage::open(goal)],
        caging: vec![plan.clone()],
        smoothing: vec![None],
        segments: Vec::new(),
        base: plan.base,
        planner: plan.planner.clone(),
        seed: plan.seed,
        joint_names: plan.joint_names.clone(),
        seconds: 0.0,
    };
    if !plan.status.is_solved() || plan.steps.is_empty() {
        return Ok(task);
    }
    let local = Termination::new(None, None);
    let eps = (
        preq.settings.bounds.epsilon1,
        preq.settings.epsilon2(planner),
    );
    let all: Vec<usize> = (0..grasps.grasps.len()).collect();
    let mut steps = plan.steps.clone();
    let mut s = Search::new(problem, grasps, &preq, &local)?;
    let mut why = String::new();
    let mut found = None;
    for &opening in line_openings(problem) {
        let open = problem.at_opening(opening)?;
        let mut so = Search::new(&open, grasps, &preq, &local)?;
        match Releases::new(&steps[0]).next(&mut s, &mut so, opening, grasps, &all, eps, settings) {
            Ok(r) => {
                found = Some(r);
                break;
            }
            Err(w) => {
                if why.is_empty() {
                    why = w;
                }
            }
        }
    }
    match found {
        None => {
            task.status = PlanStatus::NoSolution {
                reason: format!("approach: {why}"),
            };
        }
        Some(r) => {
            let mut line = r.line;
            line.reverse();
            if let Some(step) = r.regrasp {
                steps.insert(0, step);
            }
            let mut closing = r.hand;
            closing.reverse();
            let rho = steps[0].rho.clone();
            let at = line.last().expect("nonempty").clone();
            task.segments.push(Segment::free(
                SegmentKind::Approach,
                0,
                None,
                line,
                &rho,
                r.opening,
            ));
            task.segments
                .push(Segment::hand_motion(0, None, &at, &rho, closing));
            task.segments.push(Segment::caging(0, &steps));
            task.caging[0].steps = steps;
        }
    }
    task.seconds = started.elapsed().as_secs_f64();
    Ok(task)
}

/// A straight line computed on first use, kept for the next.
fn cached(
    slot: &mut Option<std::result::Result<Vec<Vec<Real>>, String>>,
    compute: impl FnOnce() -> std::result::Result<Vec<Vec<Real>>, String>,
) -> std::result::Result<Vec<Vec<Real>>, String> {
    slot.get_or_insert_with(compute).clone()
}

/// The seed of stage `k`'s caging plan: the request's for the first, a mix for the rest.
fn stage_seed(seed: u64, k: usize) -> u64 {
    if k == 0 {
        return seed;
    }
    // SplitMix64's finalizer over (seed, k): well-spread, deterministic.
    let mut z = seed ^ (k as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Plans the whole task. Bad input (a start or end configuration of the wrong length or
/// outside the limits, a stage that cannot follow the ones before, an item touching
/// something where it rests, bad settings) is an error naming the stage and field;
/// failing (a caging plan, a straight line, a free motion) is the returned task's status,
/// naming the stage and the segment.
pub fn plan_task(
    problem: &Problem,
    grasps: &GraspSet,
    req: &TaskRequest,
    term: &Termination,
) -> Result<TaskPlan> {
    let started = std::time::Instant::now();
    req.settings.validate()?;
    let tree = &problem.robot.tree;
    if let Some(q) = &req.q_start {
        tree.check_q(q, "start configuration")?;
        if !tree.within_limits(q) {
            return Err(Error::Invalid {
                what: "start configuration".into(),
                message: format!("{q:?} is outside the joint limits {:?}", tree.limits()),
            });
        }
    }
    if let End::At(q) = &req.end {
        tree.check_q(q, "end configuration")?;
    }
    let stages = req.effective_stages(problem);
    check_stages(problem, &stages)?;
    check_items_at_rest(problem)?;
    let base = req.plan.base.unwrap_or(problem.base_pose);
    let mut run = Run {
        problem,
        grasps,
        req,
        term,
        base,
        states: problem.initial_item_states(),
        q: req.q_start.clone(),
        rho: problem.start.clone(),
        held: None,
        segments: Vec::new(),
        caging: Vec::new(),
        smoothing: Vec::new(),
        motions: 0,
        hand: start_opening(problem),
    };
    let mut status = PlanStatus::Solved;
    // A hand that starts on the handle (a task re-planned after the approach, fingers still
    // open around it) backs off it first, as the retreat of a caging stage does.
    if let Some(why) = run.off_the_handle()? {
        return Ok(TaskPlan {
            status: PlanStatus::NoSolution { reason: why },
            stages,
            caging: Vec::new(),
            smoothing: Vec::new(),
            segments: Vec::new(),
            base,
            planner: req.plan.planner.name().into(),
            seed: req.plan.seed,
            joint_names: tree.joint_names(),
            seconds: started.elapsed().as_secs_f64(),
        });
    }
    for (k, st) in stages.iter().enumerate() {
        let last = k + 1 == stages.len();
        let outcome = match &st.kind {
            StageKind::Open { to } | StageKind::Close { to } => run.caging(k, to, last)?,
            StageKind::Move { to } => run.move_to(k, to)?,
            StageKind::Carry { item, to } => {
                let i = problem
                    .items
                    .iter()
                    .position(|it| &it.name == item)
                    .expect("checked by check_stages");
                run.carry(k, i, to)?
            }
            StageKind::Release => run.release(k)?,
        };
        if let Err(s) = outcome {
            let prefix = format!("stage {k} `{}` ({})", st.name, st.kind.label());
            status = match s {
                PlanStatus::NoSolution { reason } => PlanStatus::NoSolution {
                    reason: format!("{prefix}: {reason}"),
                },
                PlanStatus::Timeout { reason } => PlanStatus::Timeout {
                    reason: format!("{prefix}: {reason}"),
                },
                PlanStatus::InvalidStart { reason } => PlanStatus::InvalidStart {
                    reason: format!("{prefix}: {reason}"),
                },
                PlanStatus::InvalidTask { reason } => PlanStatus::InvalidTask {
                    reason: format!("{prefix}: {reason}"),
                },
                PlanStatus::Solved => PlanStatus::Solved,
            };
            break;
        }
    }
    let solved = status.is_solved();
    Ok(TaskPlan {
        status,
        stages,
        caging: run.caging,
        smoothing: run.smoothing,
        segments: if solved { run.segments } else { Vec::new() },
        base,
        planner: req.plan.planner.name().to_string(),
        seed: req.plan.seed,
        joint_names: tree.joint_names(),
        seconds: started.elapsed().as_secs_f64(),
    })
}

/// Every item where it first rests must be clear of the obstacles, the object and the
/// other items (an item sunk into its table cannot be lifted off it).
fn check_items_at_rest(problem: &Problem) -> Result<()> {
    let mut cd = problem.world.data();
    for (i, item) in problem.items.iter().enumerate() {
        let Some(e) = problem.item_obstacle(i) else {
            continue;
        };
        if let Some(c) = problem
            .world
            .obstacle_report(e, &problem.start, &mut cd)
            .first()
        {
            return Err(Error::Invalid {
                what: format!("item `{}`.pose", item.name),
                message: format!(
                    "where it rests it touches `{}` ({:.4} m deep); lift it clear (1 mm will do)",
                    c.b,
                    (-c.distance).max(0.0)
                ),
            });
        }
    }
    Ok(())
}

type Outcome = std::result::Result<(), PlanStatus>;

/// How many ways onto the handle (the plan's first step, then nearby grasps of it) a caging
/// stage tries the free motion to the pre-grasp pose for.
pub const APPROACHES: usize = 3;

/// How many (pick, place) configuration pairs a `carry` tries the free motions for.
pub const CARRY_PAIRS: usize = 3;

fn no(reason: String) -> Outcome {
    Err(PlanStatus::NoSolution { reason })
}

/// The state of a task being planned: where the arm, the object and the items are.
struct Run<'a> {
    problem: &'a Problem,
    grasps: &'a GraspSet,
    req: &'a TaskRequest,
    term: &'a Termination,
    base: Pose,
    states: Vec<ItemState>,
    q: Option<Vec<Real>>,
    rho: Vec<Real>,
    held: Option<usize>,
    segments: Vec<Segment>,
    caging: Vec<Plan>,
    smoothing: Vec<Option<SmoothReport>>,
    motions: usize,
    /// The hand's opening now (a task starts with the hand open).
    hand: Real,
}

impl Run<'_> {
    /// The problem with the items where they are now (the hand at the preshape).
    fn world(&self) -> Result<Problem> {
        if self.problem.items.is_empty() {
            return Ok(self.problem.clone());
        }
        self.problem.with_items(&self.states)
    }

    fn plan_request(&self, k: usize) -> PlanRequest {
        PlanRequest {
            base: Some(self.base),
            seed: stage_seed(self.req.plan.seed, k),
            ..self.req.plan.clone()
        }
    }

    /// The arm now: the start configuration, or home.
    fn q_now(&self) -> Vec<Real> {
        self.q.clone().unwrap_or_else(|| self.problem.home.clone())
    }

    /// A free motion in `world` (the hand at the preshape; the motion is planned with the
    /// hand as it is now), pushed as a segment of stage `k`.
    fn free_motion(
        &mut self,
        world: &Problem,
        k: usize,
        from: &[Real],
        to: &[Real],
        what: &str,
    ) -> Result<Outcome> {
        let segment = self.motions;
        self.motions += 1;
        let shaped = world.at_opening(self.hand)?;
        let m = plan_motion(
            &shaped,
            &self.base,
            &self.rho,
            from,
            to,
            &self.req.settings.motion,
            &mut stream(self.req.plan.seed, Stream::Motion { segment }),
            self.term,
        )?;
        Ok(match m {
            Err(f) => no(format!("free motion {what}: {}", f.reason)),
            Ok(m) => {
                let seg = Segment::free(
                    SegmentKind::Free,
                    k,
                    self.held,
                    m.path,
                    &self.rho,
                    self.hand,
                );
                self.segments.push(seg);
                Ok(())
            }
        })
    }

    /// The hand through `openings` at the arm's configuration `q`, pushed as a segment of
    /// stage `k` (nothing when it does not move).
    fn push_hand(&mut self, k: usize, item: Option<usize>, q: &[Real], openings: Vec<Real>) {
        let (Some(&first), Some(&last)) = (openings.first(), openings.last()) else {
            return;
        };
        if first == last {
            return;
        }
        self.segments
            .push(Segment::hand_motion(k, item, q, &self.rho, openings));
        self.hand = last;
    }

    /// The hand from its opening now to `to` at `q` in `world` (the hand at the preshape),
    /// checked; the reason when a shape on the way touches something.
    fn move_hand(
        &mut self,
        world: &Problem,
        k: usize,
        q: &[Real],
        to: Real,
    ) -> std::result::Result<(), String> {
        if self.hand == to {
            return Ok(());
        }
        let openings = hand_motion(world, &self.base, q, &self.rho, self.hand, to)?;
        self.push_hand(k, None, q, openings);
        Ok(())
    }

    /// When the hand starts caging the handle (the grasp set's cage test at the hand's pose;
    /// a free motion cannot leave a cage), it opens and backs off first (`open_hand` and
    /// `retreat` segments); the reason when it cannot. Nothing when the hand starts off the
    /// handle (or the start collides: the first free motion reports that).
    fn off_the_handle(&mut self) -> Result<Option<String>> {
        let Some(q0) = self.q.clone() else {
            return Ok(None);
        };
        let world = self.world()?;
        let preq = self.plan_request(0);
        let local = Termination::new(None, None);
        let mut s = Search::new(&world, self.grasps, &preq, &local)?;
        let mut data = world.robot.data();
        let tip = world.robot.tip_kinematics(&q0, &self.base, &mut data);
        if !s.config_free(&q0, &self.rho) {
            return Ok(None);
        }
        let mut cd = world.world.data();
        world.world.place_object(&self.rho, &mut cd);
        let g = cd.object_poses()[world.world.object.handle].inverse() * tip;
        let mut rng = stream(self.req.plan.seed, Stream::Query);
        if !cages(
            &world.world,
            &g,
            &self.rho,
            &self.grasps.options.cage,
            &mut rng,
            &mut cd,
        ) {
            return Ok(None);
        }
        // The hand starts closed around the handle.
        self.hand = 0.0;
        let dirs = back_off_directions(None);
        let mut why = String::new();
        for &opening in line_openings(&world) {
            let openings = match hand_motion(&world, &self.base, &q0, &self.rho, 0.0, opening) {
                Ok(o) => o,
                Err(w) => {
                    why = w;
                    continue;
                }
            };
            let open = world.at_opening(opening)?;
            let mut so = Search::new(&open, self.grasps, &preq, &local)?;
            match back_off(&mut so, &q0, &self.rho, &tip, &self.req.settings, &dirs) {
                Err(w) => {
                    if why.is_empty() {
                        why = w;
                    }
                }
                Ok(line) => {
                    self.push_hand(0, None, &q0, openings);
                    self.q = Some(line.last().expect("nonempty").clone());
                    let seg =
                        Segment::free(SegmentKind::Retreat, 0, None, line, &self.rho, opening);
                    self.segments.push(seg);
                    return Ok(None);
                }
            }
        }
        Ok(Some(format!(
            "the start configuration has the hand around the handle and it cannot open and back off: {why}"
        )))
    }

    /// An `open` or `close` stage.
    fn caging(&mut self, k: usize, to: &[Real], last: bool) -> Result<Outcome> {
        let world = self.world()?.with_task(self.rho.clone(), to.to_vec())?;
        let preq = self.plan_request(k);
        let raw = plan(&world, self.grasps, &preq, self.term)?;
        let (mut caging, smoothing) = if self.req.settings.smooth && raw.status.is_solved() {
            let (p, r) = smooth(&world, self.grasps, &raw, &preq)?;
            (p, Some(r))
        } else {
            (raw, None)
        };
        if !caging.status.is_solved() {
            return Ok(Err(caging.status));
        }
        let local = Termination::new(None, None);
        let mut s = Search::new(&world, self.grasps, &preq, &local)?;
        let eps = (
            preq.settings.bounds.epsilon1,
            preq.settings.epsilon2(preq.planner),
        );
        let settings = &self.req.settings;
        // The hand on the straight lines: open, else less and less open.
        let shaped: Vec<(Real, Problem)> = line_openings(&world)
            .iter()
            .map(|&o| world.at_opening(o).map(|p| (o, p)))
            .collect::<Result<_>>()?;
        let mut searches: Vec<(Real, Search<'_>)> = shaped
            .iter()
            .map(|(o, p)| Search::new(p, self.grasps, &preq, &local).map(|s| (*o, s)))
            .collect::<Result<_>>()?;
        let all: Vec<usize> = (0..self.grasps.grasps.len()).collect();
        // The ways onto (or off) a step: with the hand at the first opening that has any.
        let ways = |step: &super::Step,
                    pool: &[usize],
                    s: &mut Search<'_>,
                    searches: &mut [(Real, Search<'_>)],
                    n: usize|
         -> std::result::Result<Vec<Release>, String> {
            let mut why = String::new();
            for (opening, so) in searches.iter_mut() {
                let mut out = Vec::new();
                let mut ways = Releases::new(step);
                while out.len() < n {
                    match ways.next(s, so, *opening, self.grasps, pool, eps, settings) {
                        Ok(r) => out.push(r),
                        Err(w) => {
                            if why.is_empty() {
                                why = w;
                            }
                            break;
                        }
                    }
                }
                if !out.is_empty() {
                    return Ok(out);
                }
            }
            Err(why)
        };
        // The straight lines first (they may add a regrasp step to the caging plan), then
        // the free motion. The approach: from the plan's first step, or from a nearby grasp
        // of it (a regrasp step) when the step's back-off or the free motion to its
        // pre-grasp pose fails — up to APPROACHES ways onto the handle.
        let approaches = match &self.q {
            None => Vec::new(),
            Some(_) => match ways(&caging.steps[0], &all, &mut s, &mut searches, APPROACHES) {
                Err(why) => return Ok(no(format!("approach: {why}"))),
                Ok(a) => a,
            },
        };
        let retreat = if last {
            None
        } else {
            let step = caging
                .steps
                .last()
                .expect("a solved plan has steps")
                .clone();
            match ways(&step, &self.grasps.contact, &mut s, &mut searches, 1) {
                Err(why) => return Ok(no(format!("retreat: {why}"))),
                Ok(mut r) => {
                    let r = r.remove(0);
                    if let Some(step) = r.regrasp.clone() {
                        caging.steps.push(step);
                    }
                    Some(r)
                }
            }
        };
        drop((s, searches));
        if let Some(q0) = self.q.clone() {
            let mut last_err = None;
            for a in approaches {
                let mut line = a.line;
                line.reverse();
                let mark = (self.segments.len(), self.hand);
                let pre_grasp = line[0].clone();
                let grasp_q = line.last().expect("nonempty").clone();
                // At the pre-grasp pose the hand takes the line's opening.
                let reached =
                    match self.free_motion(&world, k, &q0, &pre_grasp, "to the pre-grasp pose")? {
                        Ok(()) => self.move_hand(&world, k, &pre_grasp, a.opening),
                        Err(e) => {
                            last_err = Some(e);
                            self.segments.truncate(mark.0);
                            self.hand = mark.1;
                            continue;
                        }
                    };
                if let Err(why) = reached {
                    last_err = Some(PlanStatus::NoSolution {
                        reason: format!("at the pre-grasp pose: {why}"),
                    });
                    self.segments.truncate(mark.0);
                    self.hand = mark.1;
                    continue;
                }
                if let Some(step) = a.regrasp {
                    caging.steps.insert(0, step);
                }
                let seg = Segment::free(SegmentKind::Approach, k, None, line, &self.rho, a.opening);
                self.segments.push(seg);
                let mut closing = a.hand;
                closing.reverse();
                self.push_hand(k, None, &grasp_q, closing);
                last_err = None;
                break;
            }
            if let Some(e) = last_err {
                return Ok(Err(e));
            }
        }
        // Without a start configuration the task starts holding the first grasp.
        self.hand = 0.0;
        let steps = &caging.steps;
        self.segments.push(Segment::caging(k, steps));
        self.rho = to.to_vec();
        self.q = Some(steps.last().expect("nonempty").q.clone());
        if let Some(r) = retreat {
            let at = self.q.clone().expect("set above");
            self.push_hand(k, None, &at, r.hand);
            self.q = Some(r.line.last().expect("nonempty").clone());
            let seg = Segment::free(SegmentKind::Retreat, k, None, r.line, &self.rho, r.opening);
            self.segments.push(seg);
        }
        self.caging.push(caging);
        self.smoothing.push(smoothing);
        Ok(Ok(()))
    }

    /// Collision-free IK solutions for a world tip pose in `world`, nearest `near` first.
    fn solutions(
        &self,
        world: &Problem,
        k: usize,
        tip: &Pose,
        near: &[Real],
    ) -> Result<Vec<Vec<Real>>> {
        let preq = self.plan_request(k);
        let local = Termination::new(None, None);
        let mut s = Search::new(world, self.grasps, &preq, &local)?;
        let mut sols = Solutions::new(s.dof);
        s.ik_all(tip, &self.rho, usize::MAX, &mut sols);
        let mut out: Vec<Vec<Real>> = (0..sols.len()).map(|i| sols.get(i).to_vec()).collect();
        let mut q = vec![0.0; s.dof];
        for seed in [near, &self.problem.home] {
            if s.ik_reach(tip, &self.rho, seed, &mut q) && !out.iter().any(|o| dist(o, &q) < 1e-6) {
                out.push(q.clone());
            }
        }
        out.sort_by(|a, b| dist(a, near).total_cmp(&dist(b, near)));
        Ok(out)
    }

    /// A `move` stage.
    fn move_to(&mut self, k: usize, to: &Target) -> Result<Outcome> {
        let world = self.world()?;
        let q0 = self.q_now();
        let goal = match to {
            Target::Home => self.problem.home.clone(),
            Target::Joints(q) => q.clone(),
            Target::Tip(p) => {
                let shaped = world.at_opening(self.hand)?;
                let shaped = shaped.keeping(shaped.world.clearance());
                match self.solutions(&shaped, k, p, &q0)?.first() {
                    Some(q) => q.clone(),
                    None => {
                        return Ok(no(
                            "no collision-free IK solution puts the tip at the target pose".into(),
                        ));
                    }
                }
            }
        };
        if let Err(e) = self.free_motion(&world, k, &q0, &goal, "to the target")? {
            return Ok(Err(e));
        }
        self.q = Some(goal);
        Ok(Ok(()))
    }

    /// A `carry` stage: pick item `i` up (the open hand onto its grip, the hand closed
    /// around it), lift it, carry it, put it at `to`. The arm's configurations at the pick
    /// and at the place are chosen together: of the IK solutions for each, the pairs
    /// nearest each other in joint space first (a carry that changes the arm's branch is a
    /// long, narrow free motion), each with its straight lines and the hand's closing
    /// checked; the first [`CARRY_PAIRS`] pairs whose lines work are tried for the free
    /// motions.
    fn carry(&mut self, k: usize, i: usize, to: &Pose) -> Result<Outcome> {
        let item = self.problem.items[i].clone();
        let ItemState::Resting(at) = self.states[i] else {
            unreachable!("check_stages refuses carrying a held item")
        };
        let settings = self.req.settings.clone();
        let preq = self.plan_request(k);
        let local = Termination::new(None, None);
        let q0 = self.q_now();
        let resting = self.world()?;
        let open_hand = start_opening(&resting);
        let resting_open = resting.at_opening(open_hand)?;
        self.states[i] = ItemState::Held;
        let holding = self.world();
        self.states[i] = ItemState::Resting(at);
        let holding = holding?;
        let grip = item.tip_at(&at);
        let place_tip = item.tip_at(to);
        let mut picks = self.solutions(&resting, k, &grip, &q0)?;
        let mut places = self.solutions(&holding, k, &place_tip, &q0)?;
        picks.truncate(self.req.settings.grip_solutions);
        places.truncate(self.req.settings.grip_solutions);
        if picks.is_empty() {
            return Ok(no(format!(
                "no IK solution reaches `{}`'s grip collision-free",
                item.name
            )));
        }
        if places.is_empty() {
            return Ok(no(format!(
                "no collision-free IK solution holds `{}` at its target",
                item.name
            )));
        }
        let mut pairs: Vec<(Real, usize, usize)> = Vec::new();
        for (a, p) in picks.iter().enumerate() {
            for (b, q) in places.iter().enumerate() {
                pairs.push((dist(p, q) + 0.25 * dist(&q0, p), a, b));
            }
        }
        pairs.sort_by(|x, y| x.0.total_cmp(&y.0).then((x.1, x.2).cmp(&(y.1, y.2))));
        type Line = Option<std::result::Result<Vec<Vec<Real>>, String>>;
        let dirs = back_off_directions(None);
        let up = grip.rotation.inverse() * nalgebra::Vector3::z();
        let lift_dirs = back_off_directions(Some([up.x, up.y, up.z]));
        let mut pick_lines: Vec<Line> = vec![None; picks.len()];
        let mut lift_lines: Vec<Line> = vec![None; picks.len()];
        let mut place_lines: Vec<Line> = vec![None; places.len()];
        let mut release_lines: Vec<Line> = vec![None; places.len()];
        let mut closings: Vec<Line> = vec![None; picks.len()];
        let mut s_open = Search::new(&resting_open, self.grasps, &preq, &local)?;
        let mut s_hold = Search::new(&holding, self.grasps, &preq, &local)?;
        let rho = self.rho.clone();
        let base = self.base;
        let mut why = String::new();
        let mut tried = 0;
        for (_, a, b) in pairs {
            // The straight lines and the hand's closing of this pair, each computed once
            // over all pairs.
            let lines = (|| -> std::result::Result<_, String> {
                let closing = cached(&mut closings[a], || {
                    hand_motion(&resting, &base, &picks[a], &rho, open_hand, 0.0)
                        .map(|o| vec![o])
                        .map_err(|w| format!("closing the hand on `{}`: {w}", item.name))
                })?;
                let pick = cached(&mut pick_lines[a], || {
                    back_off(&mut s_open, &picks[a], &rho, &grip, &settings, &dirs)
                        .map_err(|w| format!("approach onto `{}`: {w}", item.name))
                })?;
                let lift = cached(&mut lift_lines[a], || {
                    back_off(&mut s_hold, &picks[a], &rho, &grip, &settings, &lift_dirs)
                        .map_err(|w| format!("lifting `{}`: {w}", item.name))
                })?;
                let place = cached(&mut place_lines[b], || {
                    back_off(&mut s_hold, &places[b], &rho, &place_tip, &settings, &dirs)
                        .map_err(|w| format!("putting `{}` at its target: {w}", item.name))
                })?;
                // The hand lets go there: the `release` stage's line, in its world (the item
                // resting where this place puts it), planned again there the same way.
                cached(&mut release_lines[b], || {
                    let mut data = self.problem.robot.data();
                    let tip = self
                        .problem
                        .robot
                        .forward_kinematics(&places[b], &base, &mut data);
                    let mut states = self.states.clone();
                    states[i] = ItemState::Resting(item.pose_in_hand(&tip));
                    let left = self
                        .problem
                        .with_items(&states)
                        .and_then(|w| w.at_opening(open_hand))
                        .map_err(|e| e.to_string())?;
                    let mut s = Search::new(&left, self.grasps, &preq, &local)
                        .map_err(|e| e.to_string())?;
                    back_off(&mut s, &places[b], &rho, &tip, &settings, &dirs)
                        .map_err(|w| format!("letting go of `{}` at its target: {w}", item.name))
                })?;
                Ok((
                    closing.into_iter().next().unwrap_or_default(),
                    pick,
                    lift,
                    place,
                ))
            })();
            let (closing, pick, lift, mut place) = match lines {
                Ok(l) => l,
                Err(w) => {
                    why = w;
                    continue;
                }
            };
            if tried == CARRY_PAIRS {
                break;
            }
            tried += 1;
            let mut pick = pick;
            pick.reverse();
            place.reverse();
            let mark = (self.segments.len(), self.motions, self.hand);
            let q_lifted = lift.last().expect("nonempty").clone();
            let to_item = self.free_motion(&resting, k, &q0, &pick[0], "to the item")?;
            match to_item {
                Err(PlanStatus::NoSolution { reason }) => {
                    why = reason;
                    self.segments.truncate(mark.0);
                    continue;
                }
                Err(other) => return Ok(Err(other)),
                Ok(()) => {}
            }
            if let Err(w) = self.move_hand(&resting, k, &pick[0], open_hand) {
                why = format!("opening the hand above `{}`: {w}", item.name);
                self.segments.truncate(mark.0);
                self.hand = mark.2;
                continue;
            }
            self.segments.push(Segment::free(
                SegmentKind::Pick,
                k,
                Some(i),
                pick,
                &rho,
                open_hand,
            ));
            self.push_hand(k, Some(i), &picks[a], closing);
            self.held = Some(i);
            self.segments.push(Segment::free(
                SegmentKind::Lift,
                k,
                Some(i),
                lift,
                &rho,
                0.0,
            ));
            let what = format!("carrying `{}`", item.name);
            match self.free_motion(&holding, k, &q_lifted, &place[0], &what)? {
                Err(PlanStatus::NoSolution { reason }) => {
                    why = reason;
                    self.held = None;
                    self.hand = mark.2;
                    self.segments.truncate(mark.0);
                    continue;
                }
                Err(other) => return Ok(Err(other)),
                Ok(()) => {}
            }
            self.q = Some(place.last().expect("nonempty").clone());
            self.segments.push(Segment::free(
                SegmentKind::Place,
                k,
                Some(i),
                place,
                &rho,
                0.0,
            ));
            self.states[i] = ItemState::Held;
            return Ok(Ok(()));
        }
        Ok(no(why))
    }

    /// A `release` stage: the item rests where the hand holds it; the hand opens and backs
    /// off.
    fn release(&mut self, k: usize) -> Result<Outcome> {
        let i = self.held.expect("check_stages refuses releasing nothing");
        let item = &self.problem.items[i];
        let q = self.q_now();
        let mut data = self.problem.robot.data();
        let tip = self
            .problem
            .robot
            .forward_kinematics(&q, &self.base, &mut data);
        self.states[i] = ItemState::Resting(item.pose_in_hand(&tip));
        let world = self.world()?;
        let preq = self.plan_request(k);
        let local = Termination::new(None, None);
        let dirs = back_off_directions(None);
        let open_hand = start_opening(&world);
        let opening = match hand_motion(&world, &self.base, &q, &self.rho, 0.0, open_hand) {
            Ok(o) => o,
            Err(w) => return Ok(no(format!("letting go of `{}`: {w}", item.name))),
        };
        let open = world.at_opening(open_hand)?;
        let mut s = Search::new(&open, self.grasps, &preq, &local)?;
        let line = match back_off(&mut s, &q, &self.rho, &tip, &self.req.settings, &dirs) {
            Ok(line) => line,
            Err(w) => return Ok(no(format!("backing off `{}`: {w}", item.name))),
        };
        drop(s);
        self.held = None;
        self.push_hand(k, Some(i), &q, opening);
        self.q = Some(line.last().expect("nonempty").clone());
        let rho = self.rho.clone();
        self.segments.push(Segment::free(
            SegmentKind::Release,
            k,
            Some(i),
            line,
            &rho,
            open_hand,
        ));
        Ok(Ok(()))
    }
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct TaskFile {
    format: String,
    version: u32,
    cage_version: String,
    /// The scene it was planned for, and the hash of what it depends on
    /// ([`crate::problem::Problem::fingerprint`]); written by [`TaskPlan::save`].
    #[serde(default, skip_serializing_if = "String::is_empty")]
    scene: String,
    #[serde(default, skip_serializing_if = "String::is_empty")]
    fingerprint: String,
    planner: String,
    seed: u64,
    result: PlanStatus,
    /// The base link's pose in the world: [x, y, z, qw, qx, qy, qz].
    base: [Real; 7],
    joint_names: Vec<String>,
    stages: Vec<Stage>,
    smoothing: Vec<Option<SmoothReport>>,
    segments: Vec<Segment>,
}

impl TaskPlan {
    /// Versioned JSON (`cage-task` version 3): the status, the base, the joint names, the
    /// hand joints with their preshape and open values, the stages and every segment (its
    /// hand openings among them).
    pub fn to_json(&self) -> String {
        self.file_json(String::new(), String::new())
    }

    fn file_json(&self, scene: String, fingerprint: String) -> String {
        let f = TaskFile {
            format: "cage-task".into(),
            version: 3,
            cage_version: env!("CARGO_PKG_VERSION").into(),
            scene,
            fingerprint,
            planner: self.planner.clone(),
            seed: self.seed,
            result: self.status.clone(),
            base: crate::math::pose_serde::to_array(&self.base),
            joint_names: self.joint_names.clone(),
            stages: self.stages.clone(),
            smoothing: self.smoothing.clone(),
            segments: self.segments.clone(),
        };
        serde_json::to_string_pretty(&f).expect("serializable") + "\n"
    }

    /// CSV: `segment, stage, kind, item, <object joints>, <arm joints>, grasp, hand_opening`
    /// per waypoint.
    pub fn to_csv(&self, object_joints: &[String]) -> String {
        let mut s =
            super::file::csv_header("segment,stage,kind,item", object_joints, &self.joint_names);
        s.pop();
        s.push_str(",hand_opening\n");
        let opt = |v: Option<usize>| v.map(|g| g.to_string()).unwrap_or_default();
        for (k, seg) in self.segments.iter().enumerate() {
            let kind = serde_json::to_value(seg.kind).expect("serializable");
            let stage = self.stages.get(seg.stage).map_or("", |s| s.name.as_str());
            for i in 0..seg.q.len() {
                s.push_str(&format!(
                    "{k},{},{},{}",
                    csv_field(stage),
                    kind.as_str().unwrap_or(""),
                    opt(seg.item)
                ));
                for v in seg.rho[i].iter().chain(&seg.q[i]) {
                    s.push(',');
                    s.push_str(&v.to_string());
                }
                s.push_str(&format!(
                    ",{},{}\n",
                    opt(seg.grasp[i]),
                    seg.hand.get(i).copied().unwrap_or(0.0)
                ));
            }
        }
        s
    }

    /// Writes the task made for `problem` to `path` atomically: CSV when the name ends in
    /// `.csv`, else JSON recording the problem's name and fingerprint.
    pub fn save(&self, problem: &Problem, path: &std::path::Path) -> Result<()> {
        let joints = problem.object.tree.joint_names();
        crate::io::write_json_or_csv(
            path,
            || self.file_json(problem.name.clone(), problem.fingerprint()),
            || self.to_csv(&joints),
        )
    }
}

/// A CSV field, quoted when it holds a comma or a quote.
pub(crate) fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}
