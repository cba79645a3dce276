//! Timed trajectories of a whole task: each segment time-optimally parameterized (TOPP-RA on
//! the clamped spline through its waypoints) from rest to rest under joint velocity and
//! acceleration limits and, while caging, an object-speed limit; sampled at a period.
//!
//! Entry points: [`time_task`] with [`TrajectorySettings`] → [`Trajectory`] (samples of t, q,
//! q̇, q̈, rho, segment, grasp); [`validate_trajectory`] (an independent re-check of every
//! sample: limits, continuity, collisions); [`Trajectory::to_json`] / [`Trajectory::to_csv`]
//! / [`Trajectory::save`].
//!
//! TOPP-RA enforces the limits at its grid points; between them a sample can exceed them a
//! little (as toppra's own trajectories do). Each segment is therefore checked at its
//! samples and, where a limit is exceeded, slowed uniformly in time until none is: the
//! trajectory always keeps every limit at every sample. Positions (the object's too, while
//! caging) stay within the joint limits as well: where the spline passes a limit between
//! waypoints (a joint that turns back at a waypoint on its limit), the segment is
//! densified, and the overshoot left is clamped.

use serde::{Deserialize, Serialize};

use super::task::{SegmentKind, TaskPlan};
use super::timing::{Limits, Spline, parameterize};
use super::validate::{Failure, FailureKind, Report};
use crate::error::{Error, Result, check_range};
use crate::math::Real;
use crate::problem::Problem;

/// Limits and sampling of timed trajectories. Defaults in brackets.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrajectorySettings {
    /// [the URDF's] Joint velocity limits (rad/s or m/s), one per planned joint; joints
    /// whose URDF gives none get `default_velocity`.
    pub velocity: Option<Vec<Real>>,
    /// [1.0] Velocity limit of joints the URDF gives none for.
    pub default_velocity: Real,
    /// [2.0] Joint acceleration limit (rad/s² or m/s²), every joint.
    pub acceleration: Real,
    /// [0.5] Object speed limit while caging (rad/s for hinges, m/s for slides).
    pub object_speed: Real,
    /// [1.0] Object acceleration limit while caging.
    pub object_acceleration: Real,
    /// [0.004] Sampling period (s).
    pub period: Real,
    /// [4] Grid intervals of the parameterization per waypoint interval (at least 100 in all).
    pub intervals_per_waypoint: usize,
    /// [0.02] Waypoints are inserted along every edge so that no joint (or object) value
    /// changes by more than this between two (rad or m): the spline through them then
    /// stays within a thin tube around the validated straight edges.
    pub densify: Real,
}

impl Default for TrajectorySettings {
    fn default() -> Self {
        TrajectorySettings {
            velocity: None,
            default_velocity: 1.0,
            acceleration: 2.0,
            object_speed: 0.5,
            object_acceleration: 1.0,
            period: 0.004,
            intervals_per_waypoint: 4,
            densify: 0.02,
        }
    }
}

impl TrajectorySettings {
    /// Refuses out-of-range values (limits of zero among them), naming the field.
    pub fn validate(&self, dof: usize) -> Result<()> {
        let f = "<trajectory settings>";
        if let Some(v) = &self.velocity {
            if v.len() != dof {
                return Err(Error::Dimension {
                    what: "trajectory velocity limits".into(),
                    expected: dof,
                    got: v.len(),
                });
            }
            for (i, &x) in v.iter().enumerate() {
                check_range(f, &format!("velocity[{i}]"), x, 1e-6, 1e3)?;
            }
        }
        check_range(f, "default_velocity", self.default_velocity, 1e-6, 1e3)?;
        check_range(f, "acceleration", self.acceleration, 1e-6, 1e4)?;
        check_range(f, "object_speed", self.object_speed, 1e-6, 1e3)?;
        check_range(
            f,
            "object_acceleration",
            self.object_acceleration,
            1e-6,
            1e4,
        )?;
        check_range(f, "period", self.period, 1e-5, 1.0)?;
        check_range(f, "densify", self.densify, 1e-4, 1.0)?;
        check_range(
            f,
            "intervals_per_waypoint",
            self.intervals_per_waypoint as Real,
            1.0,
            1000.0,
        )
    }

    /// The joint velocity limits in force.
    pub fn joint_velocity(&self, problem: &Problem) -> Vec<Real> {
        match &self.velocity {
            Some(v) => v.clone(),
            None => problem
                .robot
                .tree
                .active
                .iter()
                .map(|j| j.velocity.unwrap_or(self.default_velocity))
                .collect(),
        }
    }
}

