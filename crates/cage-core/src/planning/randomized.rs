//! Randomized A* (paper Algorithm 2). Entry point: [`plan_randomized`].
//!
//! The search runs backward, from the tightly constrained end of the task (a contact grasp
//! at exactly rho_goal) to the loose one (any grasp at rho_start); the returned path reads
//! the parent chain from the start node, in task order. States are (rho, q) with the grasp
//! that links them; f = g + w·h, g the accumulated edge length (weighted arm joints plus
//! object), h the object's distance to rho_start. Roots: IK solutions of contact grasps at
//! the goal, drawn at random. For a one-joint object a lattice pass first checks that no two
//! neighbouring object configurations (spacing r) lack a grasp with IK, and on a task with
//! waypoints that every waypoint but the goal has one; else the task is impossible and the
//! planner says where.
//!
//! A node is expanded once into up to `children` children, each from SampleNN:
//! - an object move drawn from {−2r, −r, +r, +2r} per joint (the best of `moves` draws
//!   towards the target; the target itself when within 2r), clamped into the object's
//!   limits; for a redundant arm with a closed form, now and then (`self_motion`) a step
//!   along the self-motion with the object still;
//! - grasps at the new configuration drawn without replacement (swap-remove: constant time)
//!   among the `grasp_pool` nearest the current grasp (handle frame) whose world pose lies
//!   within ε1 of the current hand; IK near q; ‖Δq‖ < ε2.
//!
//! The pools of a node are built once when it is expanded, and all its children draw from
//! them without replacement: a grasp is tried at most once per node.
//!
//! A child in the same object configuration closer than `duplicate_radius` to a kept node is
//! rejected. A tree in which no node has brought the object closer to its start for
//! `stall_expansions` expansions is abandoned for a new one from new roots (their IK cached
//! across trees), with twice as many expansions each time. A tree grows from its first root
//! nearly alone (the search is greedy in h), so a new tree's roots are ordered clearest of
//! the joint limits first and then farthest from the roots that the stalled trees' furthest
//! nodes grew from: another branch of the arm, not the same dead end. After `stall_trees`
//! such trees in a row that got the object no closer than the trees before them, the search
//! stops (a timeout whose reason says it stalled) instead of running on to the time limit.
//! And whatever the trees, a search that has gone `patience` expansions (2,000) without the
//! object getting closer to its start, and at least as many as it had made when it last
//! did, stops the same way: at placements with no plan, most of a sweep's time went to
//! searches stuck a few steps from the start (docs/decisions.md). The rule counts
//! expansions, so where it stops is the same on every machine.
//!
//! On a task with waypoints the object moves along the path only: the moves are
//! {−2r, −r, +r, +2r} of arc length, each stopped at the next waypoint (so every edge lies
//! on one segment), and h is the arc length left to the start. Unlike the reference, every
//! edge of the returned path is collision-checked —
//! lazily, when its node leaves the open list, so children that are never expanded cost no
//! edge checks — and object values never leave their limits. The object path may be
//! non-monotone.

use std::cmp::Ordering;
use std::collections::{BinaryHeap, HashMap};

use rand::Rng;
use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;

use super::node_index::NodeIndex;
use super::search::{Search, dist};
use super::{Plan, PlanRequest, PlanStatus, Step, Termination};
use crate::error::Result;
use crate::grasp::GraspSet;
use crate::math::fmt_rho;
use crate::math::{Pose, Real};
use crate::path::TaskPath;
use crate::problem::Problem;

struct Node {
    rho: Vec<Real>,
    /// Arc length along a task path with waypoints (unused on a straight task).
    s: Real,
    q: Vec<Real>,
    grasp: usize,
    parent: Option<usize>,
    cost: Real,
    edge_checked: bool,
}

