//! The fixed-grasp baseline (the comparison of paper Table II). Entry point: [`plan_fixed`].
//!
//! One contact grasp is held rigidly in the task frame for the whole object path. For each
//! contact grasp in turn: a quick pass that every level has a collision-free IK solution
//! (goal and start first, where they fail most), then from each IK solution at the start
//! (clearest of the limits first) a forward chain of nearest IK solutions, each within the
//! baseline's continuity bound and joined by a free edge. Edges are checked lazily, from
//! the goal back, once a chain reaches the goal: a node that cannot reach the goal fails
//! whichever edge led into it, so the search finds the same chains with far fewer edge
//! checks. Every contact grasp is tried before the baseline reports failure.
//!
//! A failed edge makes the nodes beyond it searchable again, and the search usually walks
//! back down the same chain (the same IK answers, bit for bit) to the same edges: on WAM
//! easy 87% of the baseline's edge checks were repeats. So each edge's verdict and each
//! IK answer of a grasp's search are kept ([`ExactMemo`]), keyed by their exact question
//! (level, variant, configurations): the counts of IK calls and collision checks change,
//! never a plan or the search's course.

use std::collections::HashSet;
use std::hash::{Hash, Hasher};

use rustc_hash::{FxHashMap, FxHasher};

use super::search::{Search, q_key};
use super::{Plan, PlanRequest, PlanStatus, Step, Termination};
use crate::error::Result;
use crate::grasp::GraspSet;
use crate::ik::Solutions;
use crate::math::Real;
use crate::math::fmt_rho;
use crate::problem::Problem;

const MEMO_CELL: Real = 0.02;
/// A cap on the answers each memo keeps (about 12 MB of joint values for a 7-DOF arm); a
/// search that outgrows it asks the rest afresh.
const MAX_MEMO: usize = 100_000;

/// Plans with one grasp held rigidly.
pub(crate) fn plan_fixed(
    problem: &Problem,
    grasps: &GraspSet,
    req: &PlanRequest,
    term: &Termination,
) -> Result<Plan> {
    let mut s = Search::new(problem, grasps, req, term)?;
    if let Some(status) = s.unplannable() {
        return Ok(s.finish(status, vec![], req));
    }
    let levels = s.levels();
    let n = levels.len();
    let dof = s.dof;
    let home = problem.home.clone();
    let tasks: Vec<_> = levels.iter().map(|r| s.task(r)).collect();
    // The shared reachability pass: a level where no grasp at all is reachable rules out
    // every rigid grasp too (the same proof the discrete planner gives). Contact grasps are
    // tried first, so that the grasp the pass keeps is usually one held below: its levels
    // are then known reachable.
    let mut world = vec![Vec::new(); n];
    let mut known_unreachable = vec![vec![false; grasps.grasps.len()]; n];
    let reached = match s.reachability(
        &levels,
        true,
        false,
        &grasps.contact,
        &mut world,
        &mut known_unreachable,
    ) {
        Ok(found) => found,
        Err(status) => return Ok(s.finish(status, vec![], req)),
    };
    // Levels in the order each grasp's own check visits them.
    let mut check_order: Vec<usize> = vec![n - 1, 0];
    check_order.extend(1..n - 1);
    check_order.dedup();
    let mut q = vec![0.0; dof];
    let mut chain = vec![0.0; n * dof];
    let mut roots = Solutions::new(dof);
    let mut no_ik: Vec<usize> = vec![0; n];
    let (mut unreachable, mut broken, mut furthest) = (0usize, 0usize, 0usize);
    let mut seen: HashSet<(u32, u64)> = HashSet::new();
    let (mut edges, mut ik) = (ExactMemo::default(), ExactMemo::default());
    for (k, &c) in grasps.contact.iter().enumerate() {
        if s.report_due() {
            s.report(&format!(
                "contact grasp {k} of {} held rigidly",
                grasps.contact.len()
            ));
        }
        if let Some(r) = term.reached(s.stats.expansions) {
            let st = s.stopped(r, "while trying the contact grasps");
            return Ok(s.finish(st, vec![], req));
        }
        let g = grasps.grasps[c];
        // A level where the pass already found this grasp unreachable, else the first
        // level (goal, start, then the rest) where IK finds nothing.
        let bad = check_order
            .iter()
            .copied()
            .find(|&i| known_unreachable[i][c])
            .or_else(|| {
                check_order.iter().copied().find(|&i| {
                    reached[i] != Some(c) && !s.ik_reach(&(tasks[i] * g), &levels[i], &home, &mut q)
                })
            });
        if let Some(i) = bad {
            unreachable += 1;
            no_ik[i] += 1;
            continue;
        }
        s.roots(
            &(tasks[0] * g),
            &levels[0],
            req.settings.fixed.max_roots,
            &mut roots,
        );
        seen.clear();
        ik.clear();
        let mut f = Forward {
            tasks: &tasks,
            levels: &levels,
            grasp: g,
            chain: &mut chain,
            seen: &mut seen,
            edges: &mut edges,
            ik: &mut ik,
            furthest: 0,
        };
        for k in 0..roots.len() {
            f.chain[..dof].copy_from_slice(roots.get(k));
            match f.dfs(&mut s, 0) {
                Some(Ok(())) => {
                    let steps = (0..n)
                        .map(|i| Step {
                            rho: levels[i].clone(),
                            q: chain[i * dof..(i + 1) * dof].to_vec(),
                            grasp: c,
                        })
                        .collect();
                    return Ok(s.finish(PlanStatus::Solved, steps, req));
                }
                Some(Err(r)) => {
                    let st = s.stopped(r, "while trying the contact grasps");
                    return Ok(s.finish(st, vec![], req));
                }
                None => {}
            }
        }
        furthest = furthest.max(f.furthest);
        broken += 1;
    }
    let worst = (0..n)
        .max_by_key(|&i| (no_ik[i], std::cmp::Reverse(i)))
        .unwrap_or(0);
    let mut reason = format!(
        "no contact grasp held rigidly works: {} of {} have no IK somewhere on the path",
        unreachable,
        grasps.contact.len()
    );
    if unreachable > 0 {
        reason += &format!(
            " (most often at rho = {}, step {} of {})",
            fmt_rho(&levels[worst]),
            worst,
            n - 1
        );
    }
    if broken > 0 {
        reason += &format!(
            "; {broken} break continuity or collide (furthest: rho = {}, step {} of {})",
            fmt_rho(&levels[furthest]),
            furthest,
            n - 1
        );
    }
    Ok(s.finish(PlanStatus::NoSolution { reason }, vec![], req))
}