/// One sample of a trajectory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrajectorySample {
    pub t: Real,
    pub q: Vec<Real>,
    pub qd: Vec<Real>,
    pub qdd: Vec<Real>,
    pub rho: Vec<Real>,
    /// Index of the task segment.
    pub segment: usize,
    /// Index of the stage (into [`Trajectory::stages`]).
    pub stage: usize,
    pub kind: SegmentKind,
    /// The segment's item (see [`super::Segment::item`]), an index into [`Trajectory::items`].
    pub item: Option<usize>,
    /// The caging grasp (caging segments).
    pub grasp: Option<usize>,
    /// The hand's opening (0: the caging preshape, 1: open; see [`crate::hand::Hand`]).
    pub hand: Real,
}

impl TrajectorySample {
    /// The item in the hand at this sample.
    pub fn held(&self) -> Option<usize> {
        match self.kind {
            SegmentKind::Lift | SegmentKind::Place | SegmentKind::Free => self.item,
            _ => None,
        }
    }
}

/// What a controller that drives the hand by action is told: from `t` on, the hand takes
/// `shape` (`q`: the hand joints' values, in [`Trajectory::hand_joint_names`] order).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GripperCommand {
    pub t: Real,
    pub shape: HandShape,
    pub q: Vec<Real>,
}

/// A hand shape a gripper command names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HandShape {
    /// The open hand (or the partly open hand of a tight approach).
    Open,
    /// The caging preshape.
    Preshape,
}

/// A timed trajectory: samples at the period within each segment, every segment from rest
/// to rest; time strictly increases (a segment's first sample, where the one before ended
/// at rest, belongs to the segment before).
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// The scene (problem) it was timed for, by name; empty in a file that does not say.
    pub scene: String,
    /// [`Problem::fingerprint`] of what it was timed for (empty in a file that does not say).
    pub fingerprint: String,
    pub samples: Vec<TrajectorySample>,
    pub joint_names: Vec<String>,
    /// The hand joints (see [`crate::hand::Hand::joints`]).
    pub hand_joint_names: Vec<String>,
    /// The hand joints' values at each sample.
    pub hand_q: Vec<Vec<Real>>,
    pub object_joints: Vec<String>,
    /// Stage names, in order.
    pub stages: Vec<String>,
    /// Item names (the problem's items).
    pub items: Vec<String>,
    /// Per segment: (start time, duration, time scaling applied to keep the limits).
    pub segments: Vec<(Real, Real, Real)>,
    pub velocity: Vec<Real>,
    pub acceleration: Real,
    pub period: Real,
}

impl Trajectory {
    pub fn duration(&self) -> Real {
        self.samples.last().map_or(0.0, |s| s.t)
    }

    /// The hand's commands for a controller that drives it by action: its shape at the
    /// start, then one where each `open_hand` or `close_hand` motion begins (at the
    /// sample before its first, where the arm rests), naming the shape it goes to.
    pub fn gripper(&self) -> Vec<GripperCommand> {
        let n = self.samples.len();
        let command = |t: Real, at: usize| {
            let h = self.samples[at].hand;
            GripperCommand {
                t,
                shape: if h == 0.0 {
                    HandShape::Preshape
                } else {
                    HandShape::Open
                },
                q: self.hand_q.get(at).cloned().unwrap_or_default(),
            }
        };
        let mut out = Vec::new();
        let mut i = 0;
        while i < n {
            let segment = self.samples[i].segment;
            let mut j = i;
            while j + 1 < n && self.samples[j + 1].segment == segment {
                j += 1;
            }
            if i == 0 {
                out.push(command(self.samples[0].t, 0));
            }
            if self.samples[i].kind.moves_hand() {
                let t = if i == 0 {
                    self.samples[0].t
                } else {
                    self.samples[i - 1].t
                };
                out.push(command(t, j));
            }
            i = j + 1;
        }
        out
    }
}

