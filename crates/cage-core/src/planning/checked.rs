//! Plans as every face runs them: plan (→ smooth) → validate, and the whole task's plan →
//! validate → time → validate, each in one call.
//!
//! Entry points: [`checked_plan`] (one planner run, smoothed when asked, validated) →
//! [`CheckedPlan`]; [`checked_task`] (a [`TaskRequest`], optionally the timing's settings) →
//! [`CheckedTask`] (the task, its validator's report, the timed trajectory with its own
//! report, and the clearance each segment keeps). The CLI and Python call it and only
//! write and print what it returns.

use super::smooth::{SmoothReport, smooth};
use super::task::{End, TaskPlan, TaskRequest, plan_task};
use super::task_check::{SegmentClearance, segment_clearances, validate_task};
use super::trajectory::{Trajectory, TrajectorySettings, time_task, validate_trajectory};
use super::validate::{Report, ValidationOptions};
use super::{Plan, PlanRequest, Termination};
use crate::error::Result;
use crate::grasp::GraspSet;
use crate::problem::Problem;

/// One caging plan found and checked ([`checked_plan`]).
#[derive(Debug, Clone)]
pub struct CheckedPlan {
    /// The plan (smoothed when asked and solved); its status says whether one was found.
    pub plan: Plan,
    /// What smoothing did, when it ran.
    pub smoothing: Option<SmoothReport>,
    /// The independent validator's report on the plan; `None` when no plan was found.
    pub report: Option<Report>,
}

impl CheckedPlan {
    /// Whether a plan was found.
    pub fn solved(&self) -> bool {
        self.plan.status.is_solved()
    }

    /// Whether the validator accepted the plan (a plan not found is valid: nothing to refuse).
    pub fn valid(&self) -> bool {
        self.report.as_ref().is_none_or(|r| r.is_valid())
    }

    /// Whether a plan was found and validated: what may be written and run.
    pub fn succeeded(&self) -> bool {
        self.solved() && self.valid()
    }
}

/// Runs one planner ([`super::plan`]), smooths a solved plan when `smooth_it` ([`smooth`]),
/// and re-checks it with the independent validator ([`super::validate`], at the request's
/// bounds). Bad input is an error; no plan found is the plan's status.
pub fn checked_plan(
    problem: &Problem,
    grasps: &GraspSet,
    req: &PlanRequest,
    term: &Termination,
    smooth_it: bool,
) -> Result<CheckedPlan> {
    let plan = super::plan(problem, grasps, req, term)?;
    let (plan, smoothing) = if smooth_it && plan.status.is_solved() {
        let (p, r) = smooth(problem, grasps, &plan, req)?;
        (p, Some(r))
    } else {
        (plan, None)
    };
    let report = plan.status.is_solved().then(|| {
        super::validate(
            problem,
            grasps,
            &plan,
            &ValidationOptions::from(&req.settings),
        )
    });
    Ok(CheckedPlan {
        plan,
        smoothing,
        report,
    })
}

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
