//! What every planner shares: the problem at one base pose, per-run scratch space, IK calls
//! that count themselves and reject colliding solutions, edge checks, the start check.
//!
//! Entry point (crate-internal): [`Search::new`]. The planners in `discrete`, `randomized`
//! and `fixed` own one `Search` per run; nothing in it is shared between threads.

use std::collections::HashSet;
use std::time::Instant;

use rand_pcg::Pcg64Mcg;

use super::ik_cache::{Look, SolutionCache, Verdict};
use super::{Plan, PlanRequest, PlanStats, PlanStatus, PlannerSettings, Step, Termination};
use crate::collision::{CollisionData, Contacts, Group};
use crate::error::{Error, Result};
use crate::grasp::GraspSet;
use crate::ik::{Accept, Ik, IkOptions, IkSolver, IkWorkspace, Solutions};
use crate::math::{Pose, Real, fmt_rho, pose_distance_sq};
use crate::model::KinData;
use crate::problem::{EdgeScratch, Problem};

/// Penalties (rad, summed over joints) closer than this order roots as equals.
const PENALTY_BAND: Real = 0.05;

/// IK calls after which a run caches a closed form's every solution at a target's first
/// query (before: at its second, so that a short search pays nothing for targets it asks
/// once).
const EAGER_CACHE_AFTER: usize = 2048;

/// Which of a run's solvers an IK call uses.
#[derive(Clone, Copy)]
enum Solver {
    Local,
    Reach,
    Full,
}

/// One planning run's problem and scratch space.
pub(crate) struct Search<'a> {
    pub problem: &'a Problem,
    pub grasps: &'a GraspSet,
    pub opts: &'a PlannerSettings,
    pub term: &'a Termination,
    pub base: Pose,
    base_inv: Pose,
    /// The problem's solver (every solution, with restarts).
    full: &'a Ik,
    /// The same solver without restarts and with free joints swept only within ε2 of the
    /// seed: a local solve, failing fast.
    local: Ik,
    /// With a few restarts: reaching a grasp from the home configuration.
    reach: Ik,
    /// The local solver's answers per target, when it is a closed form without free joints
    /// (its answer is then a finite set, whatever the seed), with ε2² (its `near_limit`).
    cache: Option<(SolutionCache, Real)>,
    cache_sols: Solutions,
    near_buf: Vec<Real>,
    ws: IkWorkspace,
    cd: CollisionData,
    edge: EdgeScratch,
    obj: KinData,
    pub stats: PlanStats,
    seed_buf: Vec<Real>,
    /// Contacts the IK filter and the edge checks ignore (the approach and retreat).
    pub allow: Contacts,
    started: Instant,
    /// When the last progress line was sent.
    reported: Option<Instant>,
    pub dof: usize,
}

/// A grasp set the caging planners can use: some grasps, some contact grasps, every contact
/// index inside the set.
pub(crate) fn check_grasp_set(grasps: &GraspSet) -> Result<()> {
    if grasps.grasps.is_empty() || grasps.contact.is_empty() {
        return Err(Error::Invalid {
            what: "grasp set".into(),
            message: format!(
                "has {} grasps and {} contact grasps; planning needs both",
                grasps.grasps.len(),
                grasps.contact.len()
            ),
        });
    }
    if let Some(&bad) = grasps.contact.iter().find(|&&c| c >= grasps.grasps.len()) {
        return Err(Error::Invalid {
            what: "grasp set".into(),
            message: format!(
                "contact index {bad} is outside the set of {}",
                grasps.grasps.len()
            ),
        });
    }
    Ok(())
}

