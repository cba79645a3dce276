//! Free motion in joint space: bidirectional RRT-Connect with shortcutting, every edge
//! checked at the validator's resolution, the object held at one configuration.
//!
//! Entry points: [`plan_motion`] (from one arm configuration to another) → [`Motion`]
//! (the waypoints, counters, path length before and after shortcutting), or a
//! [`MotionFailure`] saying why not; [`MotionSettings`] (every default documented).
//!
//! Deterministic: the draws come from one named stream ([`crate::rng::Stream::Motion`]) per
//! segment, nearest neighbours are found by a linear scan in insertion order, so the same
//! seed gives the same path on any machine.

use rand::Rng;
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};

use super::Termination;
use super::clearance::{GapCheck, MotionGap, motion_gap};
use super::search::dist;
use crate::error::{Result, check_range};
use crate::math::{Pose, Real};
use crate::problem::Problem;

/// What a free motion's search keeps beyond its gap (m; see [`MotionGap::with_slack`]).
const SEARCH_SLACK: Real = 0.002;

/// Settings of free motions. Defaults in brackets.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MotionSettings {
    /// [20000] RRT-Connect iterations (samples) at most.
    pub max_iterations: usize,
    /// [0.3] Largest joint-space step of one tree extension (rad or m, Euclidean).
    pub step: Real,
    /// [200] Random shortcut attempts on the found path.
    pub shortcut_tries: usize,
    /// [0.01] Largest joint change between collision checks along an edge (the planners').
    pub edge_resolution: Real,
}

impl Default for MotionSettings {
    fn default() -> Self {
        MotionSettings {
            max_iterations: 20_000,
            step: 0.3,
            shortcut_tries: 200,
            edge_resolution: 0.01,
        }
    }
}

impl MotionSettings {
    /// Refuses out-of-range values, naming the allowed range.
    pub fn validate(&self) -> Result<()> {
        let f = "<motion settings>";
        check_range(f, "max_iterations", self.max_iterations as Real, 1.0, 1e8)?;
        check_range(f, "step", self.step, 1e-3, 10.0)?;
        check_range(f, "shortcut_tries", self.shortcut_tries as Real, 0.0, 1e7)?;
        check_range(f, "edge_resolution", self.edge_resolution, 1e-4, 0.5)
    }
}

/// A free motion: waypoints from the start to the goal configuration (both included), every
/// edge between successive waypoints collision-free at the settings' resolution.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Motion {
    pub path: Vec<Vec<Real>>,
    /// Samples drawn.
    pub iterations: usize,
    /// Tree nodes (both trees).
    pub nodes: usize,
    pub collision_checks: usize,
    /// Joint-space length of the path as found and after shortcutting.
    pub length_found: Real,
    pub length: Real,
    pub seconds: Real,
    /// The gap the path keeps from the obstacles, the object and the items
    /// ([`super::motion_gap`]).
    pub gap: MotionGap,
}

/// Why no free motion was found (not an error: the planner's answer).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MotionFailure {
    pub reason: String,
    pub iterations: usize,
    pub collision_checks: usize,
}

/// Joint-space Euclidean length of a path.
pub fn path_length(path: &[Vec<Real>]) -> Real {
    path.windows(2).map(|w| dist(&w[0], &w[1])).sum()
}

struct Tree {
    /// Nodes, `dof` values each.
    q: Vec<Real>,
    parent: Vec<usize>,
    dof: usize,
}

impl Tree {
    fn new(root: &[Real]) -> Self {
        Tree {
            q: root.to_vec(),
            parent: vec![usize::MAX],
            dof: root.len(),
        }
    }
    fn len(&self) -> usize {
        self.parent.len()
    }
    fn node(&self, i: usize) -> &[Real] {
        &self.q[i * self.dof..(i + 1) * self.dof]
    }
    fn nearest(&self, q: &[Real]) -> usize {
        (0..self.len())
            .map(|i| (i, dist(self.node(i), q)))
            .fold(
                (0, Real::INFINITY),
                |b, (i, d)| if d < b.1 { (i, d) } else { b },
            )
            .0
    }
    fn push(&mut self, q: &[Real], parent: usize) -> usize {
        self.q.extend_from_slice(q);
        self.parent.push(parent);
        self.len() - 1
    }
    /// Root first.
    fn path_to(&self, mut i: usize) -> Vec<Vec<Real>> {
        let mut out = Vec::new();
        while i != usize::MAX {
            out.push(self.node(i).to_vec());
            i = self.parent[i];
        }
        out.reverse();
        out
    }
}

