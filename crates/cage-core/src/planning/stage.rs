//! The stages of a multi-stage task (the paper's Fig. 8: open the cabinet, put a cup in,
//! close it, go home) and their static check.
//!
//! Entry points: [`Stage`] (a name and a [`StageKind`]: `open` / `close` the object to a
//! value while caging its handle, `move` to a [`Target`], `carry` an item to a pose,
//! `release` it), [`Stage::open`] and the other constructors, [`check_stages`] (every stage
//! against the problem and the state the stages before it leave: errors name the stage and
//! the field, before anything is planned).

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::math::{Pose, Real};
use crate::problem::Problem;

/// Where a `move` stage takes the arm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Target {
    /// The home configuration.
    Home,
    /// This arm configuration.
    Joints(Vec<Real>),
    /// A collision-free configuration with the tip at this world pose (the one nearest the
    /// arm's configuration among those IK finds).
    Tip(#[serde(with = "crate::math::pose_serde")] Pose),
}

/// What a stage does.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StageKind {
    /// Cage the handle and move the object to these joint values (reach the handle by a
    /// free motion and the straight approach first; let go by the straight retreat when a
    /// stage follows).
    Open { to: Vec<Real> },
    /// As `open`; named for what it does.
    Close { to: Vec<Real> },
    /// Free motion (carrying the held item, if any).
    Move { to: Target },
    /// Pick the item up where it rests (free motion, straight approach), lift it off
    /// (straight), carry it (free motion) and put it at `to` (straight): the item's frame
    /// at this world pose, still held.
    Carry {
        item: String,
        #[serde(with = "crate::math::pose_serde")]
        to: Pose,
    },
    /// Let go of the held item where it is (the straight retreat off it); it rests there.
    Release,
}

impl StageKind {
    /// Whether the stage cages the handle (`open`, `close`): only those need a grasp set.
    pub fn cages(&self) -> bool {
        matches!(self, StageKind::Open { .. } | StageKind::Close { .. })
    }

    /// `open`, `close`, `move`, `carry` or `release`.
    pub fn label(&self) -> &'static str {
        match self {
            StageKind::Open { .. } => "open",
            StageKind::Close { .. } => "close",
            StageKind::Move { .. } => "move",
            StageKind::Carry { .. } => "carry",
            StageKind::Release => "release",
        }
    }

    /// The object's target of a caging stage.
    pub fn caging_target(&self) -> Option<&[Real]> {
        match self {
            StageKind::Open { to } | StageKind::Close { to } => Some(to),
            _ => None,
        }
    }
}

/// One stage of a task.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Stage {
    /// Used in messages and trajectory files.
    pub name: String,
    #[serde(flatten)]
    pub kind: StageKind,
}

impl Stage {
    fn new(name: impl Into<String>, kind: StageKind) -> Stage {
        Stage {
            name: name.into(),
            kind,
        }
    }
    /// Open the object to `to`.
    pub fn open(to: Vec<Real>) -> Stage {
        Stage::new("open", StageKind::Open { to })
    }
    /// Close the object to `to`.
    pub fn close(to: Vec<Real>) -> Stage {
        Stage::new("close", StageKind::Close { to })
    }
    /// Move the arm.
    pub fn move_to(to: Target) -> Stage {
        Stage::new("move", StageKind::Move { to })
    }
    /// Carry the named item to the world pose `to`.
    pub fn carry(item: impl Into<String>, to: Pose) -> Stage {
        let item = item.into();
        Stage::new(format!("carry {item}"), StageKind::Carry { item, to })
    }
    /// Release the held item.
    pub fn release() -> Stage {
        Stage::new("release", StageKind::Release)
    }
    /// The same stage with another name.
    pub fn named(mut self, name: impl Into<String>) -> Stage {
        self.name = name.into();
        self
    }
}

/// Whether a task of these stages needs a grasp set: it has a caging stage, or no stages
/// at all (the scene's task: open the object to its goal). A task of only `move`, `carry`
/// and `release` needs none (use [`crate::grasp::GraspSet::none`]).
pub fn needs_grasps(stages: &[Stage]) -> bool {
    stages.is_empty() || stages.iter().any(|s| s.kind.cages())
}

/// Checks the stages in order against the problem, following what each leaves (the
/// object's value, the held item): a caging stage needs an empty hand and a target within
/// the object's limits that moves it; `carry` names a known item that is not in the hand,
/// with the hand empty; `release` needs a held item; a `move` target has the arm's length
/// and limits. Returns the index of the item each stage holds at its end (`None`: empty).
pub fn check_stages(problem: &Problem, stages: &[Stage]) -> Result<Vec<Option<usize>>> {
    let mut rho = problem.start.clone();
    let mut held: Option<usize> = None;
    let mut out = Vec::with_capacity(stages.len());
    let tree = &problem.robot.tree;
    for (k, st) in stages.iter().enumerate() {
        let what = format!("stages[{k}] `{}` ({})", st.name, st.kind.label());
        let bad = |message: String| Error::Invalid {
            what: what.clone(),
            message,
        };
        match &st.kind {
            StageKind::Open { to } | StageKind::Close { to } => {
                if let Some(i) = held {
                    return Err(bad(format!(
                        "the hand still holds `{}`; release it first",
                        problem.items[i].name
                    )));
                }
                problem.object.check_rho(to, &format!("{what}.to"))?;
                let moves = to
                    .iter()
                    .zip(&rho)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, Real::max);
                if moves < 1e-9 {
                    return Err(bad(format!(
                        "to = {} leaves the object where the stages before leave it",
                        crate::math::fmt_rho(to)
                    )));
                }
                rho = to.clone();
            }
            StageKind::Move { to } => match to {
                Target::Home => {}
                Target::Joints(q) => {
                    tree.check_q(q, &format!("{what}.to"))?;
                    if !tree.within_limits(q) {
                        return Err(bad(format!(
                            "to = {q:?} is outside the joint limits {:?}",
                            tree.limits()
                        )));
                    }
                }
                Target::Tip(p) => check_pose(p, &what)?,
            },
            StageKind::Carry { item, to } => {
                let i = problem
                    .items
                    .iter()
                    .position(|it| &it.name == item)
                    .ok_or_else(|| Error::UnknownName {
                        file: format!("{what}.item"),
                        kind: "item",
                        name: item.clone(),
                        known: problem.items.iter().map(|it| it.name.clone()).collect(),
                    })?;
                if let Some(h) = held {
                    return Err(bad(format!(
                        "the hand already holds `{}`; release it first",
                        problem.items[h].name
                    )));
                }
                check_pose(to, &what)?;
                held = Some(i);
            }
            StageKind::Release => {
                if held.is_none() {
                    return Err(bad("the hand holds nothing to release".into()));
                }
                held = None;
            }
        }
        out.push(held);
    }
    Ok(out)
}

fn check_pose(p: &Pose, what: &str) -> Result<()> {
    if p.to_homogeneous().iter().any(|v| !v.is_finite()) {
        return Err(Error::Invalid {
            what: format!("{what}.to"),
            message: "has a non-finite value".into(),
        });
    }
    Ok(())
}
