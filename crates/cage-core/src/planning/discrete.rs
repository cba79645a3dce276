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
//! one bad root cannot hold the search. After its first 300 expansions the backward search
//! takes turns (each twice as long as the one before) with the same search run forward, from
//! the IK solutions of every grasp at the start (contact grasps first) to a contact grasp at
//! the goal (`[planner.discrete] forward`), its turns half as long: either direction's path
//! is a plan, and the search fails when the backward one is exhausted. Proven failures
//! (level, grasp, arm configuration), grasps without IK at a level (found by the feasibility
//! pass), and failed children per parent configuration cell (level, grasp, variant, cell:
//! checked before the child's IK solve) are memoized, per direction.

use std::collections::HashSet;

use super::search::{Search, q_key};
use super::{PlanRequest, PlanStatus, Step, StopReason, Termination};
use crate::error::Result;
use crate::grasp::GraspSet;
use crate::ik::Solutions;
use crate::math::fmt_rho;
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

/// Expansions of the backward search before the first forward ones (half as many); then the
/// directions take turns, each turn twice as long as the one before.
const FIRST_TURN: usize = 300;

/// Which way a search runs along the levels.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Direction {
    /// From the goal's contact grasps to the start (the paper's).
    Backward,
    /// From the start's grasps to a contact grasp at the goal.
    Forward,
}

/// What one direction has proven. Not shared: a node that cannot reach the start may well
/// reach the goal.
#[derive(Default)]
struct Memo {
    /// Nodes proven to fail: (level, grasp, arm configuration cell).
    failed: HashSet<(u32, u32, u64)>,
    /// Children proven to fail from a parent arm configuration's memo cell: (level, grasp,
    /// variant, cell). The child's IK depends on the parent's configuration only, not on
    /// the parent's grasp, so this skips the IK solve that `failed` can only skip after.
    child_failed: HashSet<(u32, u32, u8, u64)>,
}

/// One direction's rounds of bounded search, resumable between roots: the grasps at its
/// first level in the order tried, their IK solutions computed so far, and where the
/// current round stands.
struct Rounds {
    level: usize,
    order: Vec<usize>,
    computed: usize,
    roots: Vec<(usize, Solutions)>,
    /// Roots started from, over all rounds (for the failure reason).
    tried: usize,
    /// The next root: grasp `roots[r]`, its solution `k`.
    r: usize,
    k: usize,
    /// Whether a root of the current round was cut short.
    cut: bool,
    /// Expansions per root in the current round.
    budget: usize,
}

/// How a turn of one direction ended.
enum Turn {
    Done(PlanStatus),
    /// A round ended without a root cut short: nothing is left in this direction.
    Exhausted,
    /// The turn's expansions are spent.
    Over,
}

struct Discrete<'a> {
    s: Search<'a>,
    levels: Vec<Vec<Real>>,
    /// World poses of every grasp, per level (filled on first use).
    world: Vec<Vec<Pose>>,
    /// Grasps known to have no collision-free IK, per level.
    unreachable: Vec<Vec<bool>>,
    /// Contact grasps (a forward path ends at one).
    is_contact: Vec<bool>,
    dir: Direction,
    /// The current direction's memo, and the other's.
    memo: Memo,
    other: Memo,
    /// The path being built: grasp and arm configuration per level.
    path_g: Vec<usize>,
    path_q: Vec<Real>,
    /// Per level: the candidate list and the candidate arm configuration (scratch).
    cands: Vec<Vec<(Real, u32)>>,
    cand_q: Vec<Real>,
    /// The lowest level the backward search reached and the highest the forward one did
    /// (progress for the failure reason), and whether the forward search has run.
    lowest: usize,
    highest: usize,
    went_forward: bool,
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
        is_contact: {
            let mut c = vec![false; m];
            for &g in &grasps.contact {
                c[g] = true;
            }
            c
        },
        dir: Direction::Backward,
        memo: Memo::default(),
        other: Memo::default(),
        path_g: vec![0; n],
        path_q: vec![0.0; n * dof],
        cands: vec![Vec::with_capacity(m); n],
        cand_q: vec![0.0; n * dof],
        lowest: n - 1,
        highest: 0,
        went_forward: false,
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