struct Checker<'a> {
    base: &'a Pose,
    rho: &'a [Real],
    res: Real,
    gap: GapCheck,
}

impl Checker<'_> {
    fn edge(&mut self, a: &[Real], b: &[Real]) -> bool {
        self.gap.edge(self.base, a, b, self.rho, self.res)
    }
    fn point(&mut self, q: &[Real]) -> bool {
        self.gap.free(self.base, q, self.rho)
    }
}

enum Extend {
    Reached(usize),
    Advanced(usize),
    Trapped,
}

/// A step from the tree's nearest node towards `target`, at most `step` long.
fn extend(tree: &mut Tree, target: &[Real], step: Real, check: &mut Checker<'_>) -> Extend {
    let near = tree.nearest(target);
    let from = tree.node(near).to_vec();
    let d = dist(&from, target);
    let (q, reached) = if d <= step {
        (target.to_vec(), true)
    } else {
        let t = step / d;
        (
            from.iter()
                .zip(target)
                .map(|(a, b)| a + t * (b - a))
                .collect::<Vec<_>>(),
            false,
        )
    };
    if !check.point(&q) || !check.edge(&from, &q) {
        return Extend::Trapped;
    }
    let i = tree.push(&q, near);
    if reached {
        Extend::Reached(i)
    } else {
        Extend::Advanced(i)
    }
}

/// A collision-free free motion of the arm from `from` to `to`, the base at `base` and the
/// object held at `rho`, by RRT-Connect (trees from both ends, each new node pulling the
/// other tree towards it) and random shortcutting, keeping [`motion_gap`] from the
/// obstacles, the object and the items (`problem` as built: its world's exact check plus
/// that gap). Bad input (wrong lengths, values outside
/// the limits, bad settings) is an error; a start or goal in collision, or no path within
/// the iterations or the termination, is a [`MotionFailure`] saying so.
///
/// Edges are checked at the settings' resolution while searching; the path found is then
/// checked at a quarter of it, and an edge that fails there (a corner of the hand clipping
/// a thin panel between two checks: a timed trajectory sampled elsewhere along the edge
/// would find it) is replaced by a motion between its ends planned at the finer resolution
/// (the whole motion is planned again at it when that fails).
#[allow(clippy::too_many_arguments)]
pub fn plan_motion(
    problem: &Problem,
    base: &Pose,
    rho: &[Real],
    from: &[Real],
    to: &[Real],
    settings: &MotionSettings,
    rng: &mut Pcg64Mcg,
    term: &Termination,
) -> Result<std::result::Result<Motion, MotionFailure>> {
    settings.validate()?;
    let tree = &problem.robot.tree;
    tree.check_q(from, "motion start")?;
    tree.check_q(to, "motion goal")?;
    problem.object.check_rho(rho, "motion rho")?;
    let gap = motion_gap(problem, base, rho, from, to);
    // Every piece keeps the whole motion's gap: its ends are the motion's waypoints.
    let piece = |a: &[Real], b: &[Real], settings: &MotionSettings, rng: &mut Pcg64Mcg| {
        plan_piece(
            problem,
            gap,
            (from, to),
            base,
            rho,
            a,
            b,
            settings,
            rng,
            term,
        )
    };
    let m = piece(from, to, settings, rng)?;
    let Ok(found) = &m else {
        return Ok(m);
    };
    let fine = settings.edge_resolution / 4.0;
    let mut check = Checker {
        base,
        rho,
        res: fine,
        gap: GapCheck::with_gap(problem, gap, from, to),
    };
    if found.path.windows(2).all(|w| check.edge(&w[0], &w[1])) {
        return Ok(m);
    }
    let finer = MotionSettings {
        edge_resolution: fine,
        ..settings.clone()
    };
    // Repair each edge that fails at the finer resolution by a motion between its ends
    // planned at that resolution; when one cannot be repaired, plan the whole motion again.
    let Ok(mut motion) = m else {
        unreachable!("checked above")
    };
    let mut path = vec![motion.path[0].clone()];
    for w in motion.path.windows(2) {
        if check.edge(&w[0], &w[1]) {
            path.push(w[1].clone());
            continue;
        }
        match piece(&w[0], &w[1], &finer, rng)? {
            Ok(sub) => path.extend(sub.path.into_iter().skip(1)),
            Err(_) => return piece(from, to, &finer, rng),
        }
    }
    tidy(&mut path, from, to);
    motion.length = path_length(&path);
    motion.path = path;
    motion.collision_checks += check.gap.checks;
    Ok(Ok(motion))
}