impl<'a> Search<'a> {
    pub fn new(
        problem: &'a Problem,
        grasps: &'a GraspSet,
        req: &'a PlanRequest,
        term: &'a Termination,
    ) -> Result<Self> {
        let full = problem.ik()?;
        let dof = problem.robot.dof();
        req.settings.validate(dof)?;
        let eps2 = req.settings.epsilon2(req.planner);
        let base = req.base.unwrap_or(problem.base_pose);
        let b = base.to_homogeneous();
        if b.iter().any(|v| !v.is_finite()) {
            return Err(Error::Invalid {
                what: "base pose".into(),
                message: "has a non-finite value".into(),
            });
        }
        let local_opts = IkOptions {
            max_restarts: 0,
            near_window: Some(eps2),
            near_limit: Some(eps2),
            sample_radius: req.settings.null_step.max(1e-3),
            sample_tries: 4,
            numeric_fallback: false,
            ..problem.ik_options.clone()
        };
        let local = Ik::new(problem.robot.clone(), &local_opts)?;
        let cache = (matches!(local, Ik::Analytic(_)) && local.free_joints().is_empty())
            .then(|| (SolutionCache::new(dof), eps2 * eps2));
        let reach_opts = IkOptions {
            max_restarts: 4,
            seed_table: false,
            ..problem.ik_options.clone()
        };
        let reach = Ik::new(problem.robot.clone(), &reach_opts)?;
        Ok(Search {
            problem,
            grasps,
            opts: &req.settings,
            term,
            base,
            base_inv: base.inverse(),
            full,
            local,
            reach,
            cache,
            cache_sols: Solutions::new(dof),
            near_buf: Vec::with_capacity(dof),
            ws: IkWorkspace::new(&problem.robot),
            cd: problem.world.data(),
            edge: problem.edge_scratch(),
            obj: problem.object.data(),
            stats: PlanStats::default(),
            seed_buf: Vec::with_capacity(dof),
            allow: Contacts::All,
            started: Instant::now(),
            reported: None,
            dof,
        })
    }

    /// The object path at the task's fixed step, start to goal (both exact).
    pub fn levels(&self) -> Vec<Vec<Real>> {
        self.problem.levels()
    }

    /// The handle's task frame at `rho`.
    pub fn task(&mut self, rho: &[Real]) -> Pose {
        self.problem.object.task_frame(rho, &mut self.obj)
    }

    /// World poses of every grasp at `rho`, into `out`.
    pub fn world_grasps(&mut self, rho: &[Real], out: &mut Vec<Pose>) {
        let t = self.task(rho);
        out.clear();
        out.extend(self.grasps.grasps.iter().map(|g| t * g));
    }

    /// The grasp metric between two world hand poses.
    pub fn hand_distance(&self, a: &Pose, b: &Pose) -> Real {
        pose_distance_sq(a, b, self.opts.bounds.rotation_weight)
    }

    /// Whether no IK solution for the world tip pose `target` can be collision-free: a
    /// shape placed by the tip's pose alone lies deep in an obstacle
    /// ([`crate::collision::CollisionWorld::tip_blocked`]). Such a target is not solved
    /// for; it still counts as an IK call, so the counters do not depend on this shortcut.
    fn tip_blocked(&mut self, target: &Pose) -> bool {
        let o = &self.problem.ik_options;
        let blocked = self.problem.world.tip_blocked(
            target,
            self.allow,
            (o.position_tolerance, o.orientation_tolerance),
        );
        self.stats.ik_calls += usize::from(blocked);
        blocked
    }

