//! Planner choice and settings: [`Bounds`] shared by every planner and the validator, one
//! settings struct per planner ([`DiscreteSettings`], [`RandomizedSettings`],
//! [`FixedSettings`]), all in [`PlannerSettings`] (the scene's `[planner]` section and its
//! sub-tables), and the [`PlanRequest`] that [`super::plan`] takes.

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

/// The bounds every planner and the validator share. Defaults in brackets.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Bounds {
    /// [0.2] ε1: bound on the grasp metric between successive world hand poses (Eq. 12).
    pub epsilon1: Real,
    /// [0.4] ε2: bound on ‖Δq‖ between successive arm configurations (Eq. 13).
    pub epsilon2: Real,
    /// [0.4] Quaternion weight of the grasp metric.
    pub rotation_weight: Real,
    /// [0.01] Largest joint (or object) change between collision checks along an edge.
    pub edge_resolution: Real,
}

impl Default for Bounds {
    fn default() -> Self {
        Bounds {
            epsilon1: 0.2,
            epsilon2: 0.4,
            rotation_weight: 0.4,
            edge_resolution: 0.01,
        }
    }
}

impl Bounds {
    /// Refuses out-of-range values, naming the allowed range.
    pub fn validate(&self) -> Result<()> {
        check("epsilon1", self.epsilon1, 1e-6, 10.0)?;
        check("epsilon2", self.epsilon2, 1e-6, 10.0)?;
        check("rotation_weight", self.rotation_weight, 0.0, 100.0)?;
        check("edge_resolution", self.edge_resolution, 1e-4, 0.5)
    }
}

fn check(name: &str, v: Real, lo: Real, hi: Real) -> Result<()> {
    crate::error::check_range("<planner settings>", name, v, lo, hi)
}

/// Settings of the discrete planner (paper Algorithm 1), `[planner.discrete]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DiscreteSettings {
    /// [32] IK solutions tried as roots per contact grasp, clearest of the limits first, then
    /// each the farthest from those before it.
    pub max_roots: usize,
    /// [12] Candidate grasps tried per search node, nearest first.
    pub max_children: usize,
    /// [true] Search forward from the start too: after the backward search's first 300
    /// expansions, the two directions take turns (the forward one half as long, each turn
    /// twice as long as the one before); the forward search starts from the IK solutions
    /// of every grasp at the start and ends at a contact grasp at the goal. Either
    /// direction's path is a plan; the search fails when the backward one is exhausted.
    /// Where the start is the easy end, this finds plans the backward search takes seconds
    /// for in tens of milliseconds (WAM-easy, see docs/decisions.md). false: backward only
    /// (the paper's Algorithm 1).
    pub forward: bool,
}

impl Default for DiscreteSettings {
    fn default() -> Self {
        DiscreteSettings {
            max_roots: 32,
            max_children: 12,
            forward: true,
        }
    }
}

impl DiscreteSettings {
    pub fn validate(&self) -> Result<()> {
        check("discrete.max_roots", self.max_roots as Real, 1.0, 1e6)?;
        check("discrete.max_children", self.max_children as Real, 1.0, 1e6)
    }
}

/// Settings of the fixed-grasp baseline, `[planner.fixed]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FixedSettings {
    /// [0.2] Bound on ‖Δq‖ between successive steps: the rigid grasp's own ε2 (the
    /// reference implementation's), used instead of the shared one.
    pub epsilon2: Real,
    /// [32] IK solutions tried as roots per grasp.
    pub max_roots: usize,
}

impl Default for FixedSettings {
    fn default() -> Self {
        FixedSettings {
            epsilon2: 0.2,
            max_roots: 32,
        }
    }
}

impl FixedSettings {
    pub fn validate(&self) -> Result<()> {
        check("fixed.epsilon2", self.epsilon2, 1e-6, 10.0)?;
        check("fixed.max_roots", self.max_roots as Real, 1.0, 1e6)
    }
}