/// A free motion from `from` to `to` on the way of one from `whole.0` to `whole.1` (whose
/// gap it keeps).
#[allow(clippy::too_many_arguments)]
fn plan_piece(
    problem: &Problem,
    gap: MotionGap,
    whole: (&[Real], &[Real]),
    base: &Pose,
    rho: &[Real],
    from: &[Real],
    to: &[Real],
    settings: &MotionSettings,
    rng: &mut Pcg64Mcg,
    term: &Termination,
) -> Result<std::result::Result<Motion, MotionFailure>> {
    let tree = &problem.robot.tree;
    let started = std::time::Instant::now();
    let mut check = Checker {
        base,
        rho,
        res: settings.edge_resolution,
        // The search keeps a little more than the gap at its coarse resolution, so that its
        // edges keep the gap when checked finely (an edge that does not is planned again).
        gap: GapCheck::with_gap(problem, gap.with_slack(SEARCH_SLACK), whole.0, whole.1),
    };
    let fail = |reason: String, iterations: usize, check: &Checker<'_>| {
        Ok(Err(MotionFailure {
            reason,
            iterations,
            collision_checks: check.gap.checks,
        }))
    };
    for (what, q) in [("start", from), ("goal", to)] {
        if !tree.within_limits(q) {
            return fail(
                format!("the {what} configuration is outside the joint limits"),
                0,
                &check,
            );
        }
        let mut cd = problem.world.data();
        let r = problem.world.report(base, q, rho, &mut cd);
        if let Some(c) = r.contacts.first() {
            return fail(
                format!(
                    "the {what} configuration collides: `{}` touches `{}` ({:.4} m)",
                    c.a, c.b, c.distance
                ),
                0,
                &check,
            );
        }
    }
    let finish = |mut path: Vec<Vec<Real>>,
                  iterations,
                  nodes,
                  check: &mut Checker<'_>,
                  rng: &mut Pcg64Mcg| {
        let length_found = path_length(&path);
        shortcut(&mut path, settings.shortcut_tries, check, rng);
        tidy(&mut path, from, to);
        Ok(Ok(Motion {
            gap,
            length: path_length(&path),
            length_found,
            path,
            iterations,
            nodes,
            collision_checks: check.gap.checks,
            seconds: started.elapsed().as_secs_f64(),
        }))
    };
    if check.edge(from, to) {
        return finish(vec![from.to_vec(), to.to_vec()], 0, 2, &mut check, rng);
    }
    let limits = tree.limits();
    let mut a = Tree::new(from);
    let mut b = Tree::new(to);
    let mut a_is_start = true;
    let mut sample = vec![0.0; from.len()];
    for it in 1..=settings.max_iterations {
        if term.reached(it).is_some() {
            return fail(format!("stopped after {it} samples"), it, &check);
        }
        for (v, (lo, hi)) in sample.iter_mut().zip(&limits) {
            *v = if hi > lo {
                rng.random_range(*lo..=*hi)
            } else {
                *lo
            };
        }
        let new = match extend(&mut a, &sample, settings.step, &mut check) {
            Extend::Trapped => None,
            Extend::Reached(i) | Extend::Advanced(i) => Some(i),
        };
        if let Some(i) = new {
            let target = a.node(i).to_vec();
            // Connect: the other tree steps towards the new node until it reaches it or is
            // blocked.
            loop {
                match extend(&mut b, &target, settings.step, &mut check) {
                    Extend::Advanced(_) => continue,
                    Extend::Trapped => break,
                    Extend::Reached(j) => {
                        let mut pa = a.path_to(i);
                        let mut pb = b.path_to(j);
                        pb.pop(); // the shared node
                        pb.reverse();
                        pa.extend(pb);
                        if !a_is_start {
                            pa.reverse();
                        }
                        let nodes = a.len() + b.len();
                        return finish(pa, it, nodes, &mut check, rng);
                    }
                }
            }
        }
        std::mem::swap(&mut a, &mut b);
        a_is_start = !a_is_start;
    }
    fail(
        format!(
            "no collision-free path found in {} samples ({} tree nodes)",
            settings.max_iterations,
            a.len() + b.len()
        ),
        settings.max_iterations,
        &check,
    )
}

