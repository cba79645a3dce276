//! Smoothing a caging plan: fewer grasp switches and a shorter joint path, the plan kept
//! valid. Entry point: [`smooth`] → the new [`Plan`] and a [`SmoothReport`].
//!
//! Dynamic programming over the plan's steps. At each step the candidates are the plan's
//! own (grasp, arm configuration) and, for each candidate kept at the step before, the same
//! grasp held on (IK near that candidate's configuration). An edge between candidates of
//! successive steps is admitted when it satisfies everything the validator checks (ε1
//! between world hand poses, ε2 between arm configurations, no collision along it), and the
//! cost is (grasp switches, joint path length) in that order. The plan's own path is always
//! among the candidates, so the result is never worse than the input; at the goal only
//! contact grasps are kept.

use serde::{Deserialize, Serialize};

use super::search::{Search, dist};
use super::{Plan, PlanRequest, Step, Termination};
use crate::error::Result;
use crate::grasp::GraspSet;
use crate::math::{Pose, Real};
use crate::problem::Problem;

/// Candidates kept per step (the cheapest).
const KEEP: usize = 8;

/// What smoothing changed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SmoothReport {
    pub switches_before: usize,
    pub switches_after: usize,
    pub length_before: Real,
    pub length_after: Real,
    pub seconds: Real,
}

#[derive(Clone)]
struct Cand {
    grasp: usize,
    q: Vec<Real>,
    hand: Pose,
    switches: usize,
    length: Real,
    /// Index of the predecessor among the previous step's candidates.
    back: usize,
}

/// The smoothed plan (same base, seed, planner name and object path; stats of the input)
/// and what changed. A plan that is not solved is returned as it is.
pub fn smooth(
    problem: &Problem,
    grasps: &GraspSet,
    plan: &Plan,
    req: &PlanRequest,
) -> Result<(Plan, SmoothReport)> {
    let started = std::time::Instant::now();
    let length = |p: &Plan| -> Real { p.steps.windows(2).map(|w| dist(&w[0].q, &w[1].q)).sum() };
    let before = SmoothReport {
        switches_before: plan.grasp_switches(),
        switches_after: plan.grasp_switches(),
        length_before: length(plan),
        length_after: length(plan),
        seconds: 0.0,
    };
    if !plan.status.is_solved() || plan.steps.len() < 2 {
        return Ok((plan.clone(), before));
    }
    let req = PlanRequest {
        base: Some(plan.base),
        ..req.clone()
    };
    let term = Termination::new(None, None);
    let mut s = Search::new(problem, grasps, &req, &term)?;
    let eps1 = req.settings.bounds.epsilon1;
    let eps2 = req.settings.epsilon2(req.planner);
    let steps = &plan.steps;
    let n = steps.len();
    let contact: Vec<bool> = (0..grasps.grasps.len())
        .map(|g| grasps.contact.contains(&g))
        .collect();
    let hand_of = |s: &mut Search<'_>, rho: &[Real], g: usize| s.task(rho) * grasps.grasps[g];
    let first_hand = hand_of(&mut s, &steps[0].rho, steps[0].grasp);
    let mut levels: Vec<Vec<Cand>> = vec![vec![Cand {
        grasp: steps[0].grasp,
        q: steps[0].q.clone(),
        hand: first_hand,
        switches: 0,
        length: 0.0,
        back: 0,
    }]];
    let mut q_out = vec![0.0; s.dof];
    for i in 1..n {
        let prev = &levels[i - 1];
        let (rho_a, rho_b) = (&steps[i - 1].rho, &steps[i].rho);
        // Candidate 0 of every step is the plan's own step after the plan's own previous
        // step: the input, always admissible, never dropped.
        let own = &steps[i];
        let own_hand = hand_of(&mut s, rho_b, own.grasp);
        let mut next: Vec<Cand> = vec![Cand {
            grasp: own.grasp,
            q: own.q.clone(),
            hand: own_hand,
            switches: prev[0].switches + usize::from(prev[0].grasp != own.grasp),
            length: prev[0].length + dist(&prev[0].q, &own.q),
            back: 0,
        }];
        // The plan's own step, reached from the cheapest admissible predecessor.
        let mut best: Option<Cand> = None;
        for (k, c) in prev.iter().enumerate().skip(1) {
            let cost = (
                c.switches + usize::from(c.grasp != own.grasp),
                c.length + dist(&c.q, &own.q),
            );
            if best
                .as_ref()
                .is_some_and(|b| (b.switches, b.length) <= cost)
            {
                continue;
            }
            if dist(&c.q, &own.q) < eps2
                && s.hand_distance(&c.hand, &own_hand) < eps1
                && s.edge_free(&c.q, rho_a, &own.q, rho_b)
            {
                best = Some(Cand {
                    grasp: own.grasp,
                    q: own.q.clone(),
                    hand: own_hand,
                    switches: cost.0,
                    length: cost.1,
                    back: k,
                });
            }
        }
        next.extend(best);
        // Each kept grasp held on (at the goal only contact grasps).
        for (k, c) in prev.iter().enumerate() {
            if i == n - 1 && !contact[c.grasp] {
                continue;
            }
            let hand = hand_of(&mut s, rho_b, c.grasp);
            if s.hand_distance(&c.hand, &hand) >= eps1
                || !s.ik_near(&hand, rho_b, &c.q, &mut q_out)
                || dist(&c.q, &q_out) >= eps2
                || !s.edge_free(&c.q, rho_a, &q_out, rho_b)
            {
                continue;
            }
            next.push(Cand {
                grasp: c.grasp,
                q: q_out.clone(),
                hand,
                switches: c.switches,
                length: c.length + dist(&c.q, &q_out),
                back: k,
            });
        }
        // Beside candidate 0: the cheapest candidate per grasp, the KEEP cheapest of them.
        let mut rest = next.split_off(1);
        rest.sort_by(|a, b| {
            (a.switches, a.length)
                .partial_cmp(&(b.switches, b.length))
                .unwrap_or(std::cmp::Ordering::Equal)
        });
        let mut seen = std::collections::HashSet::new();
        rest.retain(|c| seen.insert(c.grasp));
        rest.truncate(KEEP);
        next.extend(rest);
        levels.push(next);
    }
    let Some(mut k) = levels[n - 1]
        .iter()
        .enumerate()
        .filter(|(_, c)| contact[c.grasp])
        .min_by(|a, b| {
            (a.1.switches, a.1.length)
                .partial_cmp(&(b.1.switches, b.1.length))
                .unwrap_or(std::cmp::Ordering::Equal)
        })
        .map(|(k, _)| k)
    else {
        return Ok((plan.clone(), before));
    };
    let mut out: Vec<Step> = Vec::with_capacity(n);
    for i in (0..n).rev() {
        let c = &levels[i][k];
        out.push(Step {
            rho: steps[i].rho.clone(),
            q: c.q.clone(),
            grasp: c.grasp,
        });
        k = c.back;
    }
    out.reverse();
    let smoothed = Plan {
        steps: out,
        ..plan.clone()
    };
    let report = SmoothReport {
        switches_after: smoothed.grasp_switches(),
        length_after: length(&smoothed),
        seconds: started.elapsed().as_secs_f64(),
        ..before
    };
    Ok((smoothed, report))
}