/// Settings of Randomized A* (paper Algorithm 2), `[planner.randomized]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RandomizedSettings {
    /// [0.04] r: object moves are drawn from {−2r, −r, +r, +2r} per joint.
    pub move_radius: Real,
    /// [3] Random moves drawn per sample, the one nearest the goal kept.
    pub moves: usize,
    /// [100] w in f = g + w·h.
    pub heuristic_weight: Real,
    /// [5] Children sampled per expanded node.
    pub children: usize,
    /// [2] Sampling attempts per child.
    pub child_tries: usize,
    /// [16] Grasps nearest the current hand pose that a sample draws from (without
    /// replacement); 0 draws from the whole set.
    pub grasp_pool: usize,
    /// [0.05] A child closer than this (state distance) to a kept node is a duplicate.
    pub duplicate_radius: Real,
    /// [0.25] Redundant arms with a closed form: how often a sample first tries a
    /// self-motion step (the object still, the free joint moved) instead of an object move.
    pub self_motion: Real,
    /// [8] Start states (grasps with IK at the start) seeded into the open list.
    pub start_states: usize,
    /// [10] Expansions without the object getting closer to its start after which the
    /// search abandons its tree and starts a new one from new roots (the first of them the
    /// farthest from the roots of the trees that stalled), allowed twice as many expansions
    /// each time; 0: never. Small on purpose: a tree that stops gaining has mostly met a joint
    /// limit on its root's branch, and another branch costs less than a search around the
    /// dead end (WAM-easy over 60 planner seeds: median 696 expansions with 300, 47 with
    /// 10; see docs/decisions.md).
    pub stall_expansions: usize,
    /// [2000] Expansions without the object getting closer to its start, and at least as
    /// many as the search had made when it last did, after which the search stops (status
    /// timeout, the reason saying it stalled); 0: never. Over 2,000 placements it cut the
    /// Puma's randomized sweep from 53.6 to 18.7 CPU s and cost at most 3 successes per
    /// scene (docs/decisions.md).
    pub patience: usize,
    /// [0: never] Stalled trees in a row, each getting the object no closer to its start
    /// than the trees before it, after which the search stops (status timeout, the reason
    /// saying so) instead of running on to a limit. Off by default: on WAM-easy, stopping
    /// after one such tree cost 9% of the successes of 600 placements.
    pub stall_trees: usize,
    /// [none: all 1] Joint weights of the arm's edge cost.
    pub joint_weights: Option<Vec<Real>>,
}

impl Default for RandomizedSettings {
    fn default() -> Self {
        RandomizedSettings {
            move_radius: 0.04,
            moves: 3,
            heuristic_weight: 100.0,
            children: 5,
            child_tries: 2,
            grasp_pool: 16,
            duplicate_radius: 0.05,
            self_motion: 0.25,
            start_states: 8,
            stall_expansions: 10,
            patience: 2000,
            stall_trees: 0,
            joint_weights: None,
        }
    }
}

impl RandomizedSettings {
    pub fn validate(&self, dof: usize) -> Result<()> {
        check("randomized.move_radius", self.move_radius, 1e-4, 1.0)?;
        check("randomized.moves", self.moves as Real, 1.0, 1000.0)?;
        check(
            "randomized.heuristic_weight",
            self.heuristic_weight,
            0.0,
            1e9,
        )?;
        check("randomized.children", self.children as Real, 1.0, 1000.0)?;
        check(
            "randomized.child_tries",
            self.child_tries as Real,
            1.0,
            1000.0,
        )?;
        check("randomized.grasp_pool", self.grasp_pool as Real, 0.0, 1e9)?;
        check(
            "randomized.duplicate_radius",
            self.duplicate_radius,
            0.0,
            10.0,
        )?;
        check("randomized.self_motion", self.self_motion, 0.0, 1.0)?;
        check(
            "randomized.start_states",
            self.start_states as Real,
            1.0,
            1e6,
        )?;
        check(
            "randomized.stall_expansions",
            self.stall_expansions as Real,
            0.0,
            1e9,
        )?;
        check("randomized.stall_trees", self.stall_trees as Real, 0.0, 1e9)?;
        check("randomized.patience", self.patience as Real, 0.0, 1e12)?;
        if let Some(w) = &self.joint_weights {
            if w.len() != dof {
                return Err(Error::Invalid {
                    what: "planner.randomized.joint_weights".into(),
                    message: format!("has {} values; the robot has {dof} planned joints", w.len()),
                });
            }
            for &x in w {
                check("randomized.joint_weights", x, 0.0, 1e6)?;
            }
        }
        Ok(())
    }
}

/// Everything the planners are configured with: the scene's `[planner]` section and its
/// `[planner.discrete]`, `[planner.randomized]`, `[planner.fixed]` tables. Defaults in
/// brackets; the reference implementation's values where it had one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(from = "PlannerSection", into = "PlannerSection")]
pub struct PlannerSettings {
    /// [discrete] The planner `cage plan` runs when none is named.
    pub planner: PlannerKind,
    /// [5.0] Time limit of one planning run (s; 0: none).
    pub time_limit: Real,
    /// [none] Limit on expanded search nodes.
    pub max_expansions: Option<usize>,
    /// [0.3] Joints closer than this to a limit (rad) make an IK solution a later choice.
    pub limit_band: Real,
    /// [0.1] Redundant arms: besides the nearest IK solution, the free joint moved by ± this
    /// much (rad; 0: only the nearest), and the radius of null-space samples.
    pub null_step: Real,
    /// ε1, ε2, the grasp metric's weight, the edge resolution (keys of `[planner]` itself).
    pub bounds: Bounds,
    pub discrete: DiscreteSettings,
    pub randomized: RandomizedSettings,
    pub fixed: FixedSettings,
}

impl Default for PlannerSettings {
    fn default() -> Self {
        PlannerSection::default().into()
    }
}

