//! Straight Cartesian lines of the hand: onto and off a caging grasp or an item's grip,
//! each configuration solved near the one before and checked.
//!
//! Entry points (crate-internal): [`back_off`] (the first of a list of directions along
//! which the hand backs off a pose), [`back_off_directions`], [`Releases`] (the ways off a
//! caging step: the step itself, then nearby grasps of it; the hand opened at each, then
//! the line with the open hand) → [`Release`].

use super::Step;
use super::hand_motion::hand_motion;
use super::search::{Search, dist};
use super::task_settings::TaskSettings;
use crate::collision::Contacts;
use crate::grasp::GraspSet;
pub(crate) use crate::hand::back_off_directions;
use crate::math::{Pose, Real, pose_from_xyz_rpy};

/// The straight back-off from the hand at `tip` (the arm at `q_grasp`) in `s`'s world (the
/// hand at the opening it holds along the line): the first of `dirs` along which
/// [`straight_line`] works, every contact counted, or the reason the first direction
/// failed. Grasp first.
pub(crate) fn back_off(
    s: &mut Search<'_>,
    q_grasp: &[Real],
    rho: &[Real],
    tip: &Pose,
    settings: &TaskSettings,
    dirs: &[[Real; 3]],
) -> std::result::Result<Vec<Vec<Real>>, String> {
    let mut first_reason = None;
    // How far the other directions got: (no IK, a jump, a collision on the way, touching
    // at the far end).
    let mut counts = [0usize; 4];
    let before = std::mem::replace(&mut s.allow, Contacts::All);
    for &dir in dirs {
        match straight_line(s, q_grasp, rho, tip, dir, settings) {
            Ok(line) => {
                s.allow = before;
                return Ok(line);
            }
            Err(why) => {
                let k = if why.starts_with("no collision-free IK") {
                    0
                } else if why.starts_with("the arm would jump") {
                    1
                } else if why.starts_with("the hand collides") {
                    2
                } else {
                    3
                };
                counts[k] += 1;
                first_reason.get_or_insert(why);
            }
        }
    }
    s.allow = before;
    Err(format!(
        "{} (along the first direction; of all {} directions, {} found no collision-free IK solution on the way, {} would make the arm jump, {} collide between solutions, {} fail otherwise)",
        first_reason.unwrap_or_default(),
        dirs.len(),
        counts[0],
        counts[1],
        counts[2],
        counts[3]
    ))
}

/// The arm configurations along the straight line from the tip at `tip` (the arm at
/// `q_grasp`) moved by `settings.approach` along `dir` (tip frame), each solved near the one
/// before and checked in `s`'s world: within the joint step, free along the edge. The far
/// end starts or ends a free motion, which keeps the clearance from there; where the robot
/// does not keep it yet at `settings.approach`, the line goes on, up to twice as far, and
/// ends at the first point that keeps it (at `settings.approach` when none does: the free
/// motion then keeps what the far end keeps near it, [`super::motion_gap`]). Grasp first.
fn straight_line(
    s: &mut Search<'_>,
    q_grasp: &[Real],
    rho: &[Real],
    tip: &Pose,
    dir: [Real; 3],
    settings: &TaskSettings,
) -> std::result::Result<Vec<Vec<Real>>, String> {
    let distance = settings.approach;
    let n = (distance / settings.approach_step).ceil().max(1.0) as usize;
    let step = distance / n as Real;
    let mut out = vec![q_grasp.to_vec()];
    let mut q = vec![0.0; s.dof];
    for k in 1..=2 * n {
        let d = step * k as Real;
        let target = tip * pose_from_xyz_rpy([dir[0] * d, dir[1] * d, dir[2] * d], [0.0; 3]);
        let prev = out.last().expect("nonempty").clone();
        let why = if !s.ik_near(&target, rho, &prev, &mut q) {
            format!("no collision-free IK solution {d:.3} m back from the grasp")
        } else if dist(&prev, &q) > settings.approach_joint_step {
            format!(
                "the arm would jump {:.3} rad between {:.3} and {:.3} m back from the grasp",
                dist(&prev, &q),
                d - step,
                d
            )
        } else if !s.edge_free(&prev, rho, &q, rho) {
            format!(
                "the hand collides backing off between {:.3} and {:.3} m",
                d - step,
                d
            )
        } else {
            out.push(q.clone());
            if k >= n && s.keeps_clearance(&q, rho) {
                return Ok(out);
            }
            continue;
        };
        if k <= n {
            return Err(why);
        }
        break;
    }
    // No point keeps the clearance within twice the length: the line as long as asked.
    out.truncate(n + 1);
    Ok(out)
}

