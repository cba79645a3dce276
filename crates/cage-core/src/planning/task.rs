//! The whole task from where the robot stands: free motion from its configuration to a
//! pre-grasp pose, the straight approach onto the first caging grasp, the caging plan
//! (smoothed), the straight retreat off the last grasp, free motion to where it should end.
//!
//! Entry points: [`plan_task`] with a [`TaskRequest`] ([`End`], [`TaskSettings`]) →
//! [`TaskPlan`] (segments of [`SegmentKind`], each a path of (q, rho, grasp)); [`validate_task`]
//! (an independent re-check of every segment and of their joints); [`TaskPlan::to_json`].
//! Without a start configuration and with [`End::Stay`], the task is the caging plan alone.

use serde::{Deserialize, Serialize};

use super::motion::{MotionSettings, plan_motion};
use super::search::{Search, dist, fmt_rho};
use super::validate::{Failure, FailureKind, Report, ValidationOptions, validate};
use super::{Plan, PlanRequest, PlanStatus, Termination, plan, smooth};
use crate::collision::Contacts;
use crate::error::{Result, check_range};
use crate::grasp::GraspSet;
use crate::math::{Pose, Real, pose_from_xyz_rpy};
use crate::problem::Problem;
use crate::rng::{Stream, stream};

/// Where the robot ends the task.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum End {
    /// Holding the last caging grasp (no retreat).
    #[default]
    Stay,
    /// Back off the handle and move to the home configuration.
    Home,
    /// Back off the handle and move to this configuration.
    At(Vec<Real>),
}

/// Settings of the whole task. Defaults in brackets.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TaskSettings {
    /// [0.08] Pre-grasp distance (m): the first grasp backed off along the hand's approach
    /// axis (tip z); the retreat backs off the last grasp as far.
    pub approach: Real,
    /// [0.005] Spacing of the straight approach and retreat (m of tip travel per IK solve).
    pub approach_step: Real,
    /// [0.2] Largest ‖Δq‖ between successive approach or retreat configurations (rad): a
    /// larger jump means the arm would change branch, and the straight line fails.
    pub approach_joint_step: Real,
    /// [true] Smooth the caging plan (fewer grasp switches, see [`smooth`]).
    pub smooth: bool,
    /// The free motions.
    pub motion: MotionSettings,
}

impl Default for TaskSettings {
    fn default() -> Self {
        TaskSettings {
            approach: 0.08,
            approach_step: 0.005,
            approach_joint_step: 0.2,
            smooth: true,
            motion: MotionSettings::default(),
        }
    }
}

impl TaskSettings {
    /// Refuses out-of-range values, naming the allowed range.
    pub fn validate(&self) -> Result<()> {
        let f = "<task settings>";
        check_range(f, "approach", self.approach, 0.0, 1.0)?;
        check_range(f, "approach_step", self.approach_step, 1e-4, 0.1)?;
        check_range(
            f,
            "approach_joint_step",
            self.approach_joint_step,
            1e-3,
            3.2,
        )?;
        self.motion.validate()
    }
}

/// A whole task: the caging plan's request, where the arm is and where it should end.
#[derive(Debug, Clone)]
pub struct TaskRequest {
    pub plan: PlanRequest,
    /// The robot's configuration now (`None`: start at the caging plan's first
    /// configuration, as a caging plan alone does).
    pub q_start: Option<Vec<Real>>,
    pub end: End,
    pub settings: TaskSettings,
}

/// What a segment of a task does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SegmentKind {
    /// Free motion (the object still).
    Free,
    /// The straight line from the pre-grasp pose onto the first caging grasp.
    Approach,
    /// The caging plan: the object moves with the hand.
    Caging,
    /// The straight line off the last caging grasp.
    Retreat,
}

/// A segment: waypoints (q, rho, grasp); straight edges between them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Segment {
    pub kind: SegmentKind,
    pub q: Vec<Vec<Real>>,
    pub rho: Vec<Vec<Real>>,
    /// The caging grasp per waypoint (caging segments only).
    pub grasp: Vec<Option<usize>>,
}

impl Segment {
    fn free(kind: SegmentKind, q: Vec<Vec<Real>>, rho: &[Real]) -> Segment {
        let n = q.len();
        Segment {
            kind,
            rho: vec![rho.to_vec(); n],
            grasp: vec![None; n],
            q,
        }
    }
}

