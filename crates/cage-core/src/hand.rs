//! The hand's shapes: the caging preshape the planners hold, the open hand that approaches
//! and leaves, and the openings between them (0 = the preshape, 1 = open).
//!
//! Entry points: [`Hand::new`] (from the robot as loaded at its preshape, with the open
//! shape given or derived by [`Hand::derive_open`]), [`Hand::values`] (joint values at an
//! opening), [`Hand::sweep`] (the openings a hand motion is checked at), [`Hand::offsets`]
//! (the hand links' poses in the tip frame at an opening), [`back_off_directions`] (the
//! directions a hand backs off a grasp along, in the order tried).
//!
//! The hand joints are the robot's frozen movable joints that move a hand link and mimic no
//! other joint (the Barrett hand's spread and three finger joints; the distal joints and the
//! second spread follow them). A joint left out of `open_preshape` opens to the limit that
//! moves the geometry it carries farthest from the approach axis (tip z): the sum over its
//! links' collision shapes of their centres' distance from that axis, at each limit with
//! the other hand joints at the preshape. The limit that adds more than
//! [`OPENS_BY`] to that sum opens the joint; a joint neither limit opens (the Barrett
//! spread, which turns fingers about an axis parallel to the approach) stays at the
//! preshape.

use std::collections::HashMap;

use serde::Serialize;

use crate::error::{Error, Result};
use crate::math::{Pose, Real};
use crate::model::RobotModel;

/// How much (m, summed over a joint's shapes) a limit must move the hand's geometry away
/// from the approach axis to count as opening the hand.
pub const OPENS_BY: Real = 1e-3;

/// The openings a straight line onto or off a grasp is tried with, in order: open, then
/// less and less open (a hand that opens wider than the space around the handle).
pub const OPENINGS: [Real; 4] = [1.0, 0.75, 0.5, 0.25];

/// Largest change of a revolute hand joint (rad) and of a prismatic one (m) between two
/// checked shapes of a hand motion.
pub const SWEEP_STEP: (Real, Real) = (0.01, 0.001);

/// How a hand joint's open value was decided.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum OpenFrom {
    /// `[robot] open_preshape` gives it.
    Given,
    /// The joint's lower limit opens the hand.
    Lower,
    /// The joint's upper limit opens the hand.
    Upper,
    /// Neither limit opens the hand: it stays at the preshape.
    Kept,
}

impl OpenFrom {
    /// As the files and messages name it: `given`, `lower`, `upper` or `kept`.
    pub fn name(self) -> &'static str {
        match self {
            OpenFrom::Given => "given",
            OpenFrom::Lower => "lower",
            OpenFrom::Upper => "upper",
            OpenFrom::Kept => "kept",
        }
    }
}

/// The hand's joints, its caging preshape and its open shape.
#[derive(Debug, Clone)]
pub struct Hand {
    /// The hand joints, in the robot's link order.
    pub joints: Vec<String>,
    /// Their values at the caging preshape (as the robot was loaded).
    pub preshape: Vec<Real>,
    /// Their values with the hand open.
    pub open: Vec<Real>,
    /// How each open value was decided.
    pub open_from: Vec<OpenFrom>,
    /// Whether each joint is prismatic (m) rather than revolute (rad).
    pub prismatic: Vec<bool>,
    /// Velocity limit of each joint (rad/s or m/s; the URDF's, else 1 rad/s or 0.05 m/s).
    pub velocity: Vec<Real>,
    /// The hand links' poses in the tip frame at each opening of [`Hand::grid`].
    grid: Vec<Vec<Pose>>,
}

