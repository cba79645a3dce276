//! Planning with caging grasps: the planners, plan types, the independent validator, plan
//! files.
//!
//! Entry points: [`plan`] (one run of a [`PlannerKind`] — discrete search, Randomized A*
//! or the fixed-grasp baseline — for a [`Problem`] and a [`PlanRequest`] with
//! [`PlannerSettings`]) →
//! [`Plan`] (the result: [`PlanStatus`], steps of object configuration, arm configuration
//! and grasp index, [`PlanStats`]); [`Termination`] (expansions, time, cancel flag);
//! [`validate`] with [`ValidationOptions`] → [`Report`]; [`Plan::to_json`] /
//! [`Plan::from_json`] / [`Plan::to_csv`]; [`checked_plan`] (plan → smooth → validate, what
//! every face runs) → [`CheckedPlan`]. The whole task: [`checked_task`] (plan →
//! validate → time → validate) → [`CheckedTask`].

mod checked;
mod clearance;
mod discrete;
mod file;
mod fixed;
mod hand_motion;
mod ik_cache;
mod motion;
mod node_index;
mod options;
mod randomized;
mod ros2;
mod search;
mod smooth;
mod stage;
mod straight;
mod task;
mod task_check;
mod task_settings;
mod timing;
mod trajectory;
mod validate;

pub use checked::{CheckedPlan, CheckedTask, checked_plan, checked_task};
pub use clearance::{GAP_RAMP, GRAZE, GapCheck, MotionGap, motion_gap};
pub use file::{MotionFile, check_made_for};
pub use motion::{Motion, MotionFailure, MotionSettings, path_length, plan_motion};
pub use options::{
    Bounds, DiscreteSettings, FixedSettings, MOVED_KEYS, PlanRequest, PlannerKind, PlannerSettings,
    RandomizedSettings,
};
pub use ros2::{Ros2Goal, save_ros2};
pub use search::start_blocked;
pub use smooth::{SmoothReport, smooth};
pub use stage::{Stage, StageKind, Target, check_stages, needs_grasps};
pub use task::{
    End, Segment, SegmentKind, TaskPlan, TaskRequest, TaskSettings, plan_task, task_from_plan,
};
pub use task_check::{
    CLEARANCE_REPORTED, LeastClearance, SegmentClearance, TaskFrame, item_poses,
    segment_clearances, validate_task,
};
pub use timing::{Limits, Sample, Spline, Timing, parameterize};
pub use trajectory::{
    GripperCommand, HandShape, Trajectory, TrajectorySample, TrajectorySettings, time_task,
    validate_trajectory,
};
pub use validate::{Failure, FailureKind, Report, ValidationOptions, validate};

use crate::error::Result;
use crate::grasp::GraspSet;
use crate::problem::Problem;

/// Runs one planner. `term` bounds the run (its clock starts here); a request without a
/// time limit in `term` gets the settings' `time_limit`. Bad input (settings out of range, a
/// robot without full-pose IK, an empty grasp set) is an error; failing to find a plan is
/// the returned plan's status (an object that runs into an obstacle along the task is
/// [`PlanStatus::InvalidTask`]).
pub fn plan(
    problem: &Problem,
    grasps: &GraspSet,
    req: &PlanRequest,
    term: &Termination,
) -> Result<Plan> {
    let mut term = term.clone();
    if term.time_limit.is_none() {
        term.time_limit = req.time_limit();
    }
    if term.max_expansions.is_none() {
        term.max_expansions = req.settings.max_expansions;
    }
    search::check_grasp_set(grasps)?;
    term.start();
    match req.planner {
        PlannerKind::Discrete => discrete::plan_discrete(problem, grasps, req, &term),
        PlannerKind::Randomized => randomized::plan_randomized(problem, grasps, req, &term),
        PlannerKind::Fixed => fixed::plan_fixed(problem, grasps, req, &term),
    }
}

/// Euclidean distance between two arm configurations (the continuity metric of Eq. 13).
pub fn joint_distance(a: &[crate::math::Real], b: &[crate::math::Real]) -> crate::math::Real {
    search::dist(a, b)
}

impl From<&Bounds> for ValidationOptions {
    /// The validator's bounds matching the planners' (ε1, ε2, the grasp metric's weight, the
    /// edge resolution).
    fn from(b: &Bounds) -> Self {
        ValidationOptions {
            epsilon1: b.epsilon1,
            epsilon2: b.epsilon2,
            rotation_weight: b.rotation_weight,
            edge_resolution: b.edge_resolution,
            ..ValidationOptions::default()
        }
    }
}

impl From<&PlannerSettings> for ValidationOptions {
    /// The shared bounds of the settings (see `From<&Bounds>`).
    fn from(s: &PlannerSettings) -> Self {
        ValidationOptions::from(&s.bounds)
    }
}

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};

