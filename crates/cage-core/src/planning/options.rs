//! Planner choice and options (the scene's `[planner]` section), and the request that
//! [`super::plan`] takes.

use std::time::Duration;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::math::{Pose, Real};

/// Which planner to run.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default, Serialize, Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum PlannerKind {
    /// Paper Algorithm 1: the object path at a fixed step, depth-first search backward from
    /// the contact grasps at the goal.
    #[default]
    Discrete,
    /// Paper Algorithm 2: Randomized A* over (object, arm) states.
    Randomized,
    /// The baseline: one contact grasp held rigidly in the task frame for the whole path.
    Fixed,
}

impl PlannerKind {
    pub const ALL: [PlannerKind; 3] = [
        PlannerKind::Discrete,
        PlannerKind::Randomized,
        PlannerKind::Fixed,
    ];

    pub fn name(self) -> &'static str {
        match self {
            PlannerKind::Discrete => "discrete",
            PlannerKind::Randomized => "randomized",
            PlannerKind::Fixed => "fixed",
        }
    }

    /// Parses "discrete", "randomized" (or "astar") or "fixed".
    pub fn parse(s: &str) -> Result<Self> {
        match s.trim().to_ascii_lowercase().as_str() {
            "discrete" => Ok(PlannerKind::Discrete),
            "randomized" | "astar" | "randomized_astar" => Ok(PlannerKind::Randomized),
            "fixed" => Ok(PlannerKind::Fixed),
            other => Err(Error::Invalid {
                what: "planner".into(),
                message: format!("`{other}` is not a planner; use discrete, randomized or fixed"),
            }),
        }
    }
}

impl std::fmt::Display for PlannerKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Options of the planners. Defaults in brackets; the reference implementation's values
/// where it had one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlannerOptions {
    /// [discrete] The planner `cage plan` runs when none is named.
    pub planner: PlannerKind,
    /// [5.0] Time limit of one planning run (s).
    pub time_limit: Real,
    /// [none] Limit on expanded search nodes (all planners).
    pub max_expansions: Option<usize>,
    /// [0.2] ε1: bound on the grasp metric between successive world hand poses (Eq. 12).
    pub epsilon1: Real,
    /// [0.4] ε2: bound on ‖Δq‖ between successive arm configurations (Eq. 13).
    pub epsilon2: Real,
    /// [0.4] Quaternion weight of the grasp metric.
    pub rotation_weight: Real,
    /// [0.01] Largest joint (or object) change between collision checks along an edge.
    pub edge_resolution: Real,
    /// [0.3] Joints closer than this to a limit (rad) make an IK solution a later choice.
    pub limit_band: Real,
    /// [32] Discrete and fixed: IK solutions tried as roots per grasp, best clearance first.
    pub max_roots: usize,
    /// [12] Discrete: candidate grasps tried per search node, nearest first.
    pub max_children: usize,
    /// [0.1] Redundant arms, discrete and fixed: besides the nearest IK solution, try the free
    /// joint moved by ± this much (rad; 0: only the nearest).
    pub null_step: Real,
    /// [0.2] Fixed baseline: bound on ‖Δq‖ between successive steps (the reference's).
    pub fixed_epsilon2: Real,
    /// [0.04] Randomized: r, object moves are drawn from {−2r, −r, +r, +2r} per joint.
    pub move_radius: Real,
    /// [3] Randomized: random moves drawn per sample, the one nearest the goal kept.
    pub moves: usize,
    /// [100] Randomized: w in f = g + w·h.
    pub heuristic_weight: Real,
    /// [5] Randomized: children sampled per expanded node.
    pub children: usize,
    /// [2] Randomized: sampling attempts per child.
    pub child_tries: usize,
    /// [16] Randomized: grasps nearest the current hand pose that a sample draws from
    /// (without replacement); 0 draws from the whole set.
    pub grasp_pool: usize,
    /// [0.05] Randomized: a child closer than this (state distance) to a kept node is a
    /// duplicate.
    pub duplicate_radius: Real,
    /// [0.25] Randomized, redundant arms with a closed form: how often a sample first tries a self-motion step
    /// (the object still, the free joint moved) instead of an object move.
    pub self_motion: Real,
    /// [8] Randomized: start states (grasps with IK at the start) seeded into the open list.
    pub start_states: usize,
    /// [none: all 1] Randomized: joint weights of the arm's edge cost.
    pub joint_weights: Option<Vec<Real>>,
}

