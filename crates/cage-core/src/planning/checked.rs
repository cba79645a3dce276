//! The whole task as every face runs it: plan → validate → time → validate, in one call.
//!
//! Entry points: [`checked_task`] (a [`TaskRequest`], optionally the timing's settings) →
//! [`CheckedTask`] (the task, its validator's report, the timed trajectory with its own
//! report, and the clearance each segment keeps). The CLI and Python call it and only
//! write and print what it returns.

use super::Termination;
use super::task::{End, TaskPlan, TaskRequest, plan_task};
use super::task_check::{SegmentClearance, segment_clearances, validate_task};
use super::trajectory::{Trajectory, TrajectorySettings, time_task, validate_trajectory};
use super::validate::{Report, ValidationOptions};
use crate::error::Result;
use crate::grasp::GraspSet;
use crate::problem::Problem;

/// A whole task planned and checked ([`checked_task`]).
#[derive(Debug, Clone)]
pub struct CheckedTask {
    pub task: TaskPlan,
    /// The task validator's report ([`validate_task`]); `None` when no task was found.
    pub report: Option<Report>,
    /// The task timed and sampled, with the trajectory validator's report
    /// ([`validate_trajectory`]): when timing was asked for and the task validated.
    pub trajectory: Option<(Trajectory, Report)>,
    /// Per segment, the gap it promises and the least it keeps at its waypoints
    /// ([`segment_clearances`]; empty when no task was found).
    pub clearances: Vec<SegmentClearance>,
}

impl CheckedTask {
    /// Whether a task was found.
    pub fn solved(&self) -> bool {
        self.task.status.is_solved()
    }

    /// Whether every check that ran passed (the task's, and the trajectory's when timed).
    /// A task not found is valid: there is nothing to refuse (see [`CheckedTask::solved`]).
    pub fn valid(&self) -> bool {
        self.report.as_ref().is_none_or(|r| r.is_valid())
            && self.trajectory.as_ref().is_none_or(|(_, r)| r.is_valid())
    }

    /// Whether the task was found and everything validated: what may be written and run.
    pub fn succeeded(&self) -> bool {
        self.solved() && self.valid()
    }
}

/// Plans the whole task ([`plan_task`]), validates it against the request's start and end
/// configurations ([`validate_task`]) and, with `timing`, times it ([`time_task`]) and
/// validates the trajectory ([`validate_trajectory`]). A task that does not validate is not
/// timed (it is a planner bug: the report says where). Bad input is an error; no task found
/// is the returned task's status.
pub fn checked_task(
    problem: &Problem,
    grasps: &GraspSet,
    req: &TaskRequest,
    timing: Option<&TrajectorySettings>,
    term: &Termination,
) -> Result<CheckedTask> {
    let task = plan_task(problem, grasps, req, term)?;
    if !task.status.is_solved() {
        return Ok(CheckedTask {
            task,
            report: None,
            trajectory: None,
            clearances: Vec::new(),
        });
    }
    let q_end = match &req.end {
        End::Stay => None,
        End::Home => Some(problem.home.as_slice()),
        End::At(q) => Some(q.as_slice()),
    };
    let report = validate_task(
        problem,
        grasps,
        &task,
        req.q_start.as_deref(),
        q_end,
        &ValidationOptions::from(&req.plan.settings),
    );
    let trajectory = match timing {
        Some(settings) if report.is_valid() => {
            let traj = time_task(problem, &task, settings)?;
            let r = validate_trajectory(problem, &traj, &task.base, req.q_start.as_deref());
            Some((traj, r))
        }
        _ => None,
    };
    let clearances = segment_clearances(problem, &task);
    Ok(CheckedTask {
        task,
        report: Some(report),
        trajectory,
        clearances,
    })
}
