//! The independent re-check of a whole task, and where its items are along it.
//!
//! Entry points: [`validate_task`] (every segment against the world of its moment: the
//! items where the task has put them, the held one in the hand); crate-internal
//! [`ItemTrack`] (the items' states followed along a task's segments or a trajectory's
//! samples, the worlds that go with them), shared with the trajectory validator.

use super::stage::{StageKind, check_stages};
use super::task::{SegmentKind, TaskPlan};
use super::validate::{Failure, FailureKind, Report, ValidationOptions, validate};
use crate::grasp::GraspSet;
use crate::item::ItemState;
use crate::math::{Pose, Real, fmt_rho};
use crate::model::KinData;
use crate::problem::Problem;
use serde::Serialize;

/// How far the tip may be from an item's grip when it picks the item up (m, rad).
const GRIP_TOLERANCE: (Real, Real) = (1e-4, 1e-3);

/// The items' states along a task, from the arm's configurations alone: an item is picked
/// up where it rests (the tip must be at its grip there) and rests where the tip leaves it.
pub(crate) struct ItemTrack<'a> {
    problem: &'a Problem,
    base: Pose,
    pub states: Vec<ItemState>,
    pub held: Option<usize>,
    worlds: Vec<(Vec<ItemState>, Problem)>,
    data: KinData,
}

impl<'a> ItemTrack<'a> {
    pub fn new(problem: &'a Problem, base: Pose) -> Self {
        ItemTrack {
            problem,
            base,
            states: problem.initial_item_states(),
            held: None,
            worlds: Vec::new(),
            data: problem.robot.data(),
        }
    }

    /// The tip's world pose at `q`.
    pub fn tip(&mut self, q: &[Real]) -> Pose {
        self.problem
            .robot
            .forward_kinematics(q, &self.base, &mut self.data)
    }

    /// The hand holds `held` from here on, the arm at `q`: picks an item up (the tip at its
    /// grip) or leaves one resting where it is. The reason when it cannot.
    pub fn hold(&mut self, held: Option<usize>, q: &[Real]) -> Result<(), String> {
        if held == self.held {
            return Ok(());
        }
        let tip = self.tip(q);
        if let Some(i) = self.held {
            let item = &self.problem.items[i];
            self.states[i] = ItemState::Resting(item.pose_in_hand(&tip));
            self.held = None;
        }
        if let Some(i) = held {
            let Some(item) = self.problem.items.get(i) else {
                return Err(format!("item {i} does not exist"));
            };
            let ItemState::Resting(at) = self.states[i] else {
                return Err(format!("`{}` is already in the hand", item.name));
            };
            let want = item.tip_at(&at);
            let (dp, da) = pose_error(&tip, &want);
            if dp > GRIP_TOLERANCE.0 || da > GRIP_TOLERANCE.1 {
                return Err(format!(
                    "the hand picks `{}` up {dp:.5} m / {da:.5} rad away from its grip",
                    item.name
                ));
            }
            self.states[i] = ItemState::Held;
            self.held = Some(i);
        }
        Ok(())
    }

    /// The world as the items are now.
    pub fn world(&mut self) -> Result<&Problem, String> {
        if self.problem.items.is_empty() {
            return Ok(self.problem);
        }
        let at = match self.worlds.iter().position(|(s, _)| *s == self.states) {
            Some(k) => k,
            None => {
                let w = self
                    .problem
                    .with_items(&self.states)
                    .map_err(|e| e.to_string())?;
                self.worlds.push((self.states.clone(), w));
                self.worlds.len() - 1
            }
        };
        Ok(&self.worlds[at].1)
    }
}