    /// Runs `call` on one of the solvers with the base-frame target and the filter that
    /// rejects colliding solutions (counting IK calls and collision checks): the one place
    /// the planners' IK calls are made.
    fn solve<R>(
        &mut self,
        which: Solver,
        target: &Pose,
        rho: &[Real],
        call: impl FnOnce(&Ik, &Pose, &mut IkWorkspace, &mut Accept<'_>) -> R,
    ) -> R {
        self.stats.ik_calls += 1;
        let t = self.base_inv * target;
        let ik = match which {
            Solver::Local => &self.local,
            Solver::Reach => &self.reach,
            Solver::Full => self.full,
        };
        let (world, base, cd, n, allow) = (
            &*self.problem.world,
            &self.base,
            &mut self.cd,
            &mut self.stats.collision_checks,
            self.allow,
        );
        let mut accept = |q: &[Real]| {
            *n += 1;
            !world.in_collision_with(base, q, rho, cd, allow)
        };
        call(ik, &t, &mut self.ws, &mut accept)
    }

    /// The collision-free IK solution nearest `seed` for the world tip pose `target` with
    /// the object at `rho` (the local solver: fails fast).
    pub fn ik_near(
        &mut self,
        target: &Pose,
        rho: &[Real],
        seed: &[Real],
        out: &mut [Real],
    ) -> bool {
        if self.cache.is_some() {
            return self.cached_near(target, rho, seed, out);
        }
        self.local_near(target, rho, seed, out)
    }

    fn local_near(&mut self, target: &Pose, rho: &[Real], seed: &[Real], out: &mut [Real]) -> bool {
        !self.tip_blocked(target) && self.local_solve_near(target, rho, seed, out)
    }

    /// [`Search::local_near`] for a target already found not [`Search::tip_blocked`].
    fn local_solve_near(
        &mut self,
        target: &Pose,
        rho: &[Real],
        seed: &[Real],
        out: &mut [Real],
    ) -> bool {
        self.solve(Solver::Local, target, rho, |ik, t, ws, accept| {
            ik.solve_near(t, seed, ws, accept, out).solved
        })
    }

    /// [`Search::ik_near`] answered from the run's [`SolutionCache`]: the same answer as
    /// the closed form's `solve_near` (every in-limit solution within ε2 of the clamped
    /// seed, nearest first, the first collision-free one). A target is solved directly the
    /// first time it is asked (early in a run) and in full the next, and from then on each
    /// of its solutions is collision-checked at most once.
    fn cached_near(
        &mut self,
        target: &Pose,
        rho: &[Real],
        seed: &[Real],
        out: &mut [Real],
    ) -> bool {
        // Out of `self` while it answers, so that the answer can use the other solvers and
        // the counted collision check.
        let Some(mut cache) = self.cache.take() else {
            return self.local_near(target, rho, seed, out);
        };
        let found = self.answer_from(&mut cache, target, rho, seed, out);
        self.cache = Some(cache);
        found
    }

    fn answer_from(
        &mut self,
        (cache, limit): &mut (SolutionCache, Real),
        target: &Pose,
        rho: &[Real],
        seed: &[Real],
        out: &mut [Real],
    ) -> bool {
        if self.tip_blocked(target) {
            return false;
        }
        let t = self.base_inv * target;
        let allow = self.allow;
        // A long search asks most targets again: cache each at once.
        let eager = self.stats.ik_calls >= EAGER_CACHE_AFTER;
        let entry = match cache.look(&t, rho, allow, eager) {
            Look::First => None,
            Look::Cached(f) => Some(f),
            Look::Again => {
                self.local
                    .solve_all(&t, &mut self.ws, &mut |_| true, &mut self.cache_sols);
                // `None`: the cache is full.
                cache.insert(&t, rho, allow, &self.cache_sols)
            }
        };
        // The direct solve ranks at most 64 candidates (of those within ε2 only).
        let Some(f) = entry.filter(|f| f.len() <= 64) else {
            return self.local_solve_near(target, rho, seed, out);
        };
        self.stats.ik_calls += 1;
        let mut near = std::mem::take(&mut self.near_buf);
        near.clear();
        near.extend_from_slice(seed);
        crate::ik::clamp_into_limits(&self.problem.robot, &mut near);
        let mut order: [(Real, usize); 64] = [(0.0, 0); 64];
        let order = &mut order[..f.len()];
        for (i, slot) in order.iter_mut().enumerate() {
            *slot = (crate::ik::dist2(cache.solution(f, i), &near), i);
        }
        order.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        self.near_buf = near;
        for &(d, i) in order.iter() {
            if d > *limit {
                break;
            }
            let free = match cache.verdict(f, i) {
                Verdict::Free => true,
                Verdict::Hit => false,
                Verdict::Unknown => {
                    let free = self.config_free(cache.solution(f, i), rho);
                    cache.set_verdict(f, i, if free { Verdict::Free } else { Verdict::Hit });
                    free
                }
            };
            if free {
                out.copy_from_slice(cache.solution(f, i));
                return true;
            }
        }
        false
    }

    /// How many children [`Search::ik_variant`] offers per grasp: the nearest solution, and
    /// for a redundant arm two steps along the self-motion.
    pub fn variants(&self) -> usize {
        if self.redundant() && self.opts.null_step > 0.0 {
            3
        } else {
            1
        }
    }

    /// Child `n` of a grasp (see [`Search::variants`]), computed lazily so that a search
    /// that succeeds with the nearest solution pays for one solve: `n = 0` the
    /// collision-free solution nearest `q`, `n = 1, 2` the free joint moved by ±`null_step`
    /// first. `Some(true)`: `out` holds a solution within `eps` of `q`; `Some(false)`: this
    /// child failed; `None`: the nearest solve found nothing, so no child will.
    pub fn ik_variant(
        &mut self,
        target: &Pose,
        rho: &[Real],
        q: &[Real],
        n: usize,
        eps: Real,
        out: &mut [Real],
    ) -> Option<bool> {
        let mut seed = std::mem::take(&mut self.seed_buf);
        seed.clear();
        seed.extend_from_slice(q);
        if n > 0 {
            let f = *self.local.free_joints().first()?;
            let j = &self.problem.robot.tree.active[f];
            let m = if n == 1 { 1.0 } else { -1.0 };
            seed[f] = (q[f] + m * self.opts.null_step).clamp(j.lower, j.upper);
            if seed[f] == q[f] {
                self.seed_buf = seed;
                return Some(false);
            }
        }
        let found = self.ik_near(target, rho, &seed, out);
        self.seed_buf = seed;
        if !found {
            return if n == 0 { None } else { Some(false) };
        }
        Some(dist(out, q) < eps)
    }

    /// A collision-free IK solution for `target`, the one nearest `seed` among those a few
    /// restarts find (reaching a grasp from afar: the feasibility pass, start states).
    pub fn ik_reach(
        &mut self,
        target: &Pose,
        rho: &[Real],
        seed: &[Real],
        out: &mut [Real],
    ) -> bool {
        if self.tip_blocked(target) {
            return false;
        }
        self.solve(Solver::Reach, target, rho, |ik, t, ws, accept| {
            ik.solve_near(t, seed, ws, accept, out).solved
        })
    }

    /// A collision-free solution in the null space near `near` (random for a redundant arm).
    pub fn ik_sample(
        &mut self,
        target: &Pose,
        rho: &[Real],
        near: &[Real],
        rng: &mut Pcg64Mcg,
        out: &mut [Real],
    ) -> bool {
        if self.cache.is_some() {
            // Without a free joint the closed form's sample is its nearest solution.
            return self.cached_near(target, rho, near, out);
        }
        self.solve(Solver::Local, target, rho, |ik, t, ws, accept| {
            ik.sample(t, near, rng, ws, accept, out).solved
        })
    }

    /// Whether the arm has a free joint (a self-motion).
    pub fn redundant(&self) -> bool {
        !self.local.free_joints().is_empty()
    }

    /// Whether explicit self-motion steps help: a redundant arm whose closed form holds the
    /// free joint where the seed has it. A numeric solver moves every joint from its seed
    /// already, and extra steps only cost it time (the Panda: median 5 → 26 ms, no gain).
    pub fn explicit_self_motion(&self) -> bool {
        self.redundant() && matches!(self.local, Ik::Analytic(_))
    }

    /// A step along the self-motion: the free joint moved at random by up to 3/4 of ε2 from
    /// `q`, the other joints solved nearest `q` for `target`.
    pub fn ik_self_motion(
        &mut self,
        target: &Pose,
        rho: &[Real],
        q: &[Real],
        rng: &mut Pcg64Mcg,
        out: &mut [Real],
    ) -> bool {
        let Some(&f) = self.local.free_joints().first() else {
            return false;
        };
        let mut seed = std::mem::take(&mut self.seed_buf);
        seed.clear();
        seed.extend_from_slice(q);
        let j = &self.problem.robot.tree.active[f];
        let w = 0.75 * self.opts.bounds.epsilon2;
        seed[f] = (q[f] + rand::Rng::random_range(rng, -w..=w)).clamp(j.lower, j.upper);
        let ok = self.ik_near(target, rho, &seed, out);
        self.seed_buf = seed;
        ok
    }

    /// Every collision-free solution (the scene's solver), at most `max` of them: the ones
    /// clear of the joint limits first, and among equals each the farthest (in joint space)
    /// from those already chosen.
    pub fn ik_all(&mut self, target: &Pose, rho: &[Real], max: usize, out: &mut Solutions) {
        let mut all = Solutions::new(self.dof);
        if !self.tip_blocked(target) {
            self.solve(Solver::Full, target, rho, |ik, t, ws, accept| {
                ik.solve_all(t, ws, accept, &mut all)
            });
        }
        let n = all.len();
        let pen: Vec<Real> = (0..n).map(|i| self.limit_penalty(all.get(i))).collect();
        // Clearest of the limits first (penalties compared in bands of `PENALTY_BAND`);
        // within a band, the solution farthest from those already taken: solutions of a
        // swept free joint come in runs along the self-motion that share their fate, and a
        // search given the next solution of a run learns little it did not know.
        let band = |i: usize| Self::band_of(pen[i]);
        let mut nearest = vec![Real::INFINITY; n];
        let mut taken = vec![false; n];
        out.clear();
        for _ in 0..max.min(n) {
            let pick = (0..n).filter(|&i| !taken[i]).min_by(|&a, &b| {
                band(a)
                    .total_cmp(&band(b))
                    .then(nearest[b].total_cmp(&nearest[a]))
                    .then(a.cmp(&b))
            });
            let Some(p) = pick else { break };
            taken[p] = true;
            out.push_distinct(all.get(p), 0.0);
            for i in 0..n {
                if !taken[i] {
                    nearest[i] = nearest[i].min(dist(all.get(i), all.get(p)));
                }
            }
        }
    }

    /// Root configurations for a grasp: every solution (clearest of the limits first, at
    /// most `max`) when the closed form gives them (a free joint swept); with a numeric
    /// solver, whose `solve_all` is a costly many-start search, the solution nearest home
    /// that a few restarts find, so that the search moves on to other grasps quickly.
    pub fn roots(&mut self, target: &Pose, rho: &[Real], max: usize, out: &mut Solutions) {
        if matches!(self.full, Ik::Analytic(_)) {
            self.ik_all(target, rho, max, out);
            return;
        }
        out.clear();
        let home = std::mem::take(&mut self.seed_buf);
        let mut home = home;
        home.clear();
        home.extend_from_slice(&self.problem.home);
        let mut sol = vec![0.0; self.dof];
        if self.ik_reach(target, rho, &home, &mut sol) {
            out.push_distinct(&sol, 0.0);
        }
        self.seed_buf = home;
    }

    /// How far into the limit band `q` is, summed over joints (0: clear of every limit).
    pub fn limit_penalty(&self, q: &[Real]) -> Real {
        let band = self.opts.limit_band;
        self.problem
            .robot
            .tree
            .active
            .iter()
            .zip(q)
            .map(|(j, &v)| (band - (v - j.lower).min(j.upper - v)).max(0.0))
            .sum()
    }

    /// [`Search::limit_penalty`] in bands of `PENALTY_BAND` (0: clear of every limit), the
    /// order in which roots are preferred.
    pub fn limit_band_of(&self, q: &[Real]) -> Real {
        Self::band_of(self.limit_penalty(q))
    }

    fn band_of(penalty: Real) -> Real {
        (penalty / PENALTY_BAND).floor()
    }

    /// Whether the arm at `q` with the object at `rho` is collision-free (with the contacts
    /// `allow` permits), counted.
    /// Whether the robot at (q, rho) keeps the clearance from the obstacles, the object
    /// and the items ([`crate::collision::CollisionOptions::clearance`]; distances only:
    /// call it on a configuration known to be collision-free).
    pub fn keeps_clearance(&mut self, q: &[Real], rho: &[Real]) -> bool {
        let w = &self.problem.world;
        let gap = w.clearance();
        if gap <= 0.0 {
            return true;
        }
        w.place(&self.base, q, rho, &mut self.cd);
        w.placed_clearance(&self.cd, w.margin + gap)
            .is_none_or(|c| c.0 > w.margin + gap)
    }

    pub fn config_free(&mut self, q: &[Real], rho: &[Real]) -> bool {
        self.stats.collision_checks += 1;
        !self
            .problem
            .world
            .in_collision_with(&self.base, q, rho, &mut self.cd, self.allow)
    }

    /// Whether the straight edge from (qa, rho_a) to (qb, rho_b), arm and object moved
    /// together, is free at every interior point the validator checks
    /// ([`Problem::edge_free`]). Endpoints are checked by the IK filter.
    pub fn edge_free(&mut self, qa: &[Real], rho_a: &[Real], qb: &[Real], rho_b: &[Real]) -> bool {
        let before = self.edge.checks;
        self.edge.allow = self.allow;
        let free = self.problem.edge_free(
            &self.base,
            qa,
            rho_a,
            qb,
            rho_b,
            self.opts.bounds.edge_resolution,
            &mut self.edge,
        );
        self.stats.collision_checks += self.edge.checks - before;
        free
    }

    /// Why no plan can exist at all: the object hits an obstacle along the task
    /// ([`PlanStatus::InvalidTask`]), or the robot's fixed links are blocked at this base
    /// ([`PlanStatus::InvalidStart`], see [`start_blocked`]).
    pub fn unplannable(&mut self) -> Option<PlanStatus> {
        if let Some(c) = self.problem.task_collision() {
            return Some(PlanStatus::InvalidTask {
                reason: c.to_string(),
            });
        }
        start_blocked(self.problem, &self.base, &mut self.cd)
            .map(|reason| PlanStatus::InvalidStart { reason })
    }

    /// The one reachability (feasibility) pass of the planners: at each object configuration
    /// of `points`, one grasp with a collision-free IK solution reached from home (the
    /// previous point's grasp tried first, then the grasps in `order`, then the rest; at the
    /// last point, when `contact_last`, the contact grasps in their order). `world[i]` holds
    /// the grasps' world poses at point `i` when the caller has them (an empty one is left
    /// empty: the pass computes the poses of the grasps it tries), and `unreachable[i][g]`
    /// records the grasps found without a solution, for the search that follows. A point
    /// without such a grasp makes the task impossible, except, when `one_gap`, a single
    /// interior point between two reachable ones (a path that moves the object by up to two
    /// lattice spacings can step over it). Returns each point's grasp, or the status to end
    /// with (no solution, naming the point; or stopped).
    pub fn reachability(
        &mut self,
        points: &[Vec<Real>],
        contact_last: bool,
        one_gap: bool,
        order: &[usize],
        world: &mut [Vec<Pose>],
        unreachable: &mut [Vec<bool>],
    ) -> std::result::Result<Vec<Option<usize>>, PlanStatus> {
        let n = points.len();
        let last = n - 1;
        let m = self.grasps.grasps.len();
        let home = self.problem.home.clone();
        let mut q = vec![0.0; self.dof];
        let mut prev = order.first().copied().unwrap_or(0);
        let mut found: Vec<Option<usize>> = vec![None; n];
        let mut preferred = vec![false; m];
        for &g in order {
            preferred[g] = true;
        }
        for i in 0..n {
            if self.report_due() {
                self.report(&format!("reachability pass: step {i} of {last}"));
            }
            if let Some(r) = self.term.reached(self.stats.expansions) {
                return Err(self.stopped(r, "during the reachability pass"));
            }
            // The grasps' world poses: from the caller's cache when it holds them, else
            // computed for the grasps tried (usually one or two of hundreds).
            let task = world[i].is_empty().then(|| self.task(&points[i]));
            let contact_only = contact_last && i == last;
            let pool: Vec<usize> = if contact_only {
                self.grasps.contact.clone()
            } else {
                std::iter::once(prev)
                    .chain(order.iter().copied().filter(|&g| g != prev))
                    .chain((0..m).filter(|&g| g != prev && !preferred[g]))
                    .collect()
            };
            for g in pool {
                if unreachable[i][g] {
                    continue;
                }
                let target = match &task {
                    Some(t) => t * self.grasps.grasps[g],
                    None => world[i][g],
                };
                if self.ik_reach(&target, &points[i], &home, &mut q) {
                    found[i] = Some(g);
                    prev = g;
                    break;
                }
                unreachable[i][g] = true;
            }
            let gap =
                found[i].is_none() && (!one_gap || i == 0 || i == last || found[i - 1].is_none());
            if gap {
                let what = if contact_only {
                    "no contact grasp"
                } else {
                    "no grasp"
                };
                return Err(PlanStatus::NoSolution {
                    reason: format!(
                        "{what} has a collision-free IK solution at rho = {} (step {i} of {last}){}",
                        fmt_rho(&points[i]),
                        if one_gap && i != 0 && i != last {
                            " nor at the step before: the object cannot be moved past it"
                        } else {
                            ""
                        }
                    ),
                });
            }
        }
        Ok(found)
    }

    /// Whether a progress line is wanted now (a sink is set and 0.2 s have passed).
    pub fn report_due(&self) -> bool {
        self.term.progress.is_some()
            && self
                .reported
                .is_none_or(|t| t.elapsed().as_secs_f64() >= 0.2)
    }

    /// Sends a progress line (with the time and counters so far) to the sink, if any.
    pub fn report(&mut self, what: &str) {
        if let Some(p) = &self.term.progress {
            p(&format!(
                "{:8.3} s  {} expansions, {} IK calls, {} collision checks: {what}",
                self.started.elapsed().as_secs_f64(),
                self.stats.expansions,
                self.stats.ik_calls,
                self.stats.collision_checks
            ));
            self.reported = Some(Instant::now());
        }
    }

    /// The stop status for a termination reason, with what was done.
    pub fn stopped(&self, why: super::StopReason, progress: &str) -> PlanStatus {
        let what = match why {
            super::StopReason::Time => format!(
                "time limit of {:.3} s reached",
                self.term.time_limit.map_or(0.0, |t| t.as_secs_f64())
            ),
            super::StopReason::Expansions => format!(
                "expansion limit of {} reached",
                self.term.max_expansions.unwrap_or(0)
            ),
            super::StopReason::Cancelled => "cancelled".to_string(),
        };
        PlanStatus::Timeout {
            reason: format!("{what}; {progress}"),
        }
    }

    /// The finished plan.
    pub fn finish(mut self, status: PlanStatus, steps: Vec<Step>, req: &PlanRequest) -> Plan {
        self.stats.seconds = self.started.elapsed().as_secs_f64();
        Plan {
            scene: self.problem.name.clone(),
            fingerprint: String::new(),
            status,
            steps,
            base: self.base,
            joint_names: self.problem.robot.tree.joint_names(),
            planner: req.planner.name().to_string(),
            seed: req.seed,
            stats: self.stats,
        }
    }
}

pub(crate) use crate::math::joint_distance as dist;

/// A hash of `q` quantized at `cell` (memo keys of failed search nodes).
pub(crate) fn q_key(q: &[Real], cell: Real) -> u64 {
    let mut h: u64 = 0xcbf29ce484222325;
    for &v in q {
        let k = (v / cell).round() as i64 as u64;
        h ^= k;
        h = h.wrapping_mul(0x100000001b3);
        h ^= h >> 29;
    }
    h
}

/// "[0.785]"-style text of an object configuration.
/// Why no plan can start with the base at `base`, if the robot's fixed links (those no joint
/// moves) touch an obstacle or the object at the start: the colliding pair.
pub fn start_blocked(problem: &Problem, base: &Pose, cd: &mut CollisionData) -> Option<String> {
    let tree = &problem.robot.tree;
    let fixed: HashSet<&str> = (0..tree.links.len())
        .filter(|&l| {
            let mut k = Some(l);
            while let Some(i) = k {
                if tree.is_moving(i) {
                    return false;
                }
                k = tree.links[i].parent;
            }
            true
        })
        .map(|l| tree.links[l].name.as_str())
        .collect();
    let r = problem
        .world
        .report(base, &problem.home, &problem.start, cd);
    r.contacts
        .iter()
        .find(|c| c.b_group != Group::Robot && fixed.contains(c.a.as_str()))
        .map(|c| {
            format!(
                "the robot's base link `{}` is inside {} `{}` ({:.3} m deep)",
                c.a,
                if c.b_group == Group::Object {
                    "the object's link"
                } else {
                    "obstacle"
                },
                c.b,
                -c.distance
            )
        })
}

#[cfg(test)]
mod tests {
    use rand::{Rng, SeedableRng};