impl Hand {
    /// The hand of `robot` (loaded at its preshape) with its open shape: `open` gives some
    /// or all hand joints (the rest are derived, see the module doc). `what` names the open
    /// values in errors (`[robot] open_preshape`). Refuses a name that is not a hand joint
    /// and a value outside the joint's limits.
    pub fn new(robot: &RobotModel, open: &HashMap<String, Real>, what: &str) -> Result<Hand> {
        let tree = &robot.tree;
        let frozen: Vec<_> = tree
            .frozen_joints
            .iter()
            .filter(|j| j.mimic.is_none() && robot.hand.contains(&j.link))
            .collect();
        let joints: Vec<String> = frozen.iter().map(|j| j.name.clone()).collect();
        for (name, v) in open {
            let Some(j) = frozen.iter().find(|j| &j.name == name) else {
                let message = if tree.frozen_joint(name).is_some() {
                    "mimics another joint or moves no hand link; name a hand joint".to_string()
                } else if tree.joint_names().contains(name) {
                    "is planned (in the arm chain); the open shape names hand joints only"
                        .to_string()
                } else {
                    "is not a joint of the robot".to_string()
                };
                return Err(Error::Model {
                    file: tree.source.clone(),
                    element: "hand joint",
                    name: format!("{what}.{name}"),
                    message: format!("{message} (hand joints: {joints:?})"),
                });
            };
            if !v.is_finite() || *v < j.lower - 1e-9 || *v > j.upper + 1e-9 {
                return Err(Error::OutOfRange {
                    file: tree.source.clone(),
                    element: format!("{what}.{name}"),
                    value: *v,
                    lower: j.lower,
                    upper: j.upper,
                });
            }
        }
        let preshape: Vec<Real> = joints
            .iter()
            .map(|n| tree.frozen_value(n).unwrap_or(0.0))
            .collect();
        let mut hand = Hand {
            prismatic: frozen.iter().map(|j| j.prismatic).collect(),
            velocity: frozen
                .iter()
                .map(|j| j.velocity.unwrap_or(if j.prismatic { 0.05 } else { 1.0 }))
                .collect(),
            open: preshape.clone(),
            open_from: vec![OpenFrom::Kept; joints.len()],
            preshape,
            joints,
            grid: Vec::new(),
        };
        for (k, name) in hand.joints.clone().iter().enumerate() {
            if let Some(v) = open.get(name) {
                hand.open[k] = *v;
                hand.open_from[k] = OpenFrom::Given;
            } else {
                let (v, from) = hand.derive_open(robot, k)?;
                hand.open[k] = v;
                hand.open_from[k] = from;
            }
        }
        let n = hand.steps(0.0, 1.0);
        hand.grid = (0..=n)
            .map(|i| hand.offsets_of(robot, i as Real / n.max(1) as Real))
            .collect::<Result<_>>()?;
        Ok(hand)
    }

    /// The open value of hand joint `k` when none is given, and how it was decided: the
    /// limit that moves the geometry below the joint farthest from the approach axis, or
    /// the preshape when neither limit moves it [`OPENS_BY`] farther.
    pub fn derive_open(&self, robot: &RobotModel, k: usize) -> Result<(Real, OpenFrom)> {
        let tree = &robot.tree;
        let j = tree
            .frozen_joint(&self.joints[k])
            .expect("a hand joint is frozen");
        let below: Vec<usize> = robot
            .hand
            .iter()
            .enumerate()
            .filter(|(_, l)| tree.is_ancestor(j.link, **l))
            .map(|(i, _)| i)
            .collect();
        let spread = |v: Real| -> Result<Real> {
            let mut values = self.map(&self.preshape);
            values.insert(self.joints[k].clone(), v);
            let r = robot.with_hand(&values, "the open shape")?;
            Ok(below
                .iter()
                .map(|&i| {
                    let link = &tree.links[robot.hand[i]];
                    link.colliders
                        .iter()
                        .map(|c| {
                            let p = r.hand_offsets[i] * c.local_aabb.center();
                            p.x.hypot(p.y)
                        })
                        .sum::<Real>()
                })
                .sum())
        };
        let now = spread(self.preshape[k])?;
        let (lo, hi) = (spread(j.lower)?, spread(j.upper)?);
        Ok(if lo.max(hi) - now <= OPENS_BY {
            (self.preshape[k], OpenFrom::Kept)
        } else if lo >= hi {
            (j.lower, OpenFrom::Lower)
        } else {
            (j.upper, OpenFrom::Upper)
        })
    }