/// Where each item is along a motion, as the validators follow them: the arm at `qs[i]`
/// holds item `held[i]` (None: nothing) at step i, starting from the problem's resting
/// poses; an item is picked up at its grip and rests where the hand leaves it. Per step,
/// each item's world pose (the order of `problem.items`). Refuses a pick-up away from the
/// item's grip, naming the step.
pub fn item_poses(
    problem: &Problem,
    base: &Pose,
    qs: &[Vec<Real>],
    held: &[Option<usize>],
) -> crate::Result<Vec<Vec<Pose>>> {
    if qs.len() != held.len() {
        return Err(crate::Error::Dimension {
            what: "held items, one per configuration".into(),
            expected: qs.len(),
            got: held.len(),
        });
    }
    let mut track = ItemTrack::new(problem, *base);
    let mut out = Vec::with_capacity(qs.len());
    for (i, (q, h)) in qs.iter().zip(held).enumerate() {
        problem.robot.tree.check_q(q, &format!("step {i}: q"))?;
        track.hold(*h, q).map_err(|message| crate::Error::Invalid {
            what: format!("step {i}"),
            message,
        })?;
        let tip = track.tip(q);
        out.push(
            problem
                .items
                .iter()
                .zip(&track.states)
                .map(|(item, s)| match s {
                    ItemState::Resting(p) => *p,
                    ItemState::Held => item.pose_in_hand(&tip),
                })
                .collect(),
        );
    }
    Ok(out)
}

/// The clearance of one segment of a task: what it promises and what it keeps.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SegmentClearance {
    /// The gap the segment promises: a free motion's [`super::motion_gap`], none for the
    /// other kinds (checked exactly).
    pub promised: super::MotionGap,
    /// The smallest distance (m) from a robot link to an obstacle, the object or a resting
    /// item over the segment's waypoints, with that pair (robot link, other) and the
    /// waypoint; `None` when nothing comes within [`CLEARANCE_REPORTED`] of the robot.
    pub least: Option<LeastClearance>,
}

/// The closest pair of a segment (see [`SegmentClearance`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LeastClearance {
    pub distance: Real,
    pub link: String,
    pub other: String,
    pub waypoint: usize,
}

/// Distances beyond this (m) are reported as "more than" it ([`segment_clearances`]).
pub const CLEARANCE_REPORTED: Real = 0.1;

/// Per segment of `task`, the gap it promises and the least distance it keeps at its
/// waypoints, in the world of its moment (the items where the task put them, the hand at
/// its opening). Segments the validator would refuse (ragged, a pick-up off the grip) get
/// `least: None`.
pub fn segment_clearances(problem: &Problem, task: &TaskPlan) -> Vec<SegmentClearance> {
    let base = task.base;
    let mut track = ItemTrack::new(problem, base);
    let mut out = Vec::with_capacity(task.segments.len());
    for seg in &task.segments {
        let none = SegmentClearance {
            promised: super::MotionGap::NONE,
            least: None,
        };
        let (Some(q0), Some(&h)) = (seg.q.first(), seg.hand.first()) else {
            out.push(none);
            continue;
        };
        if seg.rho.len() != seg.q.len() || track.hold(seg.held(), q0).is_err() {
            out.push(none);
            continue;
        }
        let Ok(world) = track.world().map(|w| w.at_opening(h.clamp(0.0, 1.0))) else {
            out.push(none);
            continue;
        };
        let Ok(world) = world else {
            out.push(none);
            continue;
        };
        let w = &world.world;
        let mut cd = w.data();
        let mut least: Option<LeastClearance> = None;
        for (i, (q, rho)) in seg.q.iter().zip(&seg.rho).enumerate() {
            w.place(&base, q, rho, &mut cd);
            if let Some((d, link, other)) = w.placed_clearance(&cd, CLEARANCE_REPORTED)
                && least.as_ref().is_none_or(|l| d < l.distance)
            {
                least = Some(LeastClearance {
                    distance: d,
                    link,
                    other,
                    waypoint: i,
                });
            }
        }
        out.push(SegmentClearance {
            promised: seg.gap(&world, &base),
            least,
        });
    }
    out
}

/// Distance and angle between two poses.
pub(crate) fn pose_error(a: &Pose, b: &Pose) -> (Real, Real) {
    let d = a.inverse() * b;
    (d.translation.vector.norm(), d.rotation.angle())
}