/// Times every segment of a solved task (see the module doc).
pub fn time_task(
    problem: &Problem,
    task: &TaskPlan,
    settings: &TrajectorySettings,
) -> Result<Trajectory> {
    let dof = problem.robot.dof();
    settings.validate(dof)?;
    if !task.status.is_solved() {
        return Err(Error::Invalid {
            what: "trajectory".into(),
            message: format!("the task is not solved: {}", task.status.reason()),
        });
    }
    let velocity = settings.joint_velocity(problem);
    let mut samples: Vec<TrajectorySample> = Vec::new();
    let mut segments = Vec::new();
    let mut t0 = 0.0;
    let mut track = super::task_check::ItemTrack::new(problem, task.base);
    'segments: for (k, seg) in task.segments.iter().enumerate() {
        // Where the items are along this segment, and the contacts it may make.
        let _ = track.hold(seg.held(), &seg.q[0]);
        let world = track
            .world()
            .map_err(|message| Error::Invalid {
                what: "trajectory".into(),
                message,
            })?
            .clone();
        if seg.kind.moves_hand() {
            let timed = time_hand(problem, seg, k, t0, settings.period);
            if let Some(last) = timed.last() {
                let duration = last.t - t0;
                push_samples(&mut samples, timed);
                segments.push((t0, duration, 1.0));
                t0 += duration;
            }
            continue 'segments;
        }
        let world = world
            .at_opening(seg.hand[0].clamp(0.0, 1.0))
            .map_err(|e| Error::Invalid {
                what: "trajectory".into(),
                message: e.to_string(),
            })?;
        let mut check = seg.checks(&world, &task.base);
        // The spline through the densified waypoints can cut a corner of the validated
        // polyline, or pass a joint limit that a waypoint sits on: where a sample collides
        // or was put back into the limits, densify further (at most 4 halvings).
        let mut densify = settings.densify;
        let mut attempt = 0;
        let (seg_samples, duration, scale) = loop {
            let caging = seg.kind == SegmentKind::Caging;
            let kdim = if caging { seg.rho[0].len() } else { 0 };
            // Waypoints within a quarter of the densification step of the one kept
            // before them are left out (the last is kept): a spline with a short interval
            // beside long ones (a free motion's last small step onto its goal) has a
            // spike in its derivative that stalls the parameterization. A grasp switch at
            // such a point takes effect at the next point kept; the samples are checked
            // for collisions below as ever.
            let merge = densify / 4.0;
            let mut points: Vec<Vec<Real>> = Vec::with_capacity(seg.q.len());
            let mut grasps: Vec<Option<usize>> = Vec::with_capacity(seg.q.len());
            let last = seg.q.len() - 1;
            for (i, (q, r)) in seg.q.iter().zip(&seg.rho).enumerate() {
                let mut p = q.clone();
                if caging {
                    p.extend_from_slice(r);
                }
                let near = points.last().is_some_and(|a: &Vec<Real>| {
                    a.iter().zip(&p).all(|(x, y)| (x - y).abs() < merge)
                });
                if near && i < last {
                    continue;
                }
                if near && points.len() > 1 {
                    points.pop();
                    grasps.pop();
                }
                points.push(p);
                grasps.push(seg.grasp[i]);
            }
            // Dense waypoints along the straight edges, each keeping its edge's grasp.
            let mut dense: Vec<Vec<Real>> = vec![points[0].clone()];
            let mut dense_grasp: Vec<Option<usize>> = vec![grasps[0]];
            for (w, g) in points.windows(2).zip(grasps.iter().skip(1)) {
                let span = w[0]
                    .iter()
                    .zip(&w[1])
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, Real::max);
                let m = (span / densify).ceil().max(1.0) as usize;
                for i in 1..=m {
                    let t = i as Real / m as Real;
                    dense.push(
                        w[0].iter()
                            .zip(&w[1])
                            .map(|(a, b)| a + t * (b - a))
                            .collect(),
                    );
                    dense_grasp.push(if i == m {
                        *g
                    } else {
                        dense_grasp[dense_grasp.len() - 1]
                    });
                }
            }
            let points = dense;
            let spline = match Spline::new(&points, None) {
                Ok(s) => s,
                // A segment that does not move (a free motion from a configuration to itself).
                Err(_) => continue 'segments,
            };
            let mut vel = velocity.clone();
            let mut acc = vec![settings.acceleration; dof];
            vel.extend(std::iter::repeat_n(settings.object_speed, kdim));
            acc.extend(std::iter::repeat_n(settings.object_acceleration, kdim));
            let limits = Limits {
                velocity: vel.clone(),
                acceleration: acc.clone(),
            };
            let intervals = (settings.intervals_per_waypoint * (points.len() - 1)).max(100);
            let timing = parameterize_retrying(&spline, &limits, intervals)?;
            let raw = timing.sample(&spline, settings.period / 4.0);
            // The uniform slow-down that keeps every limit at every sample.
            let mut scale: Real = 1.0;
            for smp in &raw {
                for j in 0..vel.len() {
                    scale = scale
                        .max(smp.qd[j].abs() / vel[j])
                        .max((smp.qdd[j].abs() / acc[j]).sqrt());
                }
            }
            let mut scale = if scale > 1.0 {
                scale * (1.0 + 1e-9)
            } else {
                1.0
            };
            // Knot index of each path parameter, for the grasp of a caging sample.
            let knot_of = |s: Real| -> usize {
                match spline.s.binary_search_by(|x| x.total_cmp(&s)) {
                    Ok(i) => i,
                    Err(i) => i.saturating_sub(1),
                }
                .min(points.len() - 1)
            };
            let dim = points[0].len();
            let (mut q, mut dq, mut ddq) = (vec![0.0; dim], vec![0.0; dim], vec![0.0; dim]);
            // Sample; should a sample still exceed a limit (it falls between the checked
            // points), slow down by that much more and sample again.
            let mut seg_samples: Vec<TrajectorySample> = Vec::new();
            let mut duration = 0.0;
            let mut overshoot: Real = 0.0;
            for _ in 0..20 {
                seg_samples.clear();
                overshoot = 0.0;
                duration = timing.duration() * scale;
                let n = (duration / settings.period).ceil().max(1.0) as usize;
                let mut worst: Real = 1.0;
                for m in 0..=n {
                    let t = (m as Real * settings.period).min(duration);
                    let (s, sd, sdd) = timing.at(t / scale);
                    spline.eval(s, &mut q, &mut dq, &mut ddq);
                    // The spline through waypoints on a joint limit can pass it between
                    // them (by a rounding error, or by up to a milliradian where the joint
                    // turns back at the limit): put the position back, and densify (below)
                    // while the overshoot is more than a rounding error.
                    let joints = problem
                        .robot
                        .tree
                        .active
                        .iter()
                        .chain(problem.object.tree.active.iter().take(kdim));
                    for (v, j) in q.iter_mut().zip(joints) {
                        if j.kind != crate::model::JointKind::Continuous {
                            let c = v.clamp(j.lower, j.upper);
                            overshoot = overshoot.max((*v - c).abs());
                            *v = c;
                        }
                    }
                    let (sd, sdd) = (sd / scale, sdd / (scale * scale));
                    let qd: Vec<Real> = dq.iter().map(|d| d * sd).collect();
                    let qdd: Vec<Real> = dq
                        .iter()
                        .zip(&ddq)
                        .map(|(d, dd)| dd * sd * sd + d * sdd)
                        .collect();
                    for j in 0..vel.len() {
                        worst = worst
                            .max(qd[j].abs() / vel[j])
                            .max((qdd[j].abs() / acc[j]).sqrt());
                    }
                    seg_samples.push(TrajectorySample {
                        t: t0 + t,
                        q: q[..dof].to_vec(),
                        qd: qd[..dof].to_vec(),
                        qdd: qdd[..dof].to_vec(),
                        rho: if caging {
                            q[dof..].to_vec()
                        } else {
                            seg.rho[0].clone()
                        },
                        segment: k,
                        stage: seg.stage,
                        kind: seg.kind,
                        item: seg.item,
                        grasp: dense_grasp[knot_of(s)],
                        hand: seg.hand[0],
                    });
                }
                if worst <= 1.0 + 1e-9 {
                    break;
                }
                scale *= worst * (1.0 + 1e-6);
            }
            let hit = seg_samples
                .iter()
                .any(|x| check.failure(&task.base, &x.q, &x.rho, true).is_some());
            if (!hit && overshoot <= 1e-9) || attempt == 4 {
                break (seg_samples, duration, scale);
            }
            attempt += 1;
            densify /= 2.0;
        };
        push_samples(&mut samples, seg_samples);
        segments.push((t0, duration, scale));
        t0 += duration;
    }
    let hand_q = samples
        .iter()
        .map(|x| problem.hand.values(x.hand))
        .collect();
    Ok(Trajectory {
        scene: problem.name.clone(),
        fingerprint: problem.fingerprint(),
        samples,
        joint_names: problem.robot.tree.joint_names(),
        hand_joint_names: problem.hand.joints.clone(),
        hand_q,
        object_joints: problem.object.tree.joint_names(),
        stages: task.stages.iter().map(|s| s.name.clone()).collect(),
        items: problem.items.iter().map(|i| i.name.clone()).collect(),
        segments,
        velocity,
        acceleration: settings.acceleration,
        period: settings.period,
    })
}