/// `[planner]` as written: the bounds are keys of the section itself (serde cannot flatten
/// a struct and refuse unknown keys at once).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct PlannerSection {
    planner: PlannerKind,
    time_limit: Real,
    max_expansions: Option<usize>,
    limit_band: Real,
    null_step: Real,
    epsilon1: Real,
    epsilon2: Real,
    rotation_weight: Real,
    edge_resolution: Real,
    discrete: DiscreteSettings,
    randomized: RandomizedSettings,
    fixed: FixedSettings,
}

impl Default for PlannerSection {
    fn default() -> Self {
        let b = Bounds::default();
        PlannerSection {
            planner: PlannerKind::Discrete,
            time_limit: 5.0,
            max_expansions: None,
            limit_band: 0.3,
            null_step: 0.1,
            epsilon1: b.epsilon1,
            epsilon2: b.epsilon2,
            rotation_weight: b.rotation_weight,
            edge_resolution: b.edge_resolution,
            discrete: DiscreteSettings::default(),
            randomized: RandomizedSettings::default(),
            fixed: FixedSettings::default(),
        }
    }
}

impl From<PlannerSection> for PlannerSettings {
    fn from(s: PlannerSection) -> Self {
        PlannerSettings {
            planner: s.planner,
            time_limit: s.time_limit,
            max_expansions: s.max_expansions,
            limit_band: s.limit_band,
            null_step: s.null_step,
            bounds: Bounds {
                epsilon1: s.epsilon1,
                epsilon2: s.epsilon2,
                rotation_weight: s.rotation_weight,
                edge_resolution: s.edge_resolution,
            },
            discrete: s.discrete,
            randomized: s.randomized,
            fixed: s.fixed,
        }
    }
}

impl From<PlannerSettings> for PlannerSection {
    fn from(s: PlannerSettings) -> Self {
        PlannerSection {
            planner: s.planner,
            time_limit: s.time_limit,
            max_expansions: s.max_expansions,
            limit_band: s.limit_band,
            null_step: s.null_step,
            epsilon1: s.bounds.epsilon1,
            epsilon2: s.bounds.epsilon2,
            rotation_weight: s.bounds.rotation_weight,
            edge_resolution: s.bounds.edge_resolution,
            discrete: s.discrete,
            randomized: s.randomized,
            fixed: s.fixed,
        }
    }
}

/// `[planner]` keys of format 1 that moved, with their new place.
pub const MOVED_KEYS: [(&str, &str); 13] = [
    (
        "max_roots",
        "[planner.discrete] max_roots (and [planner.fixed] max_roots)",
    ),
    ("max_children", "[planner.discrete] max_children"),
    ("fixed_epsilon2", "[planner.fixed] epsilon2"),
    ("move_radius", "[planner.randomized] move_radius"),
    ("moves", "[planner.randomized] moves"),
    ("heuristic_weight", "[planner.randomized] heuristic_weight"),
    ("children", "[planner.randomized] children"),
    ("child_tries", "[planner.randomized] child_tries"),
    ("grasp_pool", "[planner.randomized] grasp_pool"),
    ("duplicate_radius", "[planner.randomized] duplicate_radius"),
    ("self_motion", "[planner.randomized] self_motion"),
    ("start_states", "[planner.randomized] start_states"),
    ("joint_weights", "[planner.randomized] joint_weights"),
];

impl PlannerSettings {
    /// Refuses out-of-range values, naming the allowed range.
    pub fn validate(&self, dof: usize) -> Result<()> {
        check("time_limit", self.time_limit, 0.0, 1e6)?;
        check("limit_band", self.limit_band, 0.0, 3.2)?;
        check("null_step", self.null_step, 0.0, 1.0)?;
        if let Some(m) = self.max_expansions {
            check("max_expansions", m as Real, 1.0, 1e12)?;
        }
        self.bounds.validate()?;
        self.discrete.validate()?;
        self.randomized.validate(dof)?;
        self.fixed.validate()
    }

    /// The time limit as a duration (`None` when 0: no limit).
    pub fn time_limit(&self) -> Option<Duration> {
        (self.time_limit > 0.0).then(|| Duration::from_secs_f64(self.time_limit))
    }

    /// ε2 of a planner: the fixed baseline's own, the shared bound for the others.
    pub fn epsilon2(&self, planner: PlannerKind) -> Real {
        match planner {
            PlannerKind::Fixed => self.fixed.epsilon2,
            _ => self.bounds.epsilon2,
        }
    }
}

/// One planning run: which planner, where the robot stands, the seed, the settings.
#[derive(Debug, Clone)]
pub struct PlanRequest {
    pub planner: PlannerKind,
    /// The base link's world pose; `None`: the problem's.
    pub base: Option<Pose>,
    pub seed: u64,
    pub settings: PlannerSettings,
}

impl PlanRequest {
    /// A request for `planner` with the given settings, at the problem's base, seed 0.
    pub fn new(planner: PlannerKind, settings: &PlannerSettings) -> Self {
        PlanRequest {
            planner,
            base: None,
            seed: 0,
            settings: settings.clone(),
        }
    }

    /// The time limit as a duration (`None` when 0: no limit).
    pub fn time_limit(&self) -> Option<Duration> {
        self.settings.time_limit()
    }
}
