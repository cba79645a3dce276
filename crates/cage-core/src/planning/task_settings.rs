//! The whole task's settings ([`TaskSettings`]: the straight lines, smoothing, the items'
//! grips, and the free motions' [`MotionSettings`]), in a file of their own so that the
//! straight lines and the task planner both read them from below.

use serde::{Deserialize, Serialize};

use super::motion::MotionSettings;
use crate::error::{Result, check_range};
use crate::math::Real;

/// Settings of the whole task. Defaults in brackets.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TaskSettings {
    /// [0.08] Pre-grasp distance (m): the first grasp backed off along the hand's approach
    /// axis (tip z); the retreat backs off the last grasp as far; items are approached,
    /// lifted, placed and left as far.
    pub approach: Real,
    /// [0.005] Spacing of the straight lines (m of tip travel per IK solve).
    pub approach_step: Real,
    /// [0.2] Largest ‖Δq‖ between successive configurations of a straight line (rad): a
    /// larger jump means the arm would change branch, and the straight line fails.
    pub approach_joint_step: Real,
    /// [true] Smooth the caging plans (fewer grasp switches, see [`super::smooth`]).
    pub smooth: bool,
    /// [256] IK solutions kept for an item's grip at the pick and at the place (nearest
    /// the arm first); pairs of them are ranked by their joint distance.
    pub grip_solutions: usize,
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
            grip_solutions: 256,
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
        check_range(f, "grip_solutions", self.grip_solutions as Real, 1.0, 1e5)?;
        self.motion.validate()
    }
}