/// [`parameterize`] on `intervals`, and when the path stalls on that grid (two grid points
/// where it must be at rest, between the path's ends), on finer grids shifted against it
/// (2n + 1, 4n + 3): a degenerate grid point is one of the grid's, not of the path's.
fn parameterize_retrying(
    spline: &Spline,
    limits: &Limits,
    intervals: usize,
) -> Result<super::timing::Timing> {
    let mut n = intervals;
    let mut first = None;
    for _ in 0..3 {
        match parameterize(spline, limits, n) {
            Ok(t) => return Ok(t),
            Err(e) => {
                first.get_or_insert(e);
            }
        }
        n = 2 * n + 1;
    }
    Err(first.expect("tried"))
}

/// Appends a segment's samples; its first is dropped when it falls at the time of the last
/// one before (the boundary, where both segments rest at the same configuration, belongs
/// to the segment before), so that time strictly increases.
fn push_samples(samples: &mut Vec<TrajectorySample>, seg: Vec<TrajectorySample>) {
    let skip = match (samples.last(), seg.first()) {
        (Some(a), Some(b)) => usize::from(b.t <= a.t),
        _ => 0,
    };
    samples.extend(seg.into_iter().skip(skip));
}

/// An `open_hand` or `close_hand` segment in time, from rest to rest: the arm still, the
/// opening from the segment's first to its last along a half cosine, as fast as the
/// slowest hand joint's velocity limit allows at the middle.
fn time_hand(
    problem: &Problem,
    seg: &super::Segment,
    k: usize,
    t0: Real,
    period: Real,
) -> Vec<TrajectorySample> {
    let hand = &problem.hand;
    let (a, b) = (seg.hand[0], *seg.hand.last().expect("nonempty"));
    let slowest = (0..hand.joints.len())
        .map(|j| ((hand.open[j] - hand.preshape[j]) * (b - a)).abs() / hand.velocity[j])
        .fold(0.0, Real::max);
    let duration = slowest * std::f64::consts::FRAC_PI_2;
    if duration <= 0.0 {
        return Vec::new();
    }
    let n = (duration / period).ceil().max(1.0) as usize;
    let dof = seg.q[0].len();
    (0..=n)
        .map(|m| {
            let t = (m as Real * period).min(duration);
            let u = 0.5 * (1.0 - (std::f64::consts::PI * t / duration).cos());
            TrajectorySample {
                t: t0 + t,
                q: seg.q[0].clone(),
                qd: vec![0.0; dof],
                qdd: vec![0.0; dof],
                rho: seg.rho[0].clone(),
                segment: k,
                stage: seg.stage,
                kind: seg.kind,
                item: seg.item,
                grasp: None,
                hand: if m == n { b } else { a + (b - a) * u },
            }
        })
        .collect()
}