    use super::*;
    use crate::planning::PlannerKind;
    use crate::scene::{Scene, SceneOptions};

    /// The cached local solve gives the direct solve's answer, bit for bit, for repeated
    /// targets and seeds, in both caching modes, and keeps targets under different allowed
    /// contacts apart.
    #[test]
    fn the_solution_cache_answers_as_the_direct_solve() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/scenes");
        let s = Scene::load(dir.join("puma-cupboard.toml"), &SceneOptions::default()).unwrap();
        let g = GraspSet::load(&s, &s.grasp_cache_path().unwrap()).unwrap();
        let req = PlanRequest::new(PlannerKind::Randomized, &s.planner);
        let term = Termination::new(None, None);
        let mut search = Search::new(&s, &g, &req, &term).unwrap();
        assert!(
            search.cache.is_some(),
            "the Puma's closed form has no free joint"
        );
        let levels = search.levels();
        let mut rng = Pcg64Mcg::seed_from_u64(7);
        let mut world = Vec::new();
        let mut sols = Solutions::new(search.dof);
        let (mut a, mut b) = (vec![0.0; search.dof], vec![0.0; search.dof]);
        let (mut answered, mut cached) = (0, 0);
        for round in 0..3000 {
            // Few distinct targets, so that most queries repeat one.
            let rho = levels[rng.random_range(0..4)].clone();
            search.world_grasps(&rho, &mut world);
            let target = world[rng.random_range(0..12)];
            search.allow = if round % 3 == 0 {
                Contacts::HandOnHandle
            } else {
                Contacts::All
            };
            if round == 1500 {
                search.stats.ik_calls = EAGER_CACHE_AFTER;
            }
            search.ik_all(&target, &rho, 8, &mut sols);
            let seed: Vec<Real> = match sols.len() {
                0 => search.problem.home.clone(),
                n => sols.get(rng.random_range(0..n)).to_vec(),
            }
            .iter()
            .map(|v| v + rng.random_range(-0.3..0.3))
            .collect();
            let direct = search.local_near(&target, &rho, &seed, &mut a);
            let before = search.stats.collision_checks;
            let via = search.ik_near(&target, &rho, &seed, &mut b);
            assert_eq!(direct, via, "round {round}");
            if direct {
                answered += 1;
                assert_eq!(a, b, "round {round}");
            }
            cached += usize::from(search.stats.collision_checks == before);
        }
        assert!(answered > 300, "{answered} answered of 3000");
        assert!(
            cached > 1000,
            "{cached} of 3000 answered without a collision check"
        );
    }
}