#[derive(PartialEq)]
struct Open {
    f: Real,
    id: usize,
}
impl Eq for Open {}
impl Ord for Open {
    fn cmp(&self, o: &Self) -> Ordering {
        // A max-heap: the smallest f (then the oldest node) first.
        o.f.total_cmp(&self.f).then(o.id.cmp(&self.id))
    }
}
impl PartialOrd for Open {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

/// One move's grasp pool within one SampleNN call.
struct Pool {
    rho: Vec<Real>,
    s: Real,
    grasps: Vec<u32>,
    built: bool,
}

struct Astar<'a> {
    s: Search<'a>,
    /// Where the search starts (the task's goal: the contact set constrains it most) and
    /// where it ends (the task's start, any grasp).
    source: Vec<Real>,
    target: Vec<Real>,
    /// A task path with waypoints: the object moves along it only (arc length s, from
    /// the goal at its length back to the start at 0).
    path: Option<TaskPath>,
    rng: Pcg64Mcg,
    nodes: Vec<Node>,
    /// Nodes by object configuration (lattice key) and arm, for duplicate rejection.
    index: NodeIndex,
    key_buf: Vec<i64>,
    pools: Vec<Pool>,
    /// The node whose moves `pools` holds, and their layout: the goal move first when
    /// `near_goal`, lattice moves up to `lattice_end`, then the self-motion move `stay`.
    /// Built once per expansion, so the children of one node share its pools and a
    /// grasp is tried at most once per node.
    pools_of: Option<usize>,
    near_goal: bool,
    lattice_end: usize,
    stay: Option<usize>,
    exhausted: Vec<bool>,
    /// Per grasp, the grasp set ordered by handle-frame distance to it (empty until used).
    rows: Vec<Vec<u32>>,
    scored: Vec<(Real, u32)>,
    /// Scratch: the live lattice moves of a sample.
    live: Vec<usize>,
    weights: Vec<Real>,
    best_h: Real,
    best_rho: Vec<Real>,
    /// The expansion count when `best_h` last improved (the `patience` rule).
    progressed_at: usize,
    /// Trees abandoned because they stalled.
    restarts: usize,
    /// Per stalled tree, the arm configuration of the root its furthest node grew from.
    stalls: Vec<Vec<Real>>,
}

/// Plans with Randomized A*.
pub(crate) fn plan_randomized(
    problem: &Problem,
    grasps: &GraspSet,
    req: &PlanRequest,
    term: &Termination,
) -> Result<Plan> {
    let mut s = Search::new(problem, grasps, req, term)?;
    if let Some(status) = s.unplannable() {
        return Ok(s.finish(status, vec![], req));
    }
    let weights = req
        .settings
        .randomized
        .joint_weights
        .clone()
        .unwrap_or_else(|| vec![1.0; s.dof]);
    let mut a = Astar {
        s,
        source: problem.goal.clone(),
        target: problem.start.clone(),
        path: (!problem.via.is_empty()).then(|| problem.path()),
        rng: Pcg64Mcg::seed_from_u64(req.seed ^ 0x5eed_a57a),
        nodes: Vec::new(),
        index: NodeIndex::new(req.settings.randomized.duplicate_radius),
        key_buf: Vec::new(),
        pools: Vec::new(),
        pools_of: None,
        near_goal: false,
        lattice_end: 0,
        stay: None,
        exhausted: Vec::new(),
        rows: vec![Vec::new(); grasps.grasps.len()],
        scored: Vec::new(),
        live: Vec::new(),
        weights,
        best_h: Real::INFINITY,
        progressed_at: 0,
        best_rho: problem.goal.clone(),
        restarts: 0,
        stalls: Vec::new(),
    };
    let (status, goal) = a.run();
    let steps = match goal {
        Some(mut i) => {
            // From the node at the task's start up the parents to a root at the goal: the
            // path in task order.
            let mut out = vec![];
            loop {
                let n = &a.nodes[i];
                out.push(Step {
                    rho: n.rho.clone(),
                    q: n.q.clone(),
                    grasp: n.grasp,
                });
                match n.parent {
                    Some(p) => i = p,
                    None => break,
                }
            }
            out
        }
        None => vec![],
    };
    Ok(a.s.finish(status, steps, req))
}