use crate::math::{Pose, Real};

/// A sink for a planner's progress lines (`cage plan -v`).
pub type ProgressFn = Arc<dyn Fn(&str) + Send + Sync>;

/// When a planner stops: after `max_expansions`, after `time_limit`, or when `cancel` is set
/// (e.g. from a Ctrl-C handler on another thread). Whichever comes first. `progress`, when
/// set, receives a line at each phase of the search and at most every 0.2 s in between.
#[derive(Clone)]
pub struct Termination {
    pub max_expansions: Option<usize>,
    pub time_limit: Option<Duration>,
    pub cancel: Arc<AtomicBool>,
    pub progress: Option<ProgressFn>,
    started: Instant,
}

impl std::fmt::Debug for Termination {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Termination")
            .field("max_expansions", &self.max_expansions)
            .field("time_limit", &self.time_limit)
            .field("cancel", &self.cancel)
            .field("progress", &self.progress.is_some())
            .finish()
    }
}

impl Termination {
    pub fn new(max_expansions: Option<usize>, time_limit: Option<Duration>) -> Self {
        Termination {
            max_expansions,
            time_limit,
            cancel: Arc::new(AtomicBool::new(false)),
            progress: None,
            started: Instant::now(),
        }
    }

    /// Restarts the clock (call when planning begins).
    pub fn start(&mut self) {
        self.started = Instant::now();
    }

    /// Why to stop now, if at all, given the expansions done so far.
    pub fn reached(&self, expansions: usize) -> Option<StopReason> {
        if self.cancel.load(Ordering::Relaxed) {
            return Some(StopReason::Cancelled);
        }
        if self.max_expansions.is_some_and(|m| expansions >= m) {
            return Some(StopReason::Expansions);
        }
        if self.time_limit.is_some_and(|t| self.started.elapsed() >= t) {
            return Some(StopReason::Time);
        }
        None
    }
}

/// Which termination condition fired.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    Expansions,
    Time,
    Cancelled,
}

/// A planner's outcome. Failing to find a plan is a status with a reason, not an error.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum PlanStatus {
    Solved,
    NoSolution {
        reason: String,
    },
    Timeout {
        reason: String,
    },
    InvalidStart {
        reason: String,
    },
    /// The task itself cannot be done: the object runs into an obstacle along its path.
    InvalidTask {
        reason: String,
    },
}

impl PlanStatus {
    pub fn is_solved(&self) -> bool {
        matches!(self, PlanStatus::Solved)
    }

    /// "solved", "no_solution", "timeout", "invalid_start" or "invalid_task" (as in plan files).
    pub fn name(&self) -> &'static str {
        match self {
            PlanStatus::Solved => "solved",
            PlanStatus::NoSolution { .. } => "no_solution",
            PlanStatus::Timeout { .. } => "timeout",
            PlanStatus::InvalidStart { .. } => "invalid_start",
            PlanStatus::InvalidTask { .. } => "invalid_task",
        }
    }

    /// Why no plan was found ("" when solved).
    pub fn reason(&self) -> &str {
        match self {
            PlanStatus::Solved => "",
            PlanStatus::NoSolution { reason }
            | PlanStatus::Timeout { reason }
            | PlanStatus::InvalidStart { reason }
            | PlanStatus::InvalidTask { reason } => reason,
        }
    }
}

/// Counters of one planning run.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PlanStats {
    pub expansions: usize,
    pub ik_calls: usize,
    pub collision_checks: usize,
    pub seconds: Real,
}

/// One step of a plan: the object at `rho`, the arm at `q`, the hand at grasp `grasp` of the
/// grasp set (T_rho · g_grasp = FK(q)).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Step {
    pub rho: Vec<Real>,
    pub q: Vec<Real>,
    pub grasp: usize,
}

/// A plan: the steps start to goal, with the base pose it was planned for.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// The scene (problem) it was planned for, by name; empty in a file that does not say.
    pub scene: String,
    /// [`Problem::fingerprint`] of what it was planned for, as its file records it (empty:
    /// not recorded; [`Plan::save`] writes the problem's).
    pub fingerprint: String,
    pub status: PlanStatus,
    pub steps: Vec<Step>,
    /// Pose of the robot's base link in the world.
    pub base: Pose,
    pub joint_names: Vec<String>,
    pub planner: String,
    pub seed: u64,
    pub stats: PlanStats,
}

impl Plan {
    /// Number of times the grasp changes along the plan.
    pub fn grasp_switches(&self) -> usize {
        self.steps
            .windows(2)
            .filter(|w| w[0].grasp != w[1].grasp)
            .count()
    }
}