/// A planned task: the status, the caging plan it holds (smoothed when asked), and the
/// segments in order (the caging plan's steps are the caging segment).
#[derive(Debug, Clone, PartialEq)]
pub struct TaskPlan {
    pub status: PlanStatus,
    pub caging: Plan,
    /// Grasp switches and path length of the caging plan before and after smoothing.
    pub smoothing: Option<super::SmoothReport>,
    pub segments: Vec<Segment>,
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

/// Directions (in the tip frame) the hand backs off a grasp along, in the order tried: out
/// along the approach axis first, then the 25 other directions of the cube's faces, edges
/// and corners, the ones leaning out of the palm first (a hand whose fingers wrap the
/// handle may slide off its end, or lift off it; an arm near a joint limit may need to).
fn back_off_directions() -> Vec<[Real; 3]> {
    let mut dirs: Vec<[Real; 3]> = Vec::new();
    for x in [-1.0, 0.0, 1.0] {
        for y in [-1.0, 0.0, 1.0] {
            for z in [-1.0, 0.0, 1.0] {
                let n: Real = ((x * x + y * y + z * z) as Real).sqrt();
                if n > 0.0 {
                    dirs.push([x / n, y / n, z / n]);
                }
            }
        }
    }
    // Most negative z (out of the palm) first; ties in a fixed order.
    dirs.sort_by(|a, b| a[2].partial_cmp(&b[2]).unwrap_or(std::cmp::Ordering::Equal));
    dirs
}

/// The straight back-off from a grasp: the first of [`back_off_directions`] along which
/// [`straight_line`] works, or the reason the approach axis failed.
fn back_off(
    s: &mut Search<'_>,
    q_grasp: &[Real],
    rho: &[Real],
    tip: &Pose,
    settings: &TaskSettings,
) -> std::result::Result<Vec<Vec<Real>>, String> {
    let mut first_reason = None;
    s.allow = Contacts::HandOnHandle;
    for dir in back_off_directions() {
        match straight_line(s, q_grasp, rho, tip, dir, settings) {
            Ok(line) => {
                s.allow = Contacts::All;
                return Ok(line);
            }
            Err(why) => {
                first_reason.get_or_insert(why);
            }
        }
    }
    s.allow = Contacts::All;
    Err(format!(
        "{} (along the approach axis; no other of 26 directions works either)",
        first_reason.unwrap_or_default()
    ))
}

/// The arm configurations along the straight line from the tip at `tip` (the arm at
/// `q_grasp`) moved by `settings.approach` along `dir` (tip frame), each solved near the one
/// before and checked: within the joint step, collision-free along the edge. Grasp first.
fn straight_line(
    s: &mut Search<'_>,
    q_grasp: &[Real],
    rho: &[Real],
    tip: &Pose,
    dir: [Real; 3],
    settings: &TaskSettings,
) -> std::result::Result<Vec<Vec<Real>>, String> {
    let distance = settings.approach;
    let n = (distance / settings.approach_step).ceil() as usize;
    let mut out = vec![q_grasp.to_vec()];
    let mut q = vec![0.0; s.dof];
    for k in 1..=n {
        let d = distance * k as Real / n as Real;
        let target = tip * pose_from_xyz_rpy([dir[0] * d, dir[1] * d, dir[2] * d], [0.0; 3]);
        let prev = out.last().expect("nonempty").clone();
        if !s.ik_near(&target, rho, &prev, &mut q) {
            return Err(format!(
                "no collision-free IK solution {:.3} m back from the grasp",
                d
            ));
        }
        if dist(&prev, &q) > settings.approach_joint_step {
            return Err(format!(
                "the arm would jump {:.3} rad between {:.3} and {:.3} m back from the grasp",
                dist(&prev, &q),
                d - distance / n as Real,
                d
            ));
        }
        if !s.edge_free(&prev, rho, &q, rho) {
            return Err(format!(
                "the hand collides backing off between {:.3} and {:.3} m",
                d - distance / n as Real,
                d
            ));
        }
        out.push(q.clone());
    }
    // The far end starts or ends a free motion: the hand must be clear of everything there.
    let end = out.last().expect("nonempty").clone();
    let allow = std::mem::replace(&mut s.allow, Contacts::All);
    let clear = s.config_free(&end, rho);
    s.allow = allow;
    if !clear {
        return Err(format!(
            "{distance:.3} m back from the grasp the hand still touches the object"
        ));
    }
    Ok(out)
}

/// Plans the whole task. Bad input (a start or end configuration of the wrong length or
/// outside the limits, bad settings) is an error; failing (the caging plan, a straight
/// line, a free motion) is the returned task's status, naming the segment.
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
    }
    if let End::At(q) = &req.end {
        tree.check_q(q, "end configuration")?;
    }
    let raw = plan(problem, grasps, &req.plan, term)?;
    let (caging, smoothing) = if req.settings.smooth && raw.status.is_solved() {
        let (p, r) = smooth(problem, grasps, &raw, &req.plan)?;
        (p, Some(r))
    } else {
        (raw, None)
    };
    let mut task = TaskPlan {
        status: caging.status.clone(),
        segments: Vec::new(),
        smoothing,
        caging,
        seconds: 0.0,
    };
    if !task.status.is_solved() {
        task.seconds = started.elapsed().as_secs_f64();
        return Ok(task);
    }
    let base = task.caging.base;
    let search_req = PlanRequest {
        base: Some(base),
        ..req.plan.clone()
    };
    let local = Termination::new(None, None);
    let mut s = Search::new(problem, grasps, &search_req, &local)?;
    let fail = |task: &mut TaskPlan, what: &str, reason: String| {
        task.status = PlanStatus::NoSolution {
            reason: format!("{what}: {reason}"),
        };
        task.segments.clear();
    };
    let eps = (
        req.plan.settings.bounds.epsilon1,
        req.plan.settings.epsilon2(req.plan.planner),
    );
    // The straight lines first (they may add a regrasp step to the caging plan), then the
    // free motions.
    let approach = match &req.q_start {
        None => None,
        Some(_) => {
            let all: Vec<usize> = (0..grasps.grasps.len()).collect();
            match release(
                &mut s,
                grasps,
                &task.caging.steps[0],
                &all,
                eps,
                &req.settings,
            ) {
                Err(why) => {
                    fail(&mut task, "approach", why);
                    task.seconds = started.elapsed().as_secs_f64();
                    return Ok(task);
                }
                Ok((regrasp, mut line)) => {
                    if let Some(step) = regrasp {
                        task.caging.steps.insert(0, step);
                    }
                    line.reverse();
                    Some(line)
                }
            }
        }
    };
    let q_end = match &req.end {
        End::Stay => None,
        End::Home => Some(problem.home.clone()),
        End::At(q) => Some(q.clone()),
    };
    let retreat = match &q_end {
        None => None,
        Some(_) => {
            let last = task
                .caging
                .steps
                .last()
                .expect("a solved plan has steps")
                .clone();
            match release(&mut s, grasps, &last, &grasps.contact, eps, &req.settings) {
                Err(why) => {
                    fail(&mut task, "retreat", why);
                    task.seconds = started.elapsed().as_secs_f64();
                    return Ok(task);
                }
                Ok((regrasp, line)) => {
                    if let Some(step) = regrasp {
                        task.caging.steps.push(step);
                    }
                    Some(line)
                }
            }
        }
    };
    let steps = &task.caging.steps;
    let caging_segment = Segment {
        kind: SegmentKind::Caging,
        q: steps.iter().map(|s| s.q.clone()).collect(),
        rho: steps.iter().map(|s| s.rho.clone()).collect(),
        grasp: steps.iter().map(|s| Some(s.grasp)).collect(),
    };
    let (rho_start, rho_goal) = (steps[0].rho.clone(), steps[steps.len() - 1].rho.clone());
    let motion = |from: &[Real], to: &[Real], rho: &[Real], segment: usize| {
        plan_motion(
            problem,
            &base,
            rho,
            from,
            to,
            &req.settings.motion,
            &mut stream(req.plan.seed, Stream::Motion { segment }),
            term,
        )
    };
    let mut segments = Vec::new();
    if let (Some(q0), Some(line)) = (&req.q_start, approach) {
        match motion(q0, &line[0], &rho_start, 0)? {
            Err(f) => {
                fail(&mut task, "free motion to the pre-grasp pose", f.reason);
                task.seconds = started.elapsed().as_secs_f64();
                return Ok(task);
            }
            Ok(m) => {
                segments.push(Segment::free(SegmentKind::Free, m.path, &rho_start));
                segments.push(Segment::free(SegmentKind::Approach, line, &rho_start));
            }
        }
    }
    segments.push(caging_segment);
    if let (Some(q_end), Some(line)) = (q_end, retreat) {
        match motion(line.last().expect("nonempty"), &q_end, &rho_goal, 1)? {
            Err(f) => {
                fail(&mut task, "free motion to the end configuration", f.reason);
                task.seconds = started.elapsed().as_secs_f64();
                return Ok(task);
            }
            Ok(m) => {
                segments.push(Segment::free(SegmentKind::Retreat, line, &rho_goal));
                segments.push(Segment::free(SegmentKind::Free, m.path, &rho_goal));
            }
        }
    }
    task.segments = segments;
    task.seconds = started.elapsed().as_secs_f64();
    Ok(task)
}