impl Rounds {
    fn new(level: usize, order: Vec<usize>, budget: usize) -> Rounds {
        Rounds {
            level,
            order,
            computed: 0,
            roots: Vec::new(),
            tried: 0,
            r: 0,
            k: 0,
            cut: false,
            budget,
        }
    }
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
        let budget = n + n / 2;
        let mut back = Rounds::new(last, contacts, budget);
        // Forward: every grasp at the start, contact grasps first (a forward path ends at
        // one, and the grasp changes little from step to step).
        let m = self.s.grasps.grasps.len();
        let forward_order: Vec<usize> = (0..m)
            .filter(|&g| self.is_contact[g])
            .chain((0..m).filter(|&g| !self.is_contact[g]))
            .collect();
        let mut fwd = Rounds::new(0, forward_order, budget);
        self.s.report(&format!(
            "feasibility pass done: every one of the {n} steps has a reachable grasp; searching backward from the goal"
        ));
        // The forward search's turns are half as long as the backward one's, and its running
        // out of roots proves nothing: each direction's search is incomplete in its own way
        // (nearest children only, memo cells), and over 2,000 Manus placements a forward
        // search ran dry at 6 that the backward one solves. So only the backward search's
        // exhaustion ends the search, and a failure costs at most half again as much.
        let mut forward = self.s.opts.discrete.forward;
        let mut turn = FIRST_TURN;
        loop {
            let until = if forward {
                self.s.stats.expansions.saturating_add(turn)
            } else {
                usize::MAX
            };
            match self.take_turn(&mut back, until) {
                Turn::Done(status) => return status,
                Turn::Exhausted => {
                    return PlanStatus::NoSolution {
                        reason: format!(
                            "search exhausted from {} IK solutions of the contact grasps at the goal; {}",
                            back.tried,
                            self.progress()
                        ),
                    };
                }
                Turn::Over => {}
            }
            if !self.went_forward {
                self.went_forward = true;
                self.s.report(&format!(
                    "searching forward from the start too, in turns; {}",
                    self.progress()
                ));
            }
            self.switch(Direction::Forward);
            let until = self.s.stats.expansions.saturating_add(turn / 2);
            let r = self.take_turn(&mut fwd, until);
            self.switch(Direction::Backward);
            match r {
                Turn::Done(status) => return status,
                Turn::Exhausted => {
                    forward = false;
                    self.s.report(&format!(
                        "the forward search ran out of roots; backward only from here; {}",
                        self.progress()
                    ));
                }
                Turn::Over => {}
            }
            turn = turn.saturating_mul(2);
        }
    }

    /// Makes `dir` the current direction (its memo in front).
    fn switch(&mut self, dir: Direction) {
        if self.dir != dir {
            std::mem::swap(&mut self.memo, &mut self.other);
            self.dir = dir;
        }
    }

    /// Runs the current direction's rounds until the search has made `until` expansions
    /// (checked between roots), a plan is found, or a round ends with no root cut short.
    fn take_turn(&mut self, rounds: &mut Rounds, until: usize) -> Turn {
        let dof = self.s.dof;
        let level = rounds.level;
        loop {
            if rounds.r == rounds.roots.len() {
                // The next grasp's roots, computed on first use.
                let Some(&c) = rounds.order.get(rounds.computed) else {
                    if !rounds.cut {
                        return Turn::Exhausted;
                    }
                    (rounds.cut, rounds.r, rounds.k) = (false, 0, 0);
                    rounds.budget = rounds.budget.saturating_mul(4);
                    self.s.report(&format!(
                        "a round of bounded search: {} expansions per root; {}",
                        rounds.budget,
                        self.progress()
                    ));
                    continue;
                };
                rounds.computed += 1;
                if self.unreachable[level][c] {
                    continue;
                }
                if let Some(why) = self.s.term.reached(self.s.stats.expansions) {
                    return Turn::Done(self.s.stopped(why, &self.progress()));
                }
                self.ensure_world(level);
                let target = self.world[level][c];
                let rho = self.levels[level].clone();
                let mut sols = Solutions::new(dof);
                self.s
                    .roots(&target, &rho, self.s.opts.discrete.max_roots, &mut sols);
                if sols.is_empty() {
                    self.unreachable[level][c] = true;
                    continue;
                }
                rounds.roots.push((c, sols));
                continue;
            }
            let (c, sols) = &rounds.roots[rounds.r];
            if rounds.k == sols.len() {
                (rounds.r, rounds.k) = (rounds.r + 1, 0);
                continue;
            }
            if self.s.stats.expansions >= until {
                return Turn::Over;
            }
            self.path_g[level] = *c;
            self.path_q[level * dof..(level + 1) * dof].copy_from_slice(sols.get(rounds.k));
            rounds.tried += 1;
            rounds.k += 1;
            self.left = rounds.budget;
            match self.dfs(level) {
                Outcome::Found => return Turn::Done(PlanStatus::Solved),
                Outcome::Stopped(why) => {
                    return Turn::Done(self.s.stopped(why, &self.progress()));
                }
                Outcome::Cut => rounds.cut = true,
                Outcome::Failed => {}
            }
        }
    }

    fn progress(&self) -> String {
        let last = self.levels.len() - 1;
        let mut p = format!(
            "backward from the goal the arm got no further than rho = {} (step {} of {last})",
            fmt_rho(&self.levels[self.lowest]),
            self.lowest,
        );
        if self.went_forward {
            p += &format!(
                ", forward from the start no further than rho = {} (step {} of {last})",
                fmt_rho(&self.levels[self.highest]),
                self.highest,
            );
        }
        p
    }

    /// Depth-first from the node at level `j` (its grasp and arm configuration in the path),
    /// toward the start (backward) or the goal (forward).
    fn dfs(&mut self, j: usize) -> Outcome {
        let last = self.levels.len() - 1;
        let forward = self.dir == Direction::Forward;
        if forward {
            self.highest = self.highest.max(j);
            if j == last {
                return Outcome::Found;
            }
        } else {
            self.lowest = self.lowest.min(j);
            if j == 0 {
                return Outcome::Found;
            }
        }
        let dof = self.s.dof;
        let g = self.path_g[j];
        let key = (
            j as u32,
            g as u32,
            q_key(&self.path_q[j * dof..(j + 1) * dof], MEMO_CELL),
        );
        if self.memo.failed.contains(&key) {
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
        let p = if forward { j + 1 } else { j - 1 };
        let contact_only = forward && p == last;
        self.ensure_world(p);
        self.ensure_world(j);
        let hand = self.world[j][g];
        let eps1 = self.s.opts.bounds.epsilon1;
        let mut cands = std::mem::take(&mut self.cands[p]);
        cands.clear();
        for (k, w) in self.world[p].iter().enumerate() {
            if self.unreachable[p][k] || (contact_only && !self.is_contact[k]) {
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
                if self.memo.child_failed.contains(&ckey) {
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
                            self.memo.child_failed.insert((
                                p as u32,
                                k as u32,
                                w as u8,
                                parent_cell,
                            ));
                        }
                        continue 'grasps;
                    }
                    Some(false) => {
                        self.memo.child_failed.insert(ckey);
                        continue;
                    }
                    Some(true) => {}
                }
                let cq = &self.cand_q[p * dof..(p + 1) * dof];
                if self
                    .memo
                    .failed
                    .contains(&(p as u32, k as u32, q_key(cq, MEMO_CELL)))
                {
                    self.memo.child_failed.insert(ckey);
                    continue;
                }
                let q = &self.path_q[j * dof..(j + 1) * dof];
                let free = if forward {
                    self.s.edge_free(q, &self.levels[j], cq, &self.levels[p])
                } else {
                    self.s.edge_free(cq, &self.levels[p], q, &self.levels[j])
                };
                if !free {
                    self.memo.child_failed.insert(ckey);
                    continue;
                }
                self.path_q[p * dof..(p + 1) * dof]
                    .copy_from_slice(&self.cand_q[p * dof..(p + 1) * dof]);
                self.path_g[p] = k;
                match self.dfs(p) {
                    Outcome::Failed => {
                        self.memo.child_failed.insert(ckey);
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
            self.memo.failed.insert(key);
        }
        out
    }
}
