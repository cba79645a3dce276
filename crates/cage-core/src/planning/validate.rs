//! The plan validator: an independent re-check of every constraint of a plan, written
//! without any planner's code. Entry point: [`validate`].
//!
//! Checks (paper Eqs. 10–13): the first object configuration is the task's start and the
//! last its goal; at every step FK(q) equals T_rho · g for the step's grasp (within
//! tolerance) and the last grasp is a contact grasp; successive hand poses are within ε1 in
//! the grasp metric and successive arm configurations within ε2; joints are within their
//! limits; no step and no interpolated edge (arm and object moved together) collides, and
//! the object itself touches no obstacle at any step or along any edge; on a task with
//! waypoints, the object stays on the polyline at every step and along every edge.

use std::fmt;

use serde::{Deserialize, Serialize};

use super::Plan;
use crate::grasp::GraspSet;
use crate::math::{Pose, Real, pose_distance, pose_distance_sq};
use crate::problem::Problem;

/// Tolerances of the validator. Defaults in brackets (the reference's continuity bounds).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ValidationOptions {
    /// [1e-5] How far FK(q) may be from T_rho · g (m, and rad).
    pub pose_tolerance: Real,
    /// [1e-9] How far the first and last object configurations may be from start and goal.
    pub task_tolerance: Real,
    /// [0.2] ε1: bound on the grasp metric between successive world hand poses (Eq. 12).
    pub epsilon1: Real,
    /// [0.4] ε2: bound on ‖Δq‖ between successive arm configurations (Eq. 13).
    pub epsilon2: Real,
    /// [0.4] Quaternion weight of the grasp metric.
    pub rotation_weight: Real,
    /// [0.01] Largest joint (or object) change between collision checks along an edge.
    pub edge_resolution: Real,
    /// [1e-7] How far the object may be from a task's waypoint polyline (rad or m).
    pub path_tolerance: Real,
}

impl Default for ValidationOptions {
    fn default() -> Self {
        ValidationOptions {
            pose_tolerance: 1e-5,
            task_tolerance: 1e-9,
            epsilon1: 0.2,
            epsilon2: 0.4,
            rotation_weight: 0.4,
            edge_resolution: 0.01,
            path_tolerance: 1e-7,
        }
    }
}

/// What went wrong at a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FailureKind {
    /// The plan has no steps, or arrays of the wrong length.
    Shape,
    StartMismatch,
    GoalMismatch,
    /// A grasp index outside the grasp set.
    GraspIndex,
    /// FK(q) is not T_rho · g for the step's grasp.
    OffGraspSet,
    /// The last grasp is not a contact grasp.
    NotContact,
    JointLimits,
    /// Eq. 12: successive hand poses farther apart than ε1.
    HandJump,
    /// Eq. 13: successive arm configurations farther apart than ε2.
    JointJump,
    Collision,
    EdgeCollision,
    /// The object itself touches an obstacle (at a step or along an edge).
    ObjectCollision,
    /// The object leaves the task's waypoint polyline (at a step or along an edge).
    OffPath,
}

/// One failed check.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Failure {
    /// The step (0-based) the check failed at; for edges, the step the edge ends at.
    pub step: usize,
    pub kind: FailureKind,
    pub detail: String,
}

/// The validator's verdict: valid when no check failed.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Report {
    pub failures: Vec<Failure>,
}

impl Report {
    pub fn is_valid(&self) -> bool {
        self.failures.is_empty()
    }
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.failures.is_empty() {
            return write!(f, "valid");
        }
        writeln!(f, "{} failed check(s):", self.failures.len())?;
        for x in &self.failures {
            writeln!(f, "  step {}: {:?}: {}", x.step, x.kind, x.detail)?;
        }
        Ok(())
    }
}