/// Why a sample's hand opening does not fit its kind: outside [0, 1]; not the preshape
/// while caging or carrying; the preshape on a straight line onto or off a grasp or an item
/// while the hand can open.
fn hand_rule(problem: &Problem, s: &TrajectorySample) -> Option<String> {
    if !(0.0..=1.0).contains(&s.hand) {
        return Some(format!("hand opening {} outside [0, 1]", s.hand));
    }
    if (s.kind == SegmentKind::Caging || s.held().is_some()) && s.hand != 0.0 {
        return Some(format!(
            "the hand is at opening {:.3}; it holds its preshape (0) while it cages or carries",
            s.hand
        ));
    }
    let line = matches!(
        s.kind,
        SegmentKind::Approach | SegmentKind::Retreat | SegmentKind::Pick | SegmentKind::Release
    );
    (line && problem.hand.opens() && s.hand == 0.0).then(|| {
        "the hand is at its caging preshape on a straight line onto or off a grasp; it opens first"
            .to_string()
    })
}

/// Re-checks a trajectory at every sample, independently of its making: times increasing
/// (by at most the period); positions within the joint limits, velocities and accelerations
/// within theirs (relative tolerance 1e-6); successive positions consistent with the
/// velocities (no jump larger than the velocity limit allows over the time step); no
/// collision with the obstacles, the object and the items where they are at that sample
/// (on approach and retreat the hand may touch the handle, on the pick and the release the
/// item; a contact shallower than [`super::GRAZE`], 0.5 mm, is a graze between two edge
/// checks, not a collision); the first sample at `q_start` when given, at rest.
pub fn validate_trajectory(
    problem: &Problem,
    traj: &Trajectory,
    base: &crate::math::Pose,
    q_start: Option<&[Real]>,
) -> Report {
    let mut failures = Vec::new();
    let mut fail = |step: usize, kind: FailureKind, detail: String| {
        failures.push(Failure { step, kind, detail })
    };
    let tree = &problem.robot.tree;
    let mut hcd = problem.world.data();
    let mut track = super::task_check::ItemTrack::new(problem, *base);
    let tol = 1e-6;
    // Each segment's ends (sample indices): the sample before its first (where the one
    // before it ends), and its last; the gap of a free motion is its ends' (see
    // [`super::Segment::gap`]).
    let mut spans: std::collections::BTreeMap<usize, (usize, usize)> = Default::default();
    for (i, s) in traj.samples.iter().enumerate() {
        spans
            .entry(s.segment)
            .and_modify(|e| e.1 = i)
            .or_insert((i.saturating_sub(1), i));
    }
    let mut checks: std::collections::BTreeMap<
        usize,
        std::result::Result<super::GapCheck, String>,
    > = Default::default();
    for (i, s) in traj.samples.iter().enumerate() {
        if !tree.within_limits(&s.q) {
            let out: Vec<String> = tree
                .active
                .iter()
                .zip(&s.q)
                .filter(|(j, v)| {
                    j.kind != crate::model::JointKind::Continuous
                        && (**v < j.lower || **v > j.upper)
                })
                .map(|(j, v)| format!("{} at {v:.6} outside [{}, {}]", j.name, j.lower, j.upper))
                .collect();
            fail(
                i,
                FailureKind::JointLimits,
                format!("t = {:.3} s: position: {}", s.t, out.join("; ")),
            );
        }
        for j in 0..s.q.len() {
            if s.qd[j].abs() > traj.velocity[j] * (1.0 + tol) {
                fail(
                    i,
                    FailureKind::JointLimits,
                    format!(
                        "t = {:.3} s: joint {} velocity {:.4} over {:.4}",
                        s.t, tree.active[j].name, s.qd[j], traj.velocity[j]
                    ),
                );
            }
            if s.qdd[j].abs() > traj.acceleration * (1.0 + tol) {
                fail(
                    i,
                    FailureKind::JointLimits,
                    format!(
                        "t = {:.3} s: joint {} acceleration {:.4} over {:.4}",
                        s.t, tree.active[j].name, s.qdd[j], traj.acceleration
                    ),
                );
            }
        }
        if i > 0 {
            let p = &traj.samples[i - 1];
            let dt = s.t - p.t;
            if !(dt > 0.0 && dt <= traj.period * (1.0 + tol)) {
                fail(
                    i,
                    FailureKind::Shape,
                    format!(
                        "time step {dt} at t = {:.3} s (time must strictly increase, by at most the period {})",
                        s.t, traj.period
                    ),
                );
            }
            let hand = &problem.hand;
            let (a, b) = (hand.values(p.hand), hand.values(s.hand));
            for j in 0..a.len() {
                if (b[j] - a[j]).abs() > hand.velocity[j] * dt * (1.0 + 1e-3) + 1e-9 {
                    fail(
                        i,
                        FailureKind::JointJump,
                        format!(
                            "t = {:.3} s: hand joint {} moves {:.4} in {dt:.4} s (limit {:.4}/s)",
                            s.t,
                            hand.joints[j],
                            (b[j] - a[j]).abs(),
                            hand.velocity[j]
                        ),
                    );
                }
            }
            for j in 0..s.q.len() {
                if (s.q[j] - p.q[j]).abs() > traj.velocity[j] * dt * (1.0 + 1e-3) + 1e-9 {
                    fail(
                        i,
                        FailureKind::JointJump,
                        format!("t = {:.3} s: joint {} jumps", s.t, tree.active[j].name),
                    );
                }
            }
        }
        if let Err(why) = track.hold(s.held(), &s.q) {
            fail(i, FailureKind::Shape, format!("t = {:.3} s: {why}", s.t));
        }
        let world = match track.world() {
            Ok(w) => w,
            Err(why) => {
                fail(i, FailureKind::Shape, why);
                break;
            }
        };
        if let Some(why) = hand_rule(problem, s) {
            fail(
                i,
                FailureKind::Shape,
                format!("t = {:.3} s ({:?}): {why}", s.t, s.kind),
            );
            continue;
        }
        let hit = if s.kind.moves_hand() {
            super::hand_motion::hand_shape_contact(world, base, &s.q, &s.rho, s.hand, &mut hcd)
        } else {
            // One check per segment: the world of its items and opening, and a free
            // motion's gap from its ends.
            let check = checks.entry(s.segment).or_insert_with(|| {
                let (a, b) = spans[&s.segment];
                let (from, to) = (&traj.samples[a].q, &traj.samples[b].q);
                world
                    .at_opening(s.hand)
                    .map(|w| {
                        if s.kind.keeps_clearance() {
                            super::GapCheck::new(&w, base, &s.rho, from, to)
                        } else {
                            super::GapCheck::with_gap(&w, super::MotionGap::NONE, from, to)
                        }
                    })
                    .map_err(|e| e.to_string())
            });
            match check {
                Ok(c) => c.failure(base, &s.q, &s.rho, true),
                Err(e) => Some(e.clone()),
            }
        };
        if let Some(pair) = hit {
            fail(
                i,
                FailureKind::Collision,
                format!("t = {:.3} s ({:?}): {pair}", s.t, s.kind),
            );
        }
    }
    if let (Some(q), Some(first)) = (q_start, traj.samples.first())
        && (first.q.iter().zip(q).any(|(a, b)| (a - b).abs() > 1e-9)
            || first.qd.iter().any(|v| v.abs() > 1e-9))
    {
        fail(
            0,
            FailureKind::StartMismatch,
            "the trajectory does not start at rest at the start configuration".into(),
        );
    }
    Report { failures }
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct TrajectoryFile {
    format: String,
    version: u32,
    cage_version: String,
    /// The scene it was timed for.
    #[serde(default)]
    scene: String,
    /// A hash of the robot, object, obstacles and task it was timed for.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    fingerprint: String,
    joint_names: Vec<String>,
    object_joints: Vec<String>,
    period: Real,
    velocity_limits: Vec<Real>,
    acceleration_limit: Real,
    /// Per segment: [start time, duration, time scaling].
    segments: Vec<(Real, Real, Real)>,
    t: Vec<Real>,
    q: Vec<Vec<Real>>,
    qd: Vec<Vec<Real>>,
    qdd: Vec<Vec<Real>>,
    rho: Vec<Vec<Real>>,
    segment: Vec<usize>,
    /// Stage names, and each sample's stage.
    #[serde(default)]
    stages: Vec<String>,
    #[serde(default)]
    stage: Vec<usize>,
    /// Item names, and each sample's item (null: none).
    #[serde(default)]
    items: Vec<String>,
    #[serde(default)]
    item: Vec<Option<usize>>,
    kind: Vec<SegmentKind>,
    /// Caging grasp per sample (null off the handle).
    grasp: Vec<Option<usize>>,
    /// The hand joints, and per sample the hand's opening and the joints' values.
    hand_joint_names: Vec<String>,
    hand: Vec<Real>,
    hand_q: Vec<Vec<Real>>,
    /// The hand's commands for a controller that drives it by action.
    gripper: Vec<GripperCommand>,
}

impl Trajectory {
    /// Versioned JSON (`cage-trajectory` version 3: the hand's channels and commands), arrays
    /// per field.
    pub fn to_json(&self) -> String {
        let f = TrajectoryFile {
            format: "cage-trajectory".into(),
            version: 3,
            cage_version: env!("CARGO_PKG_VERSION").into(),
            scene: self.scene.clone(),
            fingerprint: self.fingerprint.clone(),
            joint_names: self.joint_names.clone(),
            object_joints: self.object_joints.clone(),
            period: self.period,
            velocity_limits: self.velocity.clone(),
            acceleration_limit: self.acceleration,
            segments: self.segments.clone(),
            t: self.samples.iter().map(|s| s.t).collect(),
            q: self.samples.iter().map(|s| s.q.clone()).collect(),
            qd: self.samples.iter().map(|s| s.qd.clone()).collect(),
            qdd: self.samples.iter().map(|s| s.qdd.clone()).collect(),
            rho: self.samples.iter().map(|s| s.rho.clone()).collect(),
            segment: self.samples.iter().map(|s| s.segment).collect(),
            stages: self.stages.clone(),
            stage: self.samples.iter().map(|s| s.stage).collect(),
            items: self.items.clone(),
            item: self.samples.iter().map(|s| s.item).collect(),
            kind: self.samples.iter().map(|s| s.kind).collect(),
            grasp: self.samples.iter().map(|s| s.grasp).collect(),
            hand_joint_names: self.hand_joint_names.clone(),
            hand: self.samples.iter().map(|s| s.hand).collect(),
            hand_q: self.hand_q.clone(),
            gripper: self.gripper(),
        };
        serde_json::to_string(&f).expect("serializable") + "\n"
    }

    /// Reads [`Trajectory::to_json`]'s text; `file` names it in errors.
    pub fn from_json(text: &str, file: &str) -> Result<Trajectory> {
        let bad = |message: String| Error::PlanFile {
            file: file.into(),
            message,
        };
        let f: TrajectoryFile =
            serde_json::from_str(text).map_err(|e| bad(format!("not a trajectory file: {e}")))?;
        if f.format != "cage-trajectory" || f.version != 3 {
            return Err(bad(format!(
                "format `{}` version {} (this cage reads `cage-trajectory` version 3; versions 1 and 2 were made before the hand opened and closed: plan and time the task again)",
                f.format, f.version
            )));
        }
        let n = f.t.len();
        if [
            f.q.len(),
            f.qd.len(),
            f.qdd.len(),
            f.rho.len(),
            f.segment.len(),
            f.kind.len(),
            f.grasp.len(),
            f.stage.len(),
            f.item.len(),
            f.hand.len(),
            f.hand_q.len(),
        ]
        .iter()
        .any(|&m| m != n)
        {
            return Err(bad("fields of different lengths".into()));
        }
        if let Some(i) = f
            .hand_q
            .iter()
            .position(|h| h.len() != f.hand_joint_names.len())
        {
            return Err(bad(format!(
                "sample {i}: {} hand joint values for {} hand joints",
                f.hand_q[i].len(),
                f.hand_joint_names.len()
            )));
        }
        let samples = (0..n)
            .map(|i| TrajectorySample {
                t: f.t[i],
                q: f.q[i].clone(),
                qd: f.qd[i].clone(),
                qdd: f.qdd[i].clone(),
                rho: f.rho[i].clone(),
                segment: f.segment[i],
                stage: f.stage.get(i).copied().unwrap_or(0),
                kind: f.kind[i],
                item: f.item.get(i).copied().flatten(),
                grasp: f.grasp[i],
                hand: f.hand[i],
            })
            .collect();
        Ok(Trajectory {
            scene: f.scene,
            fingerprint: f.fingerprint,
            samples,
            joint_names: f.joint_names,
            hand_joint_names: f.hand_joint_names,
            hand_q: f.hand_q,
            object_joints: f.object_joints,
            stages: f.stages,
            items: f.items,
            segments: f.segments,
            velocity: f.velocity_limits,
            acceleration: f.acceleration_limit,
            period: f.period,
        })
    }

    /// CSV: `t, segment, stage, kind, item, <object joints>, <q>, <qd>, <qdd>, grasp,
    /// hand_opening, <hand joints>` per sample (stage and item by name).
    pub fn to_csv(&self) -> String {
        let mut s = String::from("t,segment,stage,kind,item");
        for n in &self.object_joints {
            s.push_str(&format!(",{n}"));
        }
        for suffix in ["", "_vel", "_acc"] {
            for n in &self.joint_names {
                s.push_str(&format!(",{n}{suffix}"));
            }
        }
        s.push_str(",grasp,hand_opening");
        for n in &self.hand_joint_names {
            s.push_str(&format!(",{n}"));
        }
        s.push('\n');
        for (i, x) in self.samples.iter().enumerate() {
            let kind = serde_json::to_value(x.kind).expect("serializable");
            let name = |names: &[String], i: Option<usize>| {
                i.and_then(|i| names.get(i))
                    .map(|n| super::task::csv_field(n))
                    .unwrap_or_default()
            };
            s.push_str(&format!(
                "{},{},{},{},{}",
                x.t,
                x.segment,
                name(&self.stages, Some(x.stage)),
                kind.as_str().unwrap_or(""),
                name(&self.items, x.item)
            ));
            for v in x.rho.iter().chain(&x.q).chain(&x.qd).chain(&x.qdd) {
                s.push_str(&format!(",{v}"));
            }
            match x.grasp {
                Some(g) => s.push_str(&format!(",{g}")),
                None => s.push(','),
            }
            s.push_str(&format!(",{}", x.hand));
            for v in self.hand_q.get(i).into_iter().flatten() {
                s.push_str(&format!(",{v}"));
            }
            s.push('\n');
        }
        s
    }

    /// Writes the trajectory atomically: CSV when the name ends in `.csv`, else JSON.
    pub fn save(&self, path: &std::path::Path) -> Result<()> {
        crate::io::write_json_or_csv(path, || self.to_json(), || self.to_csv())
    }
}