impl Astar<'_> {
    fn h(&self, rho: &[Real], s: Real) -> Real {
        match &self.path {
            Some(_) => s,
            None => dist(rho, &self.target),
        }
    }

    fn at_target(&self, rho: &[Real]) -> bool {
        rho == self.target.as_slice()
    }

    /// The lattice key of `rho` into `key` (quarter steps of r from the source).
    fn rho_key(&self, rho: &[Real], key: &mut Vec<i64>) {
        let r = self.s.opts.randomized.move_radius;
        key.clear();
        key.extend(
            rho.iter()
                .zip(&self.source)
                .map(|(v, s)| ((v - s) / r * 4.0).round() as i64),
        );
    }

    fn duplicate(&mut self, rho: &[Real], q: &[Real]) -> bool {
        let mut key = std::mem::take(&mut self.key_buf);
        self.rho_key(rho, &mut key);
        let nodes = &self.nodes;
        let dup = self.index.any_within(&key, q, |i| dist(&nodes[i].q, q));
        self.key_buf = key;
        dup
    }

    fn add(&mut self, node: Node, open: &mut BinaryHeap<Open>) {
        let id = self.nodes.len();
        let f = node.cost + self.s.opts.randomized.heuristic_weight * self.h(&node.rho, node.s);
        let mut key = std::mem::take(&mut self.key_buf);
        self.rho_key(&node.rho, &mut key);
        self.index.insert(&key, &node.q, id);
        self.key_buf = key;
        self.nodes.push(node);
        open.push(Open { f, id });
    }

    fn edge_cost(&self, qa: &[Real], qb: &[Real], ra: &[Real], rb: &[Real]) -> Real {
        let arm: Real = qa
            .iter()
            .zip(qb)
            .zip(&self.weights)
            .map(|((x, y), w)| w * (x - y) * (x - y))
            .sum::<Real>()
            .sqrt();
        arm + dist(ra, rb)
    }

    fn run(&mut self) -> (PlanStatus, Option<usize>) {
        if let Some(st) = self.lattice_pass() {
            return (st, None);
        }
        let mut roots: HashMap<usize, crate::ik::Solutions> = HashMap::new();
        let mut tree_patience = self.s.opts.randomized.stall_expansions;
        let give_up = self.s.opts.randomized.stall_trees;
        // Stalled trees in a row that got no further than those before them.
        let mut fruitless = 0;
        loop {
            let best_before = self.best_h;
            match self.search(&mut roots, tree_patience) {
                Some(done) => return done,
                None => {
                    fruitless = if self.best_h < best_before {
                        0
                    } else {
                        fruitless + 1
                    };
                    if give_up > 0 && fruitless >= give_up {
                        let status = PlanStatus::Timeout {
                            reason: format!(
                                "the search stalled: {} after {} expansions ({fruitless} \
                                 tree{} in a row stalled without getting it closer)",
                                self.progress(),
                                self.s.stats.expansions,
                                if fruitless == 1 { "" } else { "s" }
                            ),
                        };
                        return (status, None);
                    }
                    // Stalled: a fresh tree from new roots, with twice as many expansions.
                    self.restarts += 1;
                    tree_patience = tree_patience.saturating_mul(2);
                    self.nodes.clear();
                    self.index.clear();
                    self.pools_of = None;
                }
            }
        }
    }

    /// One search tree, from roots drawn at random among the contact grasps at the goal
    /// (their IK solutions cached in `roots` across trees). `None`: no node got the object
    /// closer to its start for `patience` expansions (0: never give up so).
    fn search(
        &mut self,
        roots: &mut HashMap<usize, crate::ik::Solutions>,
        patience: usize,
    ) -> Option<(PlanStatus, Option<usize>)> {
        let mut open = BinaryHeap::new();
        let source = self.source.clone();
        let source_s = self.path.as_ref().map_or(0.0, |p| p.length());
        let dof = self.s.dof;
        // Roots: contact grasps at the goal in random order, each with its IK solutions
        // (clearest of the limits first) — distinct branches, not only the one nearest home.
        let mut order = self.s.grasps.contact.clone();
        let mut world = Vec::new();
        self.s.world_grasps(&source, &mut world);
        let per_grasp = self.s.opts.randomized.start_states.div_ceil(2).max(1);
        let mut k = order.len();
        let mut found = 0;
        let want = self.s.opts.randomized.start_states;
        // Once some start state is found, at most 4 × start_states grasps are tried: on
        // WAM-harder 1 contact grasp in 263 has a solution, and each of the others costs a
        // whole free-joint sweep (about 150 µs) to rule out.
        let mut tried = 0;
        let mut cands: Vec<(usize, usize)> = Vec::new();
        while k > 0 && cands.len() < want && (cands.is_empty() || tried < 4 * want) {
            if let Some(r) = self.s.term.reached(self.s.stats.expansions) {
                return Some((self.s.stopped(r, "while seeding the goal states"), None));
            }
            let j = self.rng.random_range(0..k);
            order.swap(j, k - 1);
            k -= 1;
            tried += 1;
            let g = order[k];
            let sols = roots.entry(g).or_insert_with(|| {
                let mut sols = crate::ik::Solutions::new(dof);
                self.s.roots(&world[g], &source, per_grasp, &mut sols);
                sols
            });
            for m in 0..sols.len() {
                if cands.len() < want {
                    cands.push((g, m));
                }
            }
        }
        if !self.stalls.is_empty() {
            // A tree grows from its first root almost alone (greedy in h: the other roots
            // wait until that root's subtree stops making progress), and a stalled tree's
            // furthest node grew from one root. So the next tree starts from the root
            // clearest of the limits and, among those, farthest (in joint space) from the
            // roots of the trees that stalled: a new branch of the arm, not the dead end
            // again.
            let stalls = &self.stalls;
            let mut keyed: Vec<(Real, Real, usize, (usize, usize))> = cands
                .iter()
                .enumerate()
                .map(|(i, &(g, m))| {
                    let q = roots[&g].get(m);
                    let far = stalls
                        .iter()
                        .map(|r| dist(q, r))
                        .fold(Real::INFINITY, Real::min);
                    (self.s.limit_band_of(q), far, i, (g, m))
                })
                .collect();
            keyed.sort_unstable_by(|a, b| {
                a.0.total_cmp(&b.0)
                    .then(b.1.total_cmp(&a.1))
                    .then(a.2.cmp(&b.2))
            });
            cands = keyed.into_iter().map(|x| x.3).collect();
        }
        for (g, m) in cands {
            let q = roots[&g].get(m).to_vec();
            if self.duplicate(&source, &q) {
                continue;
            }
            found += 1;
            self.add(
                Node {
                    rho: source.clone(),
                    s: source_s,
                    q,
                    grasp: g,
                    parent: None,
                    cost: 0.0,
                    edge_checked: true,
                },
                &mut open,
            );
        }
        if found == 0 {
            return Some((
                PlanStatus::NoSolution {
                    reason: format!(
                        "no contact grasp has a collision-free IK solution at the goal rho = {}",
                        fmt_rho(&source)
                    ),
                },
                None,
            ));
        }
        let mut tree_best = Real::INFINITY;
        let mut best_id = 0usize;
        let mut gained_at = self.s.stats.expansions;
        let mut child_q = vec![0.0; dof];
        let mut child_rho = vec![0.0; source.len()];
        let mut child_s = 0.0;
        while let Some(Open { id, .. }) = open.pop() {
            if !self.nodes[id].edge_checked {
                let p = self.nodes[id].parent.expect("children have parents");
                // The edge in task order: this node (nearer the start) to its parent.
                let (a, b) = (&self.nodes[id], &self.nodes[p]);
                if !self.s.edge_free(&a.q, &a.rho, &b.q, &b.rho) {
                    continue;
                }
                self.nodes[id].edge_checked = true;
            }
            let h = self.h(&self.nodes[id].rho, self.nodes[id].s);
            if h < self.best_h {
                self.best_h = h;
                self.best_rho = self.nodes[id].rho.clone();
                self.progressed_at = self.s.stats.expansions;
            }
            if h < tree_best {
                tree_best = h;
                best_id = id;
                gained_at = self.s.stats.expansions;
            }
            if self.at_target(&self.nodes[id].rho) {
                return Some((PlanStatus::Solved, Some(id)));
            }
            if patience > 0 && self.s.stats.expansions - gained_at >= patience {
                let mut r = best_id;
                while let Some(p) = self.nodes[r].parent {
                    r = p;
                }
                self.stalls.push(self.nodes[r].q.clone());
                return None;
            }
            if self.s.report_due() {
                let p = format!("{} nodes kept; {}", self.nodes.len(), self.progress());
                self.s.report(&p);
            }
            if let Some(r) = self.s.term.reached(self.s.stats.expansions) {
                return Some((self.s.stopped(r, &self.progress()), None));
            }
            if let Some(status) = self.out_of_patience() {
                return Some((status, None));
            }
            self.s.stats.expansions += 1;
            'children: for _ in 0..self.s.opts.randomized.children {
                for _ in 0..self.s.opts.randomized.child_tries {
                    let Some(g) = self.sample_nn(id, &mut child_rho, &mut child_s, &mut child_q)
                    else {
                        break 'children;
                    };
                    if self.duplicate(&child_rho, &child_q) {
                        continue;
                    }
                    let par = &self.nodes[id];
                    let cost = par.cost + self.edge_cost(&par.q, &child_q, &par.rho, &child_rho);
                    self.add(
                        Node {
                            rho: child_rho.clone(),
                            s: child_s,
                            q: child_q.clone(),
                            grasp: g,
                            parent: Some(id),
                            cost,
                            edge_checked: false,
                        },
                        &mut open,
                    );
                    break;
                }
            }
        }
        Some((
            PlanStatus::NoSolution {
                reason: format!(
                    "search exhausted after {} expansions (every sampled successor failed IK, continuity or collision); {}",
                    self.s.stats.expansions,
                    self.progress()
                ),
            },
            None,
        ))
    }

    /// For a one-joint object every path from the goal to the start visits the lattice of
    /// moves (spacing r) at least every other point: two neighbouring points where no
    /// grasp has a collision-free IK solution make the task impossible, found here at once
    /// by the planners' shared reachability pass.
    ///
    /// On a task with waypoints every move stops at the next waypoint, so every path visits
    /// each of them: one without such a grasp (the start, or a corner of the path) makes the
    /// task impossible too. The goal is left to the seeding, which needs a contact grasp.
    fn lattice_pass(&mut self) -> Option<PlanStatus> {
        let (points, one_gap): (Vec<Vec<Real>>, bool) = if let Some(path) = &self.path {
            let corners = path.corners();
            let inner = &corners[..corners.len() - 1];
            (inner.iter().map(|&c| path.at(c)).collect(), false)
        } else if self.source.len() == 1 {
            let (s, t, r) = (
                self.source[0],
                self.target[0],
                self.s.opts.randomized.move_radius,
            );
            let m = ((t - s).abs() / r - 1e-9).ceil().max(0.0) as usize;
            let points = (0..=m)
                .map(|i| {
                    if i == m {
                        vec![t]
                    } else {
                        vec![s + (t - s).signum() * r * i as Real]
                    }
                })
                .collect();
            (points, true)
        } else {
            return None;
        };
        let n = self.s.grasps.grasps.len();
        let mut world = vec![Vec::new(); points.len()];
        let mut unreachable = vec![vec![false; n]; points.len()];
        self.s
            .reachability(&points, false, one_gap, &[], &mut world, &mut unreachable)
            .err()
    }

    /// The `patience` rule: the search has gone `patience` expansions without the object
    /// getting closer to its start, and at least as many as it had made when it last did.
    /// Counted in expansions, so the stop is the same on every machine.
    fn out_of_patience(&self) -> Option<PlanStatus> {
        let p = self.s.opts.randomized.patience;
        let (done, at) = (self.s.stats.expansions, self.progressed_at);
        (p > 0 && done - at > p.max(at)).then(|| PlanStatus::Timeout {
            reason: format!(
                "stalled: no progress in the last {} of {done} expansions (patience {p}); {}",
                done - at,
                self.progress()
            ),
        })
    }

    fn progress(&self) -> String {
        let restarts = match self.restarts {
            0 => String::new(),
            1 => " (1 tree restarted after stalling)".to_string(),
            n => format!(" ({n} trees restarted after stalling)"),
        };
        format!(
            "backward from the goal the object got no closer to its start {} than rho = {}{restarts}",
            fmt_rho(&self.target),
            fmt_rho(&self.best_rho)
        )
    }

    /// Fills the grasp pool of move `m`: grasps at its rho within ε1 of `hand`, the
    /// `grasp_pool` nearest to the current grasp `grasp` carried along by the object (in the
    /// handle frame: the hand sliding a little on the handle rather than staying put in the
    /// world while the handle moves into it).
    ///
    /// The grasps are visited nearest `grasp` first ([`Astar::neighbours`]), so a pool
    /// costs about `grasp_pool` world poses and ε1 tests, not one per grasp of the set: the
    /// same pool as testing every grasp and keeping the nearest (ties by index).
    fn build_pool(&mut self, m: usize, hand: &Pose, grasp: usize) {
        let t = self.s.task(&self.pools[m].rho);
        let eps1 = self.s.opts.bounds.epsilon1;
        let cap = match self.s.opts.randomized.grasp_pool {
            0 => usize::MAX,
            c => c,
        };
        let row = self.neighbours(grasp);
        let mut grasps = std::mem::take(&mut self.pools[m].grasps);
        grasps.clear();
        for &k in row.iter() {
            if grasps.len() == cap {
                break;
            }
            let world = t * self.s.grasps.grasps[k as usize];
            if self.s.hand_distance(&world, hand) < eps1 {
                grasps.push(k);
            }
        }
        grasps.sort_unstable();
        self.rows[grasp] = row;
        let p = &mut self.pools[m];
        p.grasps = grasps;
        p.built = true;
    }

    /// Every grasp of the set ordered by its handle-frame distance to grasp `c` (ties by
    /// index), computed on first use in this run and kept; the caller puts it back into
    /// `rows[c]`.
    fn neighbours(&mut self, c: usize) -> Vec<u32> {
        let row = std::mem::take(&mut self.rows[c]);
        if !row.is_empty() {
            return row;
        }
        let carried = self.s.grasps.grasps[c];
        self.scored.clear();
        for (k, g) in self.s.grasps.grasps.iter().enumerate() {
            self.scored
                .push((self.s.hand_distance(g, &carried), k as u32));
        }
        self.scored
            .sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        self.scored.iter().map(|x| x.1).collect()
    }

    /// SampleNN: a successor of node `id` (writes rho and q, returns the grasp), or `None`
    /// when every move's grasps are exhausted.
    fn sample_nn(
        &mut self,
        id: usize,
        rho_out: &mut [Real],
        s_out: &mut Real,
        q_out: &mut [Real],
    ) -> Option<usize> {
        let (rho, q, grasp) = {
            let n = &self.nodes[id];
            (n.rho.clone(), n.q.clone(), n.grasp)
        };
        let task = self.s.task(&rho);
        let hand = task * self.s.grasps.grasps[grasp];
        let goal = self.target.clone();
        if self.pools_of != Some(id) {
            self.build_moves(id);
        }
        self.draw(&hand, grasp, &q, &goal, rho_out, s_out, q_out)
    }

    /// The moves of node `id` into `pools` (grasp pools not yet built).
    fn build_moves(&mut self, id: usize) {
        let k = self.s.problem.object.dof();
        let r = self.s.opts.randomized.move_radius;
        let (rho, s_now) = {
            let n = &self.nodes[id];
            (n.rho.clone(), n.s)
        };
        let goal = self.target.clone();
        let limits: Vec<(Real, Real)> = self
            .s
            .problem
            .object
            .tree
            .active
            .iter()
            .map(|j| (j.lower, j.upper))
            .collect();
        // The distinct moves: the goal when within 2r, then the lattice {−2r, −r, r, 2r}^k
        // (along the path, stopping at waypoints, on a task with waypoints).
        self.pools.clear();
        let steps = [-2.0 * r, -r, r, 2.0 * r];
        let near_goal = match &self.path {
            // Along the path: within 2r of the start, no waypoint between.
            Some(path) => s_now <= 2.0 * r + 1e-12 && path.advance(s_now, -s_now) == 0.0,
            None => rho
                .iter()
                .zip(&goal)
                .all(|(a, b)| (a - b).abs() <= 2.0 * r + 1e-12),
        };
        if near_goal {
            self.pools.push(Pool {
                rho: goal.clone(),
                s: 0.0,
                grasps: vec![],
                built: false,
            });
        }
        if let Some(path) = &self.path {
            for d in steps {
                let to = path.advance(s_now, d);
                if to == s_now || self.pools.iter().any(|p| p.s == to) {
                    continue;
                }
                self.pools.push(Pool {
                    rho: path.at(to),
                    s: to,
                    grasps: vec![],
                    built: false,
                });
            }
        } else {
            let total = 4usize.pow(k as u32);
            for code in 0..total {
                let mut c = code;
                let mut v = rho.clone();
                for (d, x) in v.iter_mut().enumerate() {
                    *x = (*x + steps[c % 4]).clamp(limits[d].0, limits[d].1);
                    c /= 4;
                }
                if v == rho || self.pools.iter().any(|p| p.rho == v) {
                    continue;
                }
                self.pools.push(Pool {
                    rho: v,
                    s: 0.0,
                    grasps: vec![],
                    built: false,
                });
            }
        }
        // A redundant arm may also stay: the object still, the arm moving along its
        // self-motion (so that the elbow can get out of the way of a door swinging into it).
        let stay = self.s.explicit_self_motion().then(|| {
            self.pools.push(Pool {
                rho: rho.clone(),
                s: s_now,
                grasps: vec![],
                built: false,
            });
            self.pools.len() - 1
        });
        self.lattice_end = stay.unwrap_or(self.pools.len());
        self.near_goal = near_goal;
        self.stay = stay;
        self.exhausted.clear();
        self.exhausted.resize(self.pools.len(), false);
        self.pools_of = Some(id);
    }

    /// Draws from the pools of the current node until a grasp gives a successor.
    #[allow(clippy::too_many_arguments)]
    fn draw(
        &mut self,
        hand: &Pose,
        grasp: usize,
        q: &[Real],
        goal: &[Real],
        rho_out: &mut [Real],
        s_out: &mut Real,
        q_out: &mut [Real],
    ) -> Option<usize> {
        let (near_goal, lattice_end, stay) = (self.near_goal, self.lattice_end, self.stay);
        let first_lattice = usize::from(near_goal);
        loop {
            // The goal first; else, now and then or when nothing else is left, a self-motion
            // step; else the best of `moves` random draws among the live moves.
            let mut live = std::mem::take(&mut self.live);
            live.clear();
            live.extend((first_lattice..lattice_end).filter(|&i| !self.exhausted[i]));
            let stay_live = stay.filter(|&i| !self.exhausted[i]);
            let m = if near_goal && !self.exhausted[0] {
                0
            } else if let Some(i) = stay_live.filter(|_| {
                live.is_empty() || self.rng.random_bool(self.s.opts.randomized.self_motion)
            }) {
                i
            } else {
                if live.is_empty() {
                    self.live = live;
                    return None;
                }
                let mut best = live[self.rng.random_range(0..live.len())];
                for _ in 1..self.s.opts.randomized.moves {
                    let c = live[self.rng.random_range(0..live.len())];
                    let to_goal = |p: &Pool| match &self.path {
                        Some(_) => p.s,
                        None => dist(&p.rho, goal),
                    };
                    if to_goal(&self.pools[c]) < to_goal(&self.pools[best]) {
                        best = c;
                    }
                }
                best
            };
            self.live = live;
            if !self.pools[m].built {
                self.build_pool(m, hand, grasp);
            }
            let left = self.pools[m].grasps.len();
            if left == 0 {
                self.exhausted[m] = true;
                continue;
            }
            let j = self.rng.random_range(0..left);
            let g = self.pools[m].grasps.swap_remove(j) as usize;
            let target = self.s.task(&self.pools[m].rho) * self.s.grasps.grasps[g];
            let rho_new = &self.pools[m].rho;
            let ok = if Some(m) == stay {
                self.s
                    .ik_self_motion(&target, rho_new, q, &mut self.rng, q_out)
            } else {
                self.s.ik_sample(&target, rho_new, q, &mut self.rng, q_out)
            };
            if ok && dist(q_out, q) < self.s.opts.bounds.epsilon2 {
                rho_out.copy_from_slice(rho_new);
                *s_out = self.pools[m].s;
                return Some(g);
            }
        }
    }
}