/// Re-checks a task, independently of the planners: its stages against the problem; every
/// segment starting where the one before ended, belonging to the stages in order; each
/// caging plan with [`validate`] in the world of its moment, starting where the object is
/// and reaching its stage's target, equal to its caging segment; every other segment
/// keeping the object still, every waypoint within the joint limits and collision-free and
/// every edge collision-free at `opts.edge_resolution` (contacts shallower than
/// [`super::GRAZE`] between waypoints are grazes) against the items where they are
/// (the held one moving with the hand, checked against everything); an item picked up at
/// its grip and put at its `carry` target; the first configuration `q_start` and the last
/// `q_end` when given.
pub fn validate_task(
    problem: &Problem,
    grasps: &GraspSet,
    task: &TaskPlan,
    q_start: Option<&[Real]>,
    q_end: Option<&[Real]>,
    opts: &ValidationOptions,
) -> Report {
    let mut failures = Vec::new();
    let mut fail = |step: usize, kind: FailureKind, detail: String| {
        failures.push(Failure { step, kind, detail })
    };
    if let Err(e) = check_stages(problem, &task.stages) {
        fail(0, FailureKind::Shape, format!("the stages: {e}"));
    }
    let base = task.base;
    let tree = &problem.robot.tree;
    let mut track = ItemTrack::new(problem, base);
    let mut rho_now = problem.start.clone();
    let mut caging_index = 0usize;
    let mut stage_now = 0usize;
    let mut index = 0usize;
    let mut prev_end: Option<(Vec<Real>, Vec<Real>)> = None;
    let mut hand_now: Option<Real> = None;
    // The item the hand last let go of (a `release` stage's segments name it).
    let mut released: Option<usize> = None;
    for (k, seg) in task.segments.iter().enumerate() {
        let what = format!("segment {k} ({:?}, stage {})", seg.kind, seg.stage);
        if seg.q.is_empty()
            || seg.q.len() != seg.rho.len()
            || seg.q.len() != seg.grasp.len()
            || seg.q.len() != seg.hand.len()
        {
            fail(
                index,
                FailureKind::Shape,
                format!("{what}: empty or ragged"),
            );
            continue;
        }
        if seg.stage < stage_now || seg.stage >= task.stages.len().max(1) {
            fail(
                index,
                FailureKind::Shape,
                format!("{what}: stages out of order"),
            );
        }
        stage_now = seg.stage;
        let stage = task.stages.get(seg.stage).map(|s| &s.kind);
        if let Some((q, rho)) = &prev_end
            && (seg.q[0] != *q || seg.rho[0] != *rho)
        {
            fail(
                index,
                FailureKind::JointJump,
                format!("{what} does not start where the segment before ended"),
            );
        }
        if let Some(h) = hand_now
            && seg.hand[0] != h
        {
            fail(
                index,
                FailureKind::JointJump,
                format!(
                    "{what} starts with the hand at opening {:.3} where the segment before left it at {h:.3}",
                    seg.hand[0]
                ),
            );
        }
        check_hand_values(problem, seg, index, &what, &mut fail);
        if seg.rho[0] != rho_now {
            fail(
                index,
                FailureKind::Shape,
                format!(
                    "{what} starts with the object at {}, where it is {}",
                    fmt_rho(&seg.rho[0]),
                    fmt_rho(&rho_now)
                ),
            );
        }
        // Which item the hand holds, and which it reaches or leaves.
        if let Some(i) = seg.item {
            let expected = match stage {
                Some(StageKind::Carry { item, .. }) => {
                    problem.items.iter().position(|it| &it.name == item)
                }
                Some(StageKind::Release) => track.held.or(released),
                Some(StageKind::Move { .. }) => track.held,
                _ => None,
            };
            if expected != Some(i) {
                fail(
                    index,
                    FailureKind::Shape,
                    format!("{what}: item {i} does not belong to this stage"),
                );
            }
        }
        if seg.held().is_none()
            && let Some(i) = track.held
        {
            released = Some(i);
        }
        if let Err(why) = track.hold(seg.held(), &seg.q[0]) {
            fail(index, FailureKind::Shape, format!("{what}: {why}"));
        }
        let world = match track.world() {
            Ok(w) => w,
            Err(why) => {
                fail(index, FailureKind::Shape, format!("{what}: {why}"));
                break;
            }
        };
        if seg.kind == SegmentKind::Caging {
            let Some(plan) = task.caging.get(caging_index) else {
                fail(
                    index,
                    FailureKind::Shape,
                    format!("{what} has no caging plan"),
                );
                break;
            };
            caging_index += 1;
            let same = seg.q.len() == plan.steps.len()
                && seg.q.iter().zip(&plan.steps).all(|(q, s)| *q == s.q)
                && seg.rho.iter().zip(&plan.steps).all(|(r, s)| *r == s.rho);
            if !same {
                fail(
                    index,
                    FailureKind::Shape,
                    format!("{what} is not its caging plan"),
                );
            }
            let target = stage.and_then(|s| s.caging_target());
            match target {
                None => fail(
                    index,
                    FailureKind::Shape,
                    format!("{what}: a caging segment in a stage that does not cage"),
                ),
                Some(to) => match world.with_task(rho_now.clone(), to.to_vec()) {
                    Err(e) => fail(index, FailureKind::Shape, format!("{what}: {e}")),
                    Ok(p) => {
                        for mut f in validate(&p, grasps, plan, opts).failures {
                            f.step += index;
                            f.detail = format!("{what}: {}", f.detail);
                            failures_push(&mut fail, f);
                        }
                        rho_now = to.to_vec();
                    }
                },
            }
        } else if seg.kind.moves_hand() {
            check_hand_segment(world, &base, seg, index, &what, &mut fail);
        } else {
            match world.at_opening(seg.hand[0].clamp(0.0, 1.0)) {
                Ok(shaped) => {
                    check_free_segment(&shaped, &base, seg, opts, index, &what, &mut fail)
                }
                Err(e) => fail(index, FailureKind::Shape, format!("{what}: {e}")),
            }
        }
        // A carry ends with the item at its target.
        if seg.kind == SegmentKind::Place
            && let (Some(StageKind::Carry { to, .. }), Some(i)) = (stage, seg.item)
            && task
                .segments
                .get(k + 1)
                .is_none_or(|n| n.stage != seg.stage)
        {
            let tip = track.tip(seg.q.last().expect("nonempty"));
            let at = problem.items[i].pose_in_hand(&tip);
            let (dp, da) = pose_error(&at, to);
            if dp > GRIP_TOLERANCE.0 || da > GRIP_TOLERANCE.1 {
                fail(
                    index + seg.q.len() - 1,
                    FailureKind::GoalMismatch,
                    format!(
                        "{what}: `{}` ends {dp:.5} m / {da:.5} rad from its target",
                        problem.items[i].name
                    ),
                );
            }
        }
        index += seg.q.len();
        hand_now = seg.hand.last().copied();
        prev_end = Some((
            seg.q.last().expect("nonempty").clone(),
            seg.rho.last().expect("nonempty").clone(),
        ));
    }
    if task.status.is_solved() {
        let stages_seen: std::collections::BTreeSet<usize> =
            task.segments.iter().map(|s| s.stage).collect();
        if stages_seen.len() != task.stages.len() {
            fail(
                index,
                FailureKind::Shape,
                format!(
                    "segments cover {} of the {} stages",
                    stages_seen.len(),
                    task.stages.len()
                ),
            );
        }
        if caging_index != task.caging.len() {
            fail(
                index,
                FailureKind::Shape,
                format!(
                    "{} caging plans for {} caging segments",
                    task.caging.len(),
                    caging_index
                ),
            );
        }
    }
    let _ = tree;
    let first = task.segments.first().and_then(|s| s.q.first());
    let last = task.segments.last().and_then(|s| s.q.last());
    if let Some(q) = q_start
        && first.is_some_and(|f| f.as_slice() != q)
    {
        fail(
            0,
            FailureKind::StartMismatch,
            "the task does not start at the start configuration".into(),
        );
    }
    if let Some(q) = q_end
        && last.is_some_and(|l| l.as_slice() != q)
    {
        fail(
            index,
            FailureKind::GoalMismatch,
            "the task does not end at the end configuration".into(),
        );
    }
    Report { failures }
}