/// A way onto or off a caging step: the step itself or a regrasp step beside it, the hand's
/// motion there between the preshape and the opening it holds along the straight line, and
/// the line.
#[derive(Debug, Clone)]
pub(crate) struct Release {
    /// A nearby grasp the hand moves to first (the caller adds it to the caging plan).
    pub regrasp: Option<Step>,
    /// The hand's opening along the line (1: open).
    pub opening: Real,
    /// The openings the hand passes at the grasp, from the preshape (0) to `opening`.
    pub hand: Vec<Real>,
    /// The arm along the line, grasp first.
    pub line: Vec<Vec<Real>>,
}

/// The straight back-offs from a caging step (grasp first), in order: from the step itself,
/// then from each other grasp of a pool at the same object configuration that the arm
/// reaches within the bounds (nearest hand first) — a regrasp step, which the caller adds to
/// the caging plan. At each, the hand opens from the preshape to the opening of `open`'s
/// world (its motion checked) and the line is planned and checked in that world, every
/// contact counted. Computed one at a time ([`Releases::next`]), so that a caller who can
/// use the first pays for the first.
pub(crate) struct Releases {
    step: Step,
    /// (hand distance, grasp) of the other candidates, nearest first; `None` before the
    /// step itself was tried.
    others: Option<Vec<(Real, usize)>>,
    next: usize,
    /// Why the step itself could not back off.
    why: String,
}

impl Releases {
    pub fn new(step: &Step) -> Self {
        Releases {
            step: step.clone(),
            others: None,
            next: 0,
            why: String::new(),
        }
    }

    /// The hand opened at `q` and the line off `hand` from there, or why not.
    fn off(
        s: &Search<'_>,
        open: &mut Search<'_>,
        opening: Real,
        q: &[Real],
        rho: &[Real],
        hand: &Pose,
        settings: &TaskSettings,
    ) -> std::result::Result<(Vec<Real>, Vec<Vec<Real>>), String> {
        let motion = hand_motion(s.problem, &s.base, q, rho, 0.0, opening)?;
        let line = back_off(open, q, rho, hand, settings, &back_off_directions(None))?;
        Ok((motion, line))
    }

    /// The next working back-off, or the reason none (more) works. `s` searches the world
    /// with the hand at the preshape (the regrasp steps), `open` the same world with the
    /// hand at `opening` (the lines).
    #[allow(clippy::too_many_arguments)]
    pub fn next(
        &mut self,
        s: &mut Search<'_>,
        open: &mut Search<'_>,
        opening: Real,
        grasps: &GraspSet,
        pool: &[usize],
        (eps1, eps2): (Real, Real),
        settings: &TaskSettings,
    ) -> std::result::Result<Release, String> {
        let step = self.step.clone();
        let task = s.task(&step.rho);
        let hand = task * grasps.grasps[step.grasp];
        if self.others.is_none() {
            let mut others: Vec<(Real, usize)> = pool
                .iter()
                .filter(|&&g| g != step.grasp)
                .map(|&g| (s.hand_distance(&hand, &(task * grasps.grasps[g])), g))
                .filter(|(d, _)| *d < eps1)
                .collect();
            others.sort_by(|a, b| a.0.partial_cmp(&b.0).unwrap_or(std::cmp::Ordering::Equal));
            self.others = Some(others);
            match Self::off(s, open, opening, &step.q, &step.rho, &hand, settings) {
                Ok((motion, line)) => {
                    return Ok(Release {
                        regrasp: None,
                        opening,
                        hand: motion,
                        line,
                    });
                }
                Err(why) => self.why = why,
            }
        }
        let others = self.others.as_ref().expect("set above");
        let mut q = vec![0.0; s.dof];
        while self.next < others.len() {
            let g = others[self.next].1;
            self.next += 1;
            let target = task * grasps.grasps[g];
            if !s.ik_near(&target, &step.rho, &step.q, &mut q)
                || dist(&q, &step.q) >= eps2
                || !s.edge_free(&step.q, &step.rho, &q, &step.rho)
            {
                continue;
            }
            if let Ok((motion, line)) =
                Self::off(s, open, opening, &q, &step.rho, &target, settings)
            {
                let regrasp = Step {
                    rho: step.rho.clone(),
                    q: q.clone(),
                    grasp: g,
                };
                return Ok(Release {
                    regrasp: Some(regrasp),
                    opening,
                    hand: motion,
                    line,
                });
            }
        }
        Err(format!(
            "{}; no nearby grasp frees the hand either",
            if self.why.is_empty() {
                "the step's own back-off did not lead on"
            } else {
                &self.why
            }
        ))
    }
}