/// The forward depth-first search of one rigid grasp.
struct Forward<'r> {
    tasks: &'r [crate::math::Pose],
    levels: &'r [Vec<Real>],
    grasp: crate::math::Pose,
    chain: &'r mut [Real],
    seen: &'r mut HashSet<(u32, u64)>,
    /// Edge verdicts (all grasps: an edge is its two configurations) and this grasp's IK
    /// answers, each by its exact question.
    edges: &'r mut ExactMemo,
    ik: &'r mut ExactMemo,
    furthest: usize,
}

impl Forward<'_> {
    /// From the chain's configuration at level `i` to the goal: `Some(Ok)` when found,
    /// `Some(Err)` when the budget stopped it, `None` when this branch fails.
    fn dfs(
        &mut self,
        s: &mut Search<'_>,
        i: usize,
    ) -> Option<std::result::Result<(), super::StopReason>> {
        self.furthest = self.furthest.max(i);
        let n = self.levels.len();
        if i + 1 == n {
            return Some(Ok(()));
        }
        let dof = s.dof;
        if !self.seen.insert((
            i as u32,
            q_key(&self.chain[i * dof..(i + 1) * dof], MEMO_CELL),
        )) {
            return None;
        }
        if let Some(r) = s.term.reached(s.stats.expansions) {
            return Some(Err(r));
        }
        s.stats.expansions += 1;
        let target = self.tasks[i + 1] * self.grasp;
        let eps = s.opts.fixed.epsilon2;
        for v in 0..s.variants() {
            {
                let (done, rest) = self.chain.split_at_mut((i + 1) * dof);
                let (prev, cur) = (&done[i * dof..], &mut rest[..dof]);
                // At most three variants per level (`Search::variants`).
                let tag = (3 * (i + 1) + v) as u32;
                // The answer of `Search::ik_variant` stored as a verdict: 0 for `None`, 1
                // for `Some(false)`, 2 for `Some(true)` (with the configuration found).
                let found = match self.ik.look(tag, [prev, &[]]) {
                    Some((verdict, at)) => {
                        if verdict == 2 {
                            cur.copy_from_slice(&self.ik.values[at..at + dof]);
                        }
                        (verdict > 0).then_some(verdict == 2)
                    }
                    None => {
                        let found = s.ik_variant(&target, &self.levels[i + 1], prev, v, eps, cur);
                        let verdict = found.map_or(0, |ok| 1 + u8::from(ok));
                        let kept: &[Real] = if found == Some(true) { cur } else { &[] };
                        self.ik.keep(tag, [prev, &[]], verdict, kept);
                        found
                    }
                };
                match found {
                    None => break,
                    Some(false) => continue,
                    Some(true) => {}
                }
            }
            match self.dfs(s, i + 1) {
                None => continue,
                Some(Err(r)) => return Some(Err(r)),
                Some(Ok(())) => {}
            }
            // The edge is checked once the chain beyond it reaches the goal (lazily: most
            // of a search's edges lead into dead ends, and whether a node is a dead end
            // does not depend on the edge into it).
            let (prev, cur) = (
                &self.chain[i * dof..(i + 1) * dof],
                &self.chain[(i + 1) * dof..(i + 2) * dof],
            );
            let free = match self.edges.look(i as u32, [prev, cur]) {
                Some((verdict, _)) => verdict == 1,
                None => {
                    let free = s.edge_free(prev, &self.levels[i], cur, &self.levels[i + 1]);
                    self.edges.keep(i as u32, [prev, cur], u8::from(free), &[]);
                    free
                }
            };
            if free {
                return Some(Ok(()));
            }
            // The chain beyond the edge does reach the goal: its nodes are not dead ends,
            // so another edge into them may be tried.
            for j in i + 1..n - 1 {
                self.seen.remove(&(
                    j as u32,
                    q_key(&self.chain[j * dof..(j + 1) * dof], MEMO_CELL),
                ));
            }
        }
        None
    }
}