fn failures_push(fail: &mut impl FnMut(usize, FailureKind, String), f: Failure) {
    fail(f.step, f.kind, f.detail);
}

/// The hand's openings along a segment against its kind: each within [0, 1]; at the
/// preshape (0) while caging and while an item is in the hand; open (above 0) on the
/// straight lines onto and off a grasp or an item when the hand can open; constant but on
/// `open_hand` (never closing) and `close_hand` (never opening).
fn check_hand_values(
    problem: &Problem,
    seg: &super::Segment,
    index: usize,
    what: &str,
    fail: &mut impl FnMut(usize, FailureKind, String),
) {
    for (i, h) in seg.hand.iter().enumerate() {
        if !(0.0..=1.0).contains(h) {
            fail(
                index + i,
                FailureKind::Shape,
                format!("{what}, waypoint {i}: hand opening {h} outside [0, 1]"),
            );
            return;
        }
    }
    let closed = seg.kind == SegmentKind::Caging || seg.held().is_some();
    let line = matches!(
        seg.kind,
        SegmentKind::Approach | SegmentKind::Retreat | SegmentKind::Pick | SegmentKind::Release
    );
    for (i, w) in seg.hand.windows(2).enumerate() {
        let bad = match seg.kind {
            SegmentKind::OpenHand => w[1] < w[0],
            SegmentKind::CloseHand => w[1] > w[0],
            _ => w[1] != w[0],
        };
        if bad {
            fail(
                index + i + 1,
                FailureKind::Shape,
                format!(
                    "{what}, waypoint {}: the hand moves from opening {:.3} to {:.3}",
                    i + 1,
                    w[0],
                    w[1]
                ),
            );
            return;
        }
    }
    if closed && let Some(i) = seg.hand.iter().position(|h| *h != 0.0) {
        fail(
            index + i,
            FailureKind::Shape,
            format!(
                "{what}, waypoint {i}: the hand is at opening {:.3}; it holds its preshape (0) while it cages or carries",
                seg.hand[i]
            ),
        );
    }
    if line
        && problem.hand.opens()
        && let Some(i) = seg.hand.iter().position(|h| *h == 0.0)
    {
        fail(
            index + i,
            FailureKind::Shape,
            format!(
                "{what}, waypoint {i}: the hand is at its caging preshape on a straight line onto or off a grasp; it opens first"
            ),
        );
    }
}