/// The straight back-off from a caging step (grasp first): from the step itself, or, when
/// no direction works there (an arm at a joint limit), from another grasp of `pool` at the
/// same object configuration that the arm reaches within the bounds — a regrasp step, which
/// the caller adds to the caging plan.
fn release(
    s: &mut Search<'_>,
    grasps: &GraspSet,
    step: &super::Step,
    pool: &[usize],
    (eps1, eps2): (Real, Real),
    settings: &TaskSettings,
) -> std::result::Result<(Option<super::Step>, Vec<Vec<Real>>), String> {
    let task = s.task(&step.rho);
    let hand = task * grasps.grasps[step.grasp];
    let why = match back_off(s, &step.q, &step.rho, &hand, settings) {
        Ok(line) => return Ok((None, line)),
        Err(why) => why,
    };
    let mut others: Vec<(Real, usize)> = pool
        .iter()
        .filter(|&&g| g != step.grasp)
        .map(|&g| (s.hand_distance(&hand, &(task * grasps.grasps[g])), g))
        .filter(|(d, _)| *d < eps1)
        .collect();
    others.sort_by(|a, b| a.0.partial_cmp(&b.0).unwrap_or(std::cmp::Ordering::Equal));
    let mut q = vec![0.0; s.dof];
    for (_, g) in others {
        let target = task * grasps.grasps[g];
        if !s.ik_near(&target, &step.rho, &step.q, &mut q)
            || dist(&q, &step.q) >= eps2
            || !s.edge_free(&step.q, &step.rho, &q, &step.rho)
        {
            continue;
        }
        if let Ok(line) = back_off(s, &q, &step.rho, &target, settings) {
            let regrasp = super::Step {
                rho: step.rho.clone(),
                q: q.clone(),
                grasp: g,
            };
            return Ok((Some(regrasp), line));
        }
    }
    Err(format!("{why}; no nearby grasp frees the hand either"))
}