/// Re-checks every constraint of `plan` for `problem` and the grasp set it indexes.
pub fn validate(
    problem: &Problem,
    grasps: &GraspSet,
    plan: &Plan,
    opts: &ValidationOptions,
) -> Report {
    let mut out = Vec::new();
    let mut fail =
        |step: usize, kind: FailureKind, detail: String| out.push(Failure { step, kind, detail });
    let steps = &plan.steps;
    let (dof, k) = (problem.robot.dof(), problem.object.dof());
    if steps.is_empty() {
        fail(0, FailureKind::Shape, "the plan has no steps".into());
        return Report { failures: out };
    }
    let mut misshapen = false;
    for (i, s) in steps.iter().enumerate() {
        if s.q.len() != dof || s.rho.len() != k {
            fail(
                i,
                FailureKind::Shape,
                format!(
                    "q has {} values (robot: {dof}), rho {} (object: {k})",
                    s.q.len(),
                    s.rho.len()
                ),
            );
            misshapen = true;
        }
    }
    if misshapen {
        return Report { failures: out };
    }
    let near = |a: &[Real], b: &[Real]| {
        a.iter()
            .zip(b)
            .all(|(x, y)| (x - y).abs() <= opts.task_tolerance)
    };
    if !near(&steps[0].rho, &problem.start) {
        fail(
            0,
            FailureKind::StartMismatch,
            format!(
                "rho {:?}, the task starts at {:?}",
                steps[0].rho, problem.start
            ),
        );
    }
    let last = steps.len() - 1;
    if !near(&steps[last].rho, &problem.goal) {
        fail(
            last,
            FailureKind::GoalMismatch,
            format!(
                "rho {:?}, the task ends at {:?}",
                steps[last].rho, problem.goal
            ),
        );
    }
    // The waypoint polyline, when the task has one: every configuration the object passes
    // must lie on it.
    let polyline: Vec<&[Real]> = std::iter::once(problem.start.as_slice())
        .chain(problem.via.iter().map(|v| v.as_slice()))
        .chain(std::iter::once(problem.goal.as_slice()))
        .collect();
    let off_path = |rho: &[Real]| -> Option<Real> {
        if problem.via.is_empty() {
            return None;
        }
        let d = polyline
            .windows(2)
            .map(|w| distance_to_segment(w[0], w[1], rho))
            .fold(Real::INFINITY, Real::min);
        (d > opts.path_tolerance).then_some(d)
    };
    for (i, s) in steps.iter().enumerate() {
        if let Some(d) = off_path(&s.rho) {
            fail(
                i,
                FailureKind::OffPath,
                format!("rho {:?} is {d:.2e} from the task's waypoint path", s.rho),
            );
        }
    }
    let mut kin = problem.robot.data();
    let mut obj = problem.object.data();
    let mut cd = problem.world.data();
    let mut hands: Vec<Pose> = Vec::with_capacity(steps.len());
    for (i, s) in steps.iter().enumerate() {
        let hand = problem.robot.forward_kinematics(&s.q, &plan.base, &mut kin);
        hands.push(hand);
        match grasps.grasps.get(s.grasp) {
            None => fail(
                i,
                FailureKind::GraspIndex,
                format!("grasp {} of a set of {}", s.grasp, grasps.grasps.len()),
            ),
            Some(g) => {
                let want = problem.object.task_frame(&s.rho, &mut obj) * g;
                let (dt, da) = pose_distance(&hand, &want);
                if dt > opts.pose_tolerance || da > opts.pose_tolerance {
                    fail(
                        i,
                        FailureKind::OffGraspSet,
                        format!(
                            "the hand is {dt:.2e} m and {da:.2e} rad from grasp {} at rho {:?}",
                            s.grasp, s.rho
                        ),
                    );
                }
            }
        }
        if !problem.robot.tree.within_limits(&s.q) {
            let bad: Vec<String> = problem
                .robot
                .tree
                .active
                .iter()
                .zip(&s.q)
                .filter(|(j, v)| **v < j.lower || **v > j.upper)
                .map(|(j, v)| {
                    format!(
                        "{} = {v:.4} outside [{:.4}, {:.4}]",
                        j.name, j.lower, j.upper
                    )
                })
                .collect();
            if !bad.is_empty() {
                fail(i, FailureKind::JointLimits, bad.join("; "));
            }
        }
        let r = problem.world.report(&plan.base, &s.q, &s.rho, &mut cd);
        if let Some(c) = r.contacts.first() {
            fail(
                i,
                FailureKind::Collision,
                format!("`{}` touches `{}` ({:.4} m)", c.a, c.b, c.distance),
            );
        }
        if let Some(c) = problem.world.object_report(&s.rho, &mut cd).first() {
            fail(
                i,
                FailureKind::ObjectCollision,
                format!(
                    "the object's link `{}` touches obstacle `{}` ({:.4} m)",
                    c.a, c.b, c.distance
                ),
            );
        }
    }
    if !grasps.contact.contains(&steps[last].grasp) {
        fail(
            last,
            FailureKind::NotContact,
            format!("grasp {} is not in the contact set", steps[last].grasp),
        );
    }
    for i in 1..steps.len() {
        let (a, b) = (&steps[i - 1], &steps[i]);
        let dh = pose_distance_sq(&hands[i - 1], &hands[i], opts.rotation_weight);
        if dh >= opts.epsilon1 {
            fail(
                i,
                FailureKind::HandJump,
                format!(
                    "grasp metric {dh:.4} from step {} (ε1 = {})",
                    i - 1,
                    opts.epsilon1
                ),
            );
        }
        let dq =
            a.q.iter()
                .zip(&b.q)
                .map(|(x, y)| (x - y) * (x - y))
                .sum::<Real>()
                .sqrt();
        if dq >= opts.epsilon2 {
            fail(
                i,
                FailureKind::JointJump,
                format!(
                    "‖Δq‖ = {dq:.4} from step {} (ε2 = {})",
                    i - 1,
                    opts.epsilon2
                ),
            );
        }
        // The edge: arm and object interpolated together.
        let span =
            a.q.iter()
                .zip(&b.q)
                .chain(a.rho.iter().zip(&b.rho))
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, Real::max);
        let n = (span / opts.edge_resolution).ceil() as usize;
        let mut q = vec![0.0; dof];
        let mut rho = vec![0.0; k];
        let mut object_hit = false;
        // The edge's midpoint too: a short edge that cuts a corner has no interior samples.
        let mid: Vec<Real> = a
            .rho
            .iter()
            .zip(&b.rho)
            .map(|(x, y)| 0.5 * (x + y))
            .collect();
        let mut left_path = off_path(&mid).is_some_and(|d| {
            fail(
                i,
                FailureKind::OffPath,
                format!(
                    "the edge from step {} to {i} leaves the task's waypoint path (its midpoint is {d:.2e} off)",
                    i - 1
                ),
            );
            true
        });
        for m in 1..n {
            let t = m as Real / n as Real;
            for (v, (x, y)) in q.iter_mut().zip(a.q.iter().zip(&b.q)) {
                *v = x + t * (y - x);
            }
            for (v, (x, y)) in rho.iter_mut().zip(a.rho.iter().zip(&b.rho)) {
                *v = x + t * (y - x);
            }
            if !left_path && let Some(d) = off_path(&rho) {
                left_path = true;
                fail(
                    i,
                    FailureKind::OffPath,
                    format!(
                        "between steps {} and {i}, at {:.0}% of the edge, the object is {d:.2e} from the task's waypoint path",
                        i - 1,
                        100.0 * t
                    ),
                );
            }
            if !object_hit && problem.world.object_in_collision(&rho, &mut cd) {
                object_hit = true;
                fail(
                    i,
                    FailureKind::ObjectCollision,
                    format!(
                        "the object touches an obstacle between steps {} and {i}, at {:.0}% of the edge",
                        i - 1,
                        100.0 * t
                    ),
                );
            }
            if problem.world.in_collision(&plan.base, &q, &rho, &mut cd) {
                fail(
                    i,
                    FailureKind::EdgeCollision,
                    format!(
                        "between steps {} and {i}, at {:.0}% of the edge",
                        i - 1,
                        100.0 * t
                    ),
                );
                break;
            }
        }
    }
    Report { failures: out }
}

/// Euclidean distance from `p` to the segment a–b in joint space.
fn distance_to_segment(a: &[Real], b: &[Real], p: &[Real]) -> Real {
    let ab: Real = a.iter().zip(b).map(|(x, y)| (y - x) * (y - x)).sum();
    let t = if ab > 0.0 {
        let along: Real = a
            .iter()
            .zip(b)
            .zip(p)
            .map(|((x, y), v)| (y - x) * (v - x))
            .sum();
        (along / ab).clamp(0.0, 1.0)
    } else {
        0.0
    };
    a.iter()
        .zip(b)
        .zip(p)
        .map(|((x, y), v)| (x + t * (y - x) - v).powi(2))
        .sum::<Real>()
        .sqrt()
}