/// An `open_hand` or `close_hand` segment: the arm and the object still, and every shape
/// of the hand between successive waypoints (at [`crate::hand::SWEEP_STEP`]) clear of
/// the object and the obstacles.
fn check_hand_segment(
    world: &Problem,
    base: &Pose,
    seg: &super::Segment,
    index: usize,
    what: &str,
    fail: &mut impl FnMut(usize, FailureKind, String),
) {
    if seg.q.iter().any(|q| *q != seg.q[0]) || seg.rho.iter().any(|r| *r != seg.rho[0]) {
        fail(
            index,
            FailureKind::Shape,
            format!("{what}: the arm or the object moves while the hand opens or closes"),
        );
        return;
    }
    if !world.robot.tree.within_limits(&seg.q[0]) {
        fail(
            index,
            FailureKind::JointLimits,
            format!("{what}, waypoint 0"),
        );
    }
    let mut cd = world.world.data();
    let mut openings = vec![seg.hand[0]];
    for w in seg.hand.windows(2) {
        openings.extend(world.hand.sweep(w[0], w[1]).into_iter().skip(1));
    }
    for s in openings {
        if let Some(why) =
            super::hand_motion::hand_shape_contact(world, base, &seg.q[0], &seg.rho[0], s, &mut cd)
        {
            let i = seg
                .hand
                .iter()
                .position(|h| (*h - s).abs() < 1e-12)
                .unwrap_or(0);
            fail(index + i, FailureKind::Collision, format!("{what}: {why}"));
            return;
        }
    }
}

