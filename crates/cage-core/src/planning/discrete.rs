//! The discrete planner (paper Algorithm 1). Entry point: [`plan_discrete`].
//!
//! The object path is fixed at the task's step. A feasibility pass finds, level by level,
//! one grasp with a collision-free IK solution and fails at once, naming the level, if a
//! level has none. Then a depth-first search runs backward from every IK solution of every
//! contact grasp at the goal (clearest of the joint limits first, then each the farthest from
//! those before it). A node's children are the
//! grasps at the previous level whose world hand pose lies within ε1 of the node's, nearest
//! first; each is solved by IK near the node's arm configuration, kept if within ε2 in
//! joint space and if the edge (arm and object interpolated together) is free; a redundant
//! arm also gets the free joint moved by ±`null_step`, tried only when the nearest fails.
//! Roots take turns in rounds of bounded search (1.5n expansions each, ×4 per round) so that
//! one bad root cannot hold the search. Proven failures (level, grasp, arm configuration),
//! grasps without IK at a level (found by the feasibility pass), and failed children per
//! parent configuration cell (level, grasp, variant, cell: checked before the child's IK
//! solve) are memoized.

use std::collections::HashSet;

use super::search::{Search, fmt_rho, q_key};
use super::{PlanRequest, PlanStatus, Step, StopReason, Termination};
use crate::error::Result;
use crate::grasp::GraspSet;
use crate::ik::Solutions;
use crate::math::{Pose, Real};
use crate::problem::Problem;

/// Memo cell of arm configurations (rad).
const MEMO_CELL: Real = 0.2;

enum Outcome {
    Found,
    Failed,
    /// The root's expansion budget ran out (nothing proven).
    Cut,
    Stopped(StopReason),
}

struct Discrete<'a> {
    s: Search<'a>,
    levels: Vec<Vec<Real>>,
    /// World poses of every grasp, per level (filled on first use).
    world: Vec<Vec<Pose>>,
    /// Grasps known to have no collision-free IK, per level.
    unreachable: Vec<Vec<bool>>,
    failed: HashSet<(u32, u32, u64)>,
    /// Children proven to fail from a parent arm configuration's memo cell: (level, grasp,
    /// variant, cell). The child's IK depends on the parent's configuration only, not on
    /// the parent's grasp, so this skips the IK solve that `failed` can only skip after.
    child_failed: HashSet<(u32, u32, u8, u64)>,
    /// The path being built: grasp and arm configuration per level.
    path_g: Vec<usize>,
    path_q: Vec<Real>,
    /// Per level: the candidate list and the candidate arm configuration (scratch).
    cands: Vec<Vec<(Real, u32)>>,
    cand_q: Vec<Real>,
    /// The lowest level the search reached (progress for the failure reason).
    lowest: usize,
    /// Expansions left for the current root.
    left: usize,
}

/// Plans with the discrete depth-first search.
pub(crate) fn plan_discrete(
    problem: &Problem,
    grasps: &GraspSet,
    req: &PlanRequest,
    term: &Termination,
) -> Result<super::Plan> {
    let mut s = Search::new(problem, grasps, req, term)?;
    if let Some(status) = s.unplannable() {
        return Ok(s.finish(status, vec![], req));
    }
    let levels = s.levels();
    let (n, m, dof) = (levels.len(), grasps.grasps.len(), s.dof);
    let mut d = Discrete {
        s,
        world: vec![Vec::new(); n],
        unreachable: vec![vec![false; m]; n],
        failed: HashSet::new(),
        child_failed: HashSet::new(),
        path_g: vec![0; n],
        path_q: vec![0.0; n * dof],
        cands: vec![Vec::with_capacity(m); n],
        cand_q: vec![0.0; n * dof],
        lowest: n - 1,
        levels,
        left: 0,
    };
    let status = d.run();
    let steps = if status.is_solved() {
        (0..n)
            .map(|i| Step {
                rho: d.levels[i].clone(),
                q: d.path_q[i * dof..(i + 1) * dof].to_vec(),
                grasp: d.path_g[i],
            })
            .collect()
    } else {
        vec![]
    };
    Ok(d.s.finish(status, steps, req))
}