/// Re-checks a task, independently of the planners: the caging plan with [`validate`]; the
/// caging segment equal to its steps; every segment starting where the one before ended;
/// every waypoint within the joint limits and collision-free; every edge of the free,
/// approach and retreat segments collision-free at `opts.edge_resolution`; the first
/// configuration `q_start` when given, and the last the end configuration when given.
pub fn validate_task(
    problem: &Problem,
    grasps: &GraspSet,
    task: &TaskPlan,
    q_start: Option<&[Real]>,
    q_end: Option<&[Real]>,
    opts: &ValidationOptions,
) -> Report {
    let mut failures = validate(problem, grasps, &task.caging, opts).failures;
    let mut fail = |step: usize, kind: FailureKind, detail: String| {
        failures.push(Failure { step, kind, detail })
    };
    let base = task.caging.base;
    let mut cd = problem.world.data();
    let tree = &problem.robot.tree;
    let handle = tree_name(&problem.object.tree, problem.object.handle);
    let hand: Vec<String> = problem
        .robot
        .hand
        .iter()
        .map(|&l| tree_name(tree, l))
        .collect();
    let mut index = 0usize;
    let mut prev_end: Option<(&[Real], &[Real])> = None;
    for (k, seg) in task.segments.iter().enumerate() {
        let what = format!("segment {k} ({:?})", seg.kind);
        if seg.q.is_empty() || seg.q.len() != seg.rho.len() || seg.q.len() != seg.grasp.len() {
            fail(
                index,
                FailureKind::Shape,
                format!("{what}: empty or ragged"),
            );
            continue;
        }
        if let Some((q, rho)) = prev_end
            && (seg.q[0] != q || seg.rho[0] != rho)
        {
            fail(
                index,
                FailureKind::JointJump,
                format!("{what} does not start where the segment before ended"),
            );
        }
        if seg.kind == SegmentKind::Caging {
            let same = seg.q.len() == task.caging.steps.len()
                && seg.q.iter().zip(&task.caging.steps).all(|(q, s)| *q == s.q)
                && seg
                    .rho
                    .iter()
                    .zip(&task.caging.steps)
                    .all(|(r, s)| *r == s.rho);
            if !same {
                fail(
                    index,
                    FailureKind::Shape,
                    format!("{what} is not the caging plan"),
                );
            }
        }
        // The fingers open and close around the handle on the straight lines.
        let allow = match seg.kind {
            SegmentKind::Approach | SegmentKind::Retreat => Contacts::HandOnHandle,
            _ => Contacts::All,
        };
        for (i, (q, rho)) in seg.q.iter().zip(&seg.rho).enumerate() {
            if !tree.within_limits(q) {
                fail(
                    index + i,
                    FailureKind::JointLimits,
                    format!("{what}, waypoint {i}"),
                );
            }
            if seg.kind != SegmentKind::Caging
                && problem
                    .world
                    .in_collision_with(&base, q, rho, &mut cd, allow)
            {
                let r = problem.world.report(&base, q, rho, &mut cd);
                let pair = r
                    .contacts
                    .iter()
                    .find(|c| {
                        !(allow == Contacts::HandOnHandle && c.b == handle && hand.contains(&c.a))
                    })
                    .map(|c| format!("`{}` touches `{}`", c.a, c.b))
                    .unwrap_or_default();
                fail(
                    index + i,
                    FailureKind::Collision,
                    format!("{what}, waypoint {i}: {pair}"),
                );
            }
            if seg.kind != SegmentKind::Caging && i > 0 {
                let (a, b) = (&seg.q[i - 1], q);
                if seg.rho[i - 1] != *rho {
                    fail(
                        index + i,
                        FailureKind::Shape,
                        format!("{what}: the object moves"),
                    );
                }
                let span = a
                    .iter()
                    .zip(b)
                    .map(|(x, y)| (x - y).abs())
                    .fold(0.0, Real::max);
                let n = (span / opts.edge_resolution).ceil() as usize;
                let mut p = vec![0.0; a.len()];
                for m in 1..n {
                    let t = m as Real / n as Real;
                    for (v, (x, y)) in p.iter_mut().zip(a.iter().zip(b)) {
                        *v = x + t * (y - x);
                    }
                    if problem
                        .world
                        .in_collision_with(&base, &p, rho, &mut cd, allow)
                    {
                        fail(
                            index + i,
                            FailureKind::EdgeCollision,
                            format!(
                                "{what}, between waypoints {} and {i} at rho = {}",
                                i - 1,
                                fmt_rho(rho)
                            ),
                        );
                        break;
                    }
                }
            }
        }
        index += seg.q.len();
        prev_end = Some((
            seg.q.last().expect("nonempty"),
            seg.rho.last().expect("nonempty"),
        ));
    }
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

fn tree_name(tree: &crate::model::KinematicTree, l: usize) -> String {
    tree.links[l].name.clone()
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct TaskFile {
    format: String,
    version: u32,
    cage_version: String,
    planner: String,
    seed: u64,
    result: PlanStatus,
    /// The base link's pose in the world: [x, y, z, qw, qx, qy, qz].
    base: [Real; 7],
    joint_names: Vec<String>,
    smoothing: Option<super::SmoothReport>,
    segments: Vec<Segment>,
}

impl TaskPlan {
    /// Versioned JSON: the status, the base, the joint names and every segment.
    pub fn to_json(&self) -> String {
        let t = self.caging.base.translation.vector;
        let q = crate::math::quat_wxyz(&self.caging.base);
        let f = TaskFile {
            format: "cage-task".into(),
            version: 1,
            cage_version: env!("CARGO_PKG_VERSION").into(),
            planner: self.caging.planner.clone(),
            seed: self.caging.seed,
            result: self.status.clone(),
            base: [t.x, t.y, t.z, q[0], q[1], q[2], q[3]],
            joint_names: self.caging.joint_names.clone(),
            smoothing: self.smoothing,
            segments: self.segments.clone(),
        };
        serde_json::to_string_pretty(&f).expect("serializable") + "\n"
    }

    /// CSV: `segment, kind, <object joints>, <arm joints>, grasp` per waypoint.
    pub fn to_csv(&self, object_joints: &[String]) -> String {
        let mut s = String::from("segment,kind");
        for n in object_joints.iter().chain(&self.caging.joint_names) {
            s.push(',');
            s.push_str(n);
        }
        s.push_str(",grasp\n");
        for (k, seg) in self.segments.iter().enumerate() {
            let kind = serde_json::to_value(seg.kind).expect("serializable");
            for i in 0..seg.q.len() {
                s.push_str(&format!("{k},{}", kind.as_str().unwrap_or("")));
                for v in seg.rho[i].iter().chain(&seg.q[i]) {
                    s.push(',');
                    s.push_str(&v.to_string());
                }
                match seg.grasp[i] {
                    Some(g) => s.push_str(&format!(",{g}\n")),
                    None => s.push_str(",\n"),
                }
            }
        }
        s
    }

    /// Writes the task to `path` atomically: CSV when the name ends in `.csv`, else JSON.
    pub fn save(&self, path: &std::path::Path, object_joints: &[String]) -> Result<()> {
        crate::io::write_json_or_csv(path, || self.to_json(), || self.to_csv(object_joints))
    }
}