/// A segment off the handle in `world` (the hand at the segment's opening): the object
/// still, every waypoint in the limits and collision-free, every edge collision-free at
/// the resolution, every contact counted.
fn check_free_segment(
    world: &Problem,
    base: &Pose,
    seg: &super::Segment,
    opts: &ValidationOptions,
    index: usize,
    what: &str,
    fail: &mut impl FnMut(usize, FailureKind, String),
) {
    let tree = &world.robot.tree;
    let mut check = seg.checks(world, base);
    for (i, (q, rho)) in seg.q.iter().zip(&seg.rho).enumerate() {
        if !tree.within_limits(q) {
            fail(
                index + i,
                FailureKind::JointLimits,
                format!("{what}, waypoint {i}"),
            );
        }
        if let Some(why) = check.failure(base, q, rho, false) {
            fail(
                index + i,
                FailureKind::Collision,
                format!("{what}, waypoint {i}: {why}"),
            );
        }
        if i == 0 {
            continue;
        }
        let a = &seg.q[i - 1];
        if seg.rho[i - 1] != *rho {
            fail(
                index + i,
                FailureKind::Shape,
                format!("{what}: the object moves"),
            );
        }
        let span = a
            .iter()
            .zip(q)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, Real::max);
        let n = (span / opts.edge_resolution).ceil() as usize;
        let mut p = vec![0.0; a.len()];
        for m in 1..n {
            let t = m as Real / n as Real;
            for (v, (x, y)) in p.iter_mut().zip(a.iter().zip(q)) {
                *v = x + t * (y - x);
            }
            // Between waypoints, a contact (or a shortfall of the gap) shallower than GRAZE
            // is one the planner's own (differently placed) edge checks could not see.
            if let Some(pair) = check.failure(base, &p, rho, true) {
                fail(
                    index + i,
                    FailureKind::EdgeCollision,
                    format!(
                        "{what}, between waypoints {} and {i} at rho = {}: {pair}",
                        i - 1,
                        fmt_rho(rho),
                    ),
                );
                break;
            }
        }
    }
}

/// Where everything is at one moment of a task.
#[derive(Debug, Clone, PartialEq)]
pub struct TaskFrame {
    /// The stage that just ended.
    pub stage: usize,
    pub q: Vec<Real>,
    pub rho: Vec<Real>,
    /// Every item's state (see [`Problem::with_items`]).
    pub items: Vec<ItemState>,
}

impl TaskPlan {
    /// The state at the end of every stage, in order (the task's pictures, one frame per
    /// stage), the items followed from the arm's configurations as the validator does.
    pub fn stage_frames(&self, problem: &Problem) -> Vec<TaskFrame> {
        let mut track = ItemTrack::new(problem, self.base);
        let mut out: Vec<TaskFrame> = Vec::new();
        for (k, seg) in self.segments.iter().enumerate() {
            let (Some(q0), Some(q), Some(rho)) = (seg.q.first(), seg.q.last(), seg.rho.last())
            else {
                continue;
            };
            let _ = track.hold(seg.held(), q0);
            let last_of_stage = self
                .segments
                .get(k + 1)
                .is_none_or(|n| n.stage != seg.stage);
            if last_of_stage {
                out.push(TaskFrame {
                    stage: seg.stage,
                    q: q.clone(),
                    rho: rho.clone(),
                    items: track.states.clone(),
                });
            }
        }
        out
    }
}