impl Default for PlannerOptions {
    fn default() -> Self {
        PlannerOptions {
            planner: PlannerKind::Discrete,
            time_limit: 5.0,
            max_expansions: None,
            epsilon1: 0.2,
            epsilon2: 0.4,
            rotation_weight: 0.4,
            edge_resolution: 0.01,
            limit_band: 0.3,
            max_roots: 32,
            max_children: 12,
            null_step: 0.1,
            fixed_epsilon2: 0.2,
            move_radius: 0.04,
            moves: 3,
            heuristic_weight: 100.0,
            children: 5,
            child_tries: 2,
            grasp_pool: 16,
            duplicate_radius: 0.05,
            self_motion: 0.25,
            start_states: 8,
            joint_weights: None,
        }
    }
}

impl PlannerOptions {
    /// Refuses out-of-range values, naming the allowed range.
    pub fn validate(&self, dof: usize) -> Result<()> {
        let check = |name: &str, v: Real, lo: Real, hi: Real| {
            if v.is_finite() && v >= lo && v <= hi {
                Ok(())
            } else {
                Err(Error::OutOfRange {
                    file: "<planner options>".into(),
                    element: name.into(),
                    value: v,
                    lower: lo,
                    upper: hi,
                })
            }
        };
        check("time_limit", self.time_limit, 0.0, 1e6)?;
        check("epsilon1", self.epsilon1, 1e-6, 10.0)?;
        check("epsilon2", self.epsilon2, 1e-6, 10.0)?;
        check("rotation_weight", self.rotation_weight, 0.0, 100.0)?;
        check("edge_resolution", self.edge_resolution, 1e-4, 0.5)?;
        check("limit_band", self.limit_band, 0.0, 3.2)?;
        check("max_roots", self.max_roots as Real, 1.0, 1e6)?;
        check("max_children", self.max_children as Real, 1.0, 1e6)?;
        check("null_step", self.null_step, 0.0, 1.0)?;
        check("fixed_epsilon2", self.fixed_epsilon2, 1e-6, 10.0)?;
        check("move_radius", self.move_radius, 1e-4, 1.0)?;
        check("moves", self.moves as Real, 1.0, 1000.0)?;
        check("heuristic_weight", self.heuristic_weight, 0.0, 1e9)?;
        check("children", self.children as Real, 1.0, 1000.0)?;
        check("child_tries", self.child_tries as Real, 1.0, 1000.0)?;
        check("grasp_pool", self.grasp_pool as Real, 0.0, 1e9)?;
        check("duplicate_radius", self.duplicate_radius, 0.0, 10.0)?;
        check("self_motion", self.self_motion, 0.0, 1.0)?;
        check("start_states", self.start_states as Real, 1.0, 1e6)?;
        if let Some(w) = &self.joint_weights {
            if w.len() != dof {
                return Err(Error::Invalid {
                    what: "planner.joint_weights".into(),
                    message: format!("has {} values; the robot has {dof} planned joints", w.len()),
                });
            }
            for &x in w {
                check("joint_weights", x, 0.0, 1e6)?;
            }
        }
        Ok(())
    }
}

/// One planning run: which planner, where the robot stands, the seed, the options.
#[derive(Debug, Clone)]
pub struct PlanRequest {
    pub planner: PlannerKind,
    /// The base link's world pose; `None`: the scene's.
    pub base: Option<Pose>,
    pub seed: u64,
    pub options: PlannerOptions,
}

impl PlanRequest {
    /// A request for `planner` with the given options, at the scene's base, seed 0.
    pub fn new(planner: PlannerKind, options: &PlannerOptions) -> Self {
        PlanRequest {
            planner,
            base: None,
            seed: 0,
            options: options.clone(),
        }
    }

    /// The time limit as a duration (`None` when 0: no limit).
    pub fn time_limit(&self) -> Option<Duration> {
        (self.options.time_limit > 0.0).then(|| Duration::from_secs_f64(self.options.time_limit))
    }
}