/// Answers remembered by their exact question: a tag (a level, a variant) and the bits of
/// one or two configurations, hashed, then compared with the stored values on a hit. Each
/// entry holds a small verdict and, for an IK answer, the configuration found.
#[derive(Default)]
struct ExactMemo {
    /// Hash of (tag, key) → (tag, offset of the key in `values`, verdict).
    map: FxHashMap<u64, (u32, u32, u8)>,
    /// Each entry's key values, then its answer's values.
    values: Vec<Real>,
}

impl ExactMemo {
    fn hash(tag: u32, key: [&[Real]; 2]) -> u64 {
        let mut h = FxHasher::default();
        tag.hash(&mut h);
        for x in key.iter().flat_map(|k| k.iter()) {
            x.to_bits().hash(&mut h);
        }
        h.finish()
    }

    /// The verdict remembered for (`tag`, `key`) and the offset of its answer's values.
    fn look(&self, tag: u32, key: [&[Real]; 2]) -> Option<(u8, usize)> {
        let &(t, at, verdict) = self.map.get(&Self::hash(tag, key))?;
        let mut at = at as usize;
        if t != tag {
            return None;
        }
        for k in key {
            let stored = &self.values[at..at + k.len()];
            if !stored
                .iter()
                .zip(k)
                .all(|(a, b)| a.to_bits() == b.to_bits())
            {
                return None;
            }
            at += k.len();
        }
        Some((verdict, at))
    }

    /// Remembers `verdict` and `answer` for (`tag`, `key`), unless the memo is full or the
    /// hash is taken (by the same question, or by another one: then it is asked afresh).
    fn keep(&mut self, tag: u32, key: [&[Real]; 2], verdict: u8, answer: &[Real]) {
        let h = Self::hash(tag, key);
        if self.map.len() >= MAX_MEMO || self.map.contains_key(&h) {
            return;
        }
        self.map.insert(h, (tag, self.values.len() as u32, verdict));
        for k in key {
            self.values.extend_from_slice(k);
        }
        self.values.extend_from_slice(answer);
    }

    fn clear(&mut self) {
        self.map.clear();
        self.values.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::ExactMemo;

    #[test]
    fn a_memo_answers_only_the_exact_question_it_was_asked() {
        let mut m = ExactMemo::default();
        let (a, b) = ([0.1, -0.2, 0.3], [0.0, 1.0, 2.0]);
        m.keep(7, [&a, &b], 2, &[4.0, 5.0]);
        let (verdict, at) = m.look(7, [&a, &b]).unwrap();
        assert_eq!(verdict, 2);
        assert_eq!(&m.values[at..at + 2], &[4.0, 5.0]);
        // Another tag, another order of the configurations, or one bit off: not answered.
        assert!(m.look(8, [&a, &b]).is_none());
        assert!(m.look(7, [&b, &a]).is_none());
        let nudged = [0.1, -0.2, f64::from_bits(0.3f64.to_bits() + 1)];
        assert!(m.look(7, [&nudged, &b]).is_none());
        assert!(m.look(7, [&[0.1, -0.2, 0.3], &[-0.0, 1.0, 2.0]]).is_none());
        // A second answer to a question already held does not replace the first.
        m.keep(7, [&a, &b], 0, &[]);
        assert_eq!(m.look(7, [&a, &b]).unwrap().0, 2);
        m.clear();
        assert!(m.look(7, [&a, &b]).is_none());
    }
}