    /// Whether the hand has joints that open (an open shape other than the preshape).
    pub fn opens(&self) -> bool {
        self.open.iter().zip(&self.preshape).any(|(a, b)| a != b)
    }

    /// The hand joints' values at `opening` (0: the preshape, 1: open), in [`Hand::joints`]
    /// order.
    pub fn values(&self, opening: Real) -> Vec<Real> {
        self.preshape
            .iter()
            .zip(&self.open)
            .map(|(p, o)| p + opening * (o - p))
            .collect()
    }

    /// The values by joint name.
    pub fn map(&self, values: &[Real]) -> HashMap<String, Real> {
        self.joints
            .iter()
            .cloned()
            .zip(values.iter().copied())
            .collect()
    }

    /// The number of steps of a hand motion from opening `a` to `b` that keeps every joint's
    /// change per step within [`SWEEP_STEP`].
    pub fn steps(&self, a: Real, b: Real) -> usize {
        (0..self.joints.len())
            .map(|k| {
                let d = ((self.open[k] - self.preshape[k]) * (b - a)).abs();
                let step = if self.prismatic[k] {
                    SWEEP_STEP.1
                } else {
                    SWEEP_STEP.0
                };
                (d / step).ceil() as usize
            })
            .max()
            .unwrap_or(0)
    }

    /// The openings a hand motion from `a` to `b` is checked at, both ends included.
    pub fn sweep(&self, a: Real, b: Real) -> Vec<Real> {
        let n = self.steps(a, b).max(1);
        (0..=n)
            .map(|i| a + (b - a) * i as Real / n as Real)
            .collect()
    }

    /// The hand links' poses in the tip frame (the order of `robot.hand`) at `opening`,
    /// computed for this opening.
    fn offsets_of(&self, robot: &RobotModel, opening: Real) -> Result<Vec<Pose>> {
        let values = self.map(&self.values(opening));
        Ok(robot.with_hand(&values, "the hand's shape")?.hand_offsets)
    }

    /// The hand links' poses in the tip frame at `opening`: from the grid computed when the
    /// hand was made when `opening` is one of its points (every opening of a sweep from 0
    /// to 1 is), else computed now.
    pub fn offsets(&self, robot: &RobotModel, opening: Real) -> Result<Vec<Pose>> {
        let n = self.grid.len().saturating_sub(1);
        let i = (opening * n as Real).round();
        if n > 0 && (opening * n as Real - i).abs() < 1e-9 && (0.0..=n as Real).contains(&i) {
            return Ok(self.grid[i as usize].clone());
        }
        self.offsets_of(robot, opening)
    }
}

/// Directions (in the tip frame) the hand backs off a grasp along, in the order tried: out
/// along the approach axis first, then the 25 other directions of the cube's faces, edges
/// and corners, the ones leaning out of the palm first (a hand whose fingers wrap the
/// handle may slide off its end, or lift off it; an arm near a joint limit may need to).
/// `first` (tip frame), when given, is tried before all of them.
pub fn back_off_directions(first: Option<[Real; 3]>) -> Vec<[Real; 3]> {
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
    if let Some(f) = first {
        dirs.insert(0, f);
    }
    dirs
}

#[cfg(test)]
mod tests {
    use super::OpenFrom;

    #[test]
    fn names_are_the_serialized_names() {
        for f in [
            OpenFrom::Given,
            OpenFrom::Lower,
            OpenFrom::Upper,
            OpenFrom::Kept,
        ] {
            assert_eq!(serde_json::to_value(f).unwrap(), f.name());
        }
    }
}