/// Waypoints closer than 1e-6 (rad or m) to the one kept before them are dropped (a
/// shortcut point interpolated next to a waypoint, a tree node next to its root: near-
/// duplicates make a spline through the path crawl), and the ends are exactly `from` and
/// `to` (an interpolated copy of an end may carry a rounding error of 1e-13).
fn tidy(path: &mut Vec<Vec<Real>>, from: &[Real], to: &[Real]) {
    let mut out: Vec<Vec<Real>> = Vec::with_capacity(path.len());
    for q in path.drain(..) {
        if out.last().is_none_or(|p| dist(p, &q) >= 1e-6) {
            out.push(q);
        }
    }
    if out.len() >= 2 && dist(&out[out.len() - 1], to) < 1e-6 {
        out.pop();
    }
    if out.is_empty() {
        out.push(from.to_vec());
    }
    out[0] = from.to_vec();
    out.push(to.to_vec());
    *path = out;
}

/// Random shortcutting: pick two points on the path (anywhere along its edges) and join
/// them directly when that edge is free.
fn shortcut(path: &mut Vec<Vec<Real>>, tries: usize, check: &mut Checker<'_>, rng: &mut Pcg64Mcg) {
    for _ in 0..tries {
        if path.len() < 3 {
            return;
        }
        let n = path.len() - 1;
        let (i, j) = (rng.random_range(0..n), rng.random_range(0..n));
        let (i, j) = (i.min(j), i.max(j));
        if j == i {
            continue;
        }
        let (ti, tj): (Real, Real) = (rng.random_range(0.0..1.0), rng.random_range(0.0..1.0));
        let lerp = |a: &[Real], b: &[Real], t: Real| -> Vec<Real> {
            a.iter().zip(b).map(|(x, y)| x + t * (y - x)).collect()
        };
        let pa = lerp(&path[i], &path[i + 1], ti);
        let pb = lerp(&path[j], &path[j + 1], tj);
        // The length of the part the shortcut replaces: pa, the waypoints i+1..=j, pb.
        let replaced =
            dist(&pa, &path[i + 1]) + path_length(&path[i + 1..=j]) + dist(&path[j], &pb);
        if dist(&pa, &pb) + 1e-9 >= replaced {
            continue;
        }
        // Every new waypoint and edge is checked: pa and pb lie on checked edges, but
        // between their checked points.
        if check.point(&pa)
            && check.point(&pb)
            && check.edge(&path[i], &pa)
            && check.edge(&pa, &pb)
            && check.edge(&pb, &path[j + 1])
        {
            let mut next = path[..=i].to_vec();
            next.push(pa);
            next.push(pb);
            next.extend_from_slice(&path[j + 1..]);
            next.dedup_by(|x, y| dist(x, y) < 1e-12);
            *path = next;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn path_length_sums_edges() {
        let p = vec![vec![0.0, 0.0], vec![3.0, 4.0], vec![3.0, 5.0]];
        assert!((path_length(&p) - 6.0).abs() < 1e-12);
    }
}