impl Discrete<'_> {
    fn ensure_world(&mut self, i: usize) {
        if self.world[i].is_empty() {
            let mut w = std::mem::take(&mut self.world[i]);
            let rho = self.levels[i].clone();
            self.s.world_grasps(&rho, &mut w);
            self.world[i] = w;
        }
    }

    fn run(&mut self) -> PlanStatus {
        let n = self.levels.len();
        let last = n - 1;
        let dof = self.s.dof;
        let home = self.s.problem.home.clone();
        let mut q = vec![0.0; dof];
        // The shared reachability pass over the levels (a contact grasp at the goal).
        let levels = std::mem::take(&mut self.levels);
        let mut world = std::mem::take(&mut self.world);
        let mut unreachable = std::mem::take(&mut self.unreachable);
        let pass = self
            .s
            .reachability(&levels, true, false, &[], &mut world, &mut unreachable);
        (self.levels, self.world, self.unreachable) = (levels, world, unreachable);
        let first_contact = match pass {
            Ok(found) => found[last],
            Err(status) => return status,
        };
        if last == 0 {
            // Start equals goal: one step, a contact grasp.
            let g = first_contact.unwrap_or(self.s.grasps.contact[0]);
            self.ensure_world(0);
            let target = self.world[0][g];
            let _ = self.s.ik_reach(&target, &self.levels[0], &home, &mut q);
            self.path_g[0] = g;
            self.path_q[..dof].copy_from_slice(&q);
            return PlanStatus::Solved;
        }
        // Roots: every contact grasp at the goal (the one found reachable first), each IK
        // solution clearest of the limits first.
        let mut contacts = self.s.grasps.contact.clone();
        if let Some(c) = first_contact
            && let Some(p) = contacts.iter().position(|&x| x == c)
        {
            contacts.remove(p);
            contacts.insert(0, c);
        }
        // Rounds of bounded search: each root gets `budget` expansions, then the next root;
        // a round in which some root was cut short is followed by one with four times the
        // budget (a failure is memoized only when proven, never when cut). A bad root thus
        // cannot hold the search while a good one waits. The first round allows a dive to the
        // start (n − 1 expansions) with a few steps back: a root that needs more is usually
        // one of many that share its dead end, and trying every root's dive first costs
        // less than searching around the first one (WAM-easy: 587 → 83 expansions).
        let mut roots: Vec<(usize, Solutions)> = Vec::new();
        let mut computed = 0usize;
        let mut tried_roots = 0usize;
        let mut budget = n + n / 2;
        self.s.report(&format!(
            "feasibility pass done: every one of the {n} steps has a reachable grasp; searching backward from the goal"
        ));
        loop {
            self.s.report(&format!(
                "a round of bounded search: {budget} expansions per root; {}",
                self.progress()
            ));
            let mut cut = false;
            let mut r = 0usize;
            loop {
                if r == roots.len() {
                    // The next contact grasp's roots, computed on first use.
                    let Some(&c) = contacts.get(computed) else {
                        break;
                    };
                    computed += 1;
                    if self.unreachable[last][c] {
                        continue;
                    }
                    if let Some(why) = self.s.term.reached(self.s.stats.expansions) {
                        return self.s.stopped(why, &self.progress());
                    }
                    self.ensure_world(last);
                    let target = self.world[last][c];
                    let rho = self.levels[last].clone();
                    let mut sols = Solutions::new(dof);
                    self.s
                        .roots(&target, &rho, self.s.opts.discrete.max_roots, &mut sols);
                    if sols.is_empty() {
                        self.unreachable[last][c] = true;
                        continue;
                    }
                    roots.push((c, sols));
                    continue;
                }
                let (c, sols) = (roots[r].0, std::mem::take(&mut roots[r].1));
                for k in 0..sols.len() {
                    tried_roots += 1;
                    self.path_g[last] = c;
                    self.path_q[last * dof..].copy_from_slice(sols.get(k));
                    self.left = budget;
                    match self.dfs(last) {
                        Outcome::Found => return PlanStatus::Solved,
                        Outcome::Stopped(why) => return self.s.stopped(why, &self.progress()),
                        Outcome::Cut => cut = true,
                        Outcome::Failed => {}
                    }
                }
                roots[r].1 = sols;
                r += 1;
            }
            if !cut {
                break;
            }
            budget *= 4;
        }
        PlanStatus::NoSolution {
            reason: format!(
                "search exhausted from {tried_roots} IK solutions of the contact grasps at the goal; {}",
                self.progress()
            ),
        }
    }

    fn progress(&self) -> String {
        format!(
            "backward from the goal the arm got no further than rho = {} (step {} of {})",
            fmt_rho(&self.levels[self.lowest]),
            self.lowest,
            self.levels.len() - 1
        )
    }

    /// Depth-first from the node at level `j` (its grasp and arm configuration in the path).
    fn dfs(&mut self, j: usize) -> Outcome {
        self.lowest = self.lowest.min(j);
        if j == 0 {
            return Outcome::Found;
        }
        let dof = self.s.dof;
        let g = self.path_g[j];
        let key = (
            j as u32,
            g as u32,
            q_key(&self.path_q[j * dof..(j + 1) * dof], MEMO_CELL),
        );
        if self.failed.contains(&key) {
            return Outcome::Failed;
        }
        if self.s.report_due() {
            let p = self.progress();
            self.s.report(&p);
        }
        if let Some(r) = self.s.term.reached(self.s.stats.expansions) {
            return Outcome::Stopped(r);
        }
        if self.left == 0 {
            return Outcome::Cut;
        }
        self.left -= 1;
        self.s.stats.expansions += 1;
        let p = j - 1;
        self.ensure_world(p);
        self.ensure_world(j);
        let hand = self.world[j][g];
        let eps1 = self.s.opts.bounds.epsilon1;
        let mut cands = std::mem::take(&mut self.cands[p]);
        cands.clear();
        for (k, w) in self.world[p].iter().enumerate() {
            if self.unreachable[p][k] {
                continue;
            }
            let d = self.s.hand_distance(w, &hand);
            if d < eps1 {
                cands.push((d, k as u32));
            }
        }
        // The `max_children` nearest, nearest first (the keys are distinct: ties go by
        // grasp index).
        let tried = cands.len().min(self.s.opts.discrete.max_children);
        let by_distance =
            |a: &(Real, u32), b: &(Real, u32)| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1));
        if tried > 0 && tried < cands.len() {
            cands.select_nth_unstable_by(tried - 1, by_distance);
        }
        cands[..tried].sort_unstable_by(by_distance);
        let mut out = Outcome::Failed;
        let variants = self.s.variants();
        let parent_cell = q_key(&self.path_q[j * dof..(j + 1) * dof], MEMO_CELL);
        'grasps: for &(_, k) in &cands[..tried] {
            let k = k as usize;
            let target = self.world[p][k];
            for v in 0..variants {
                let ckey = (p as u32, k as u32, v as u8, parent_cell);
                if self.child_failed.contains(&ckey) {
                    continue;
                }
                let (q, cq) = (
                    &self.path_q[j * dof..(j + 1) * dof],
                    &mut self.cand_q[p * dof..(p + 1) * dof],
                );
                match self.s.ik_variant(
                    &target,
                    &self.levels[p],
                    q,
                    v,
                    self.s.opts.bounds.epsilon2,
                    cq,
                ) {
                    // Nothing near q (not proof that the grasp has no IK at this level):
                    // no variant of this grasp from this cell.
                    None => {
                        for w in 0..variants {
                            self.child_failed
                                .insert((p as u32, k as u32, w as u8, parent_cell));
                        }
                        continue 'grasps;
                    }
                    Some(false) => {
                        self.child_failed.insert(ckey);
                        continue;
                    }
                    Some(true) => {}
                }
                let cq = &self.cand_q[p * dof..(p + 1) * dof];
                if self
                    .failed
                    .contains(&(p as u32, k as u32, q_key(cq, MEMO_CELL)))
                {
                    self.child_failed.insert(ckey);
                    continue;
                }
                let q = &self.path_q[j * dof..(j + 1) * dof];
                if !self.s.edge_free(cq, &self.levels[p], q, &self.levels[j]) {
                    self.child_failed.insert(ckey);
                    continue;
                }
                self.path_q[p * dof..(p + 1) * dof]
                    .copy_from_slice(&self.cand_q[p * dof..(p + 1) * dof]);
                self.path_g[p] = k;
                match self.dfs(p) {
                    Outcome::Failed => {
                        self.child_failed.insert(ckey);
                    }
                    o => {
                        out = o;
                        break 'grasps;
                    }
                }
            }
        }
        self.cands[p] = cands;
        if matches!(out, Outcome::Failed) {
            self.failed.insert(key);
        }
        out
    }
}
