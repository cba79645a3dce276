//! The general numeric solver for any serial chain: Levenberg–Marquardt on the analytic
//! geometric Jacobian (damped least squares in task space, damping adapted per step).
//!
//! Joint limits: a step that would leave the limits is shortened to stay inside, and joints
//! that sit at a limit while the step pushes them out are taken out of the step (an active
//! set), so the iterate is never clamped into another branch. `solve_near` restarts a failed
//! descent first from the [`SeedTable`] entries whose tips lie nearest the target, then from
//! random configurations drawn from a seeded RNG (`Pcg64Mcg`), so results are reproducible.
//! No allocation inside the iteration loop.

use std::sync::Arc;

use nalgebra::{Matrix6, Vector6};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

use super::{
    Accept, IkOptions, IkReport, IkSolver, IkWorkspace, SeedTable, Solutions, clamp_into_limits,
    dist2,
};
use crate::math::{Pose, Real};
use crate::model::RobotModel;

/// The numeric solver. Free joints (for `solve_all` and `sample` on redundant arms) are
/// held while the others are solved.
pub struct NumericIk {
    model: Arc<RobotModel>,
    opts: IkOptions,
    free: Vec<usize>,
    reach: super::Reach,
    /// The restart table, built on the first restart of `solve_near`.
    seeds: std::sync::OnceLock<Box<SeedTable>>,
}

struct Attempt {
    solved: bool,
    dp: Real,
    dr: Real,
    iterations: usize,
}

impl Attempt {
    /// The report of one solution when this attempt converged to a configuration (left in
    /// `ws.q`) that `accept` takes, copied into `out`.
    fn accepted(
        &self,
        ws: &IkWorkspace,
        accept: &mut Accept<'_>,
        out: &mut [Real],
        iterations: usize,
    ) -> Option<IkReport> {
        if !(self.solved && accept(&ws.q)) {
            return None;
        }
        out.copy_from_slice(&ws.q);
        Some(IkReport {
            solved: true,
            solutions: 1,
            position_error: self.dp,
            orientation_error: self.dr,
            iterations,
        })
    }

    /// Keeps this attempt's residual in `best` when it is the smallest so far.
    fn keep_best(&self, best: &mut (Real, Real)) {
        if self.dp + self.dr < best.0 + best.1 {
            *best = (self.dp, self.dr);
        }
    }
}

impl NumericIk {
    pub fn new(model: Arc<RobotModel>, opts: IkOptions, free: Vec<usize>) -> Self {
        let reach = super::Reach::of(&model);
        NumericIk {
            model,
            opts,
            free,
            reach,
            seeds: std::sync::OnceLock::new(),
        }
    }

    fn seeds(&self) -> &SeedTable {
        self.seeds
            .get_or_init(|| Box::new(SeedTable::new(&self.model)))
    }

    /// Free joint indices.
    pub fn free(&self) -> &[usize] {
        &self.free
    }

    /// One LM descent from `ws.q`, holding the joints flagged in `hold` (bit i = joint i).
    fn descend(&self, target: &Pose, ws: &mut IkWorkspace, hold: u64) -> Attempt {
        let m = &*self.model;
        let n = m.dof();
        let IkWorkspace {
            kin,
            q,
            trial,
            best,
            jac,
            ..
        } = ws;
        let (tp, tr) = (
            self.opts.position_tolerance,
            self.opts.orientation_tolerance,
        );
        let limits = &m.tree.active;
        let mut e = task_error(m, target, q, kin);
        let mut cost = e.norm_squared();
        let mut lambda = 1e-3;
        let mut it = 0;
        let mut checkpoint = cost;
        // Once within tolerance, a few more steps polish the answer towards machine
        // precision, so that solutions near singularities agree in joint space too.
        let mut polish = 0;
        while it < self.opts.max_iterations + polish {
            let (dp, dr) = (e.fixed_rows::<3>(0).norm(), e.fixed_rows::<3>(3).norm());
            if dp < tp && dr < tr {
                if polish == 0 {
                    polish = 4;
                }
                if (dp < tp * 1e-4 && dr < tr * 1e-4) || it >= self.opts.max_iterations + polish - 1
                {
                    return Attempt {
                        solved: true,
                        dp,
                        dr,
                        iterations: it,
                    };
                }
            }
            // A stalled descent (a local minimum, or pinned at limits) rarely recovers: every
            // 6 iterations it must have cut the squared error by 4x, else restart.
            if polish == 0 && it > 0 && it % 6 == 0 {
                if cost > 0.25 * checkpoint && cost > 1e-8 {
                    break;
                }
                checkpoint = cost;
            }
            it += 1;
            // Jacobian at the current iterate (its FK is the one left in `kin`).
            m.tip_jacobian(kin);
            jac.copy_from(&kin.jacobian);
            // Active set: held joints out, and joints at a limit that the step pushes outward.
            let mut active = !hold & ((1u64 << n) - 1);
            for (c, lim) in limits.iter().enumerate() {
                if active & (1 << c) == 0 || lim.kind == crate::model::JointKind::Continuous {
                    continue;
                }
                let g = jac.fixed_view::<6, 1>(0, c).dot(&e);
                if (q[c] <= lim.lower + 1e-12 && g < 0.0) || (q[c] >= lim.upper - 1e-12 && g > 0.0)
                {
                    active &= !(1 << c);
                }
            }
            let mut jjt = Matrix6::<Real>::zeros();
            for c in 0..n {
                if active & (1 << c) != 0 {
                    let col = jac.fixed_view::<6, 1>(0, c);
                    jjt += col * col.transpose();
                }
            }
            let mut improved = false;
            for _ in 0..8 {
                let Some(y) = damped_solve(&jjt, lambda, &e) else {
                    lambda *= 10.0;
                    continue;
                };
                // dq = J^T y over the active joints; the largest move capped at 1.0 rad.
                let mut biggest: Real = 0.0;
                for (c, t) in trial.iter_mut().enumerate() {
                    *t = if active & (1 << c) != 0 {
                        jac.fixed_view::<6, 1>(0, c).dot(&y)
                    } else {
                        0.0
                    };
                    biggest = biggest.max(t.abs());
                }
                let scale = if biggest > 1.0 { 1.0 / biggest } else { 1.0 };
                for c in 0..n {
                    // A joint that would cross its limit stops at it (and leaves the active
                    // set next iteration); the others keep their full step.
                    best[c] = q[c] + trial[c] * scale;
                }
                clamp_into_limits(m, best);
                let e_new = task_error(m, target, best, kin);
                let c_new = e_new.norm_squared();
                if c_new < cost {
                    q.copy_from_slice(best);
                    e = e_new;
                    cost = c_new;
                    lambda = (lambda * 0.3).max(1e-12);
                    improved = true;
                    break;
                }
                lambda *= 8.0;
            }
            if !improved {
                break; // a local minimum (or fully polished): the caller checks the tolerance
            }
            // `kin` now holds the FK of the accepted iterate (computed for its error).
        }
        let (dp, dr) = (e.fixed_rows::<3>(0).norm(), e.fixed_rows::<3>(3).norm());
        Attempt {
            solved: dp < tp && dr < tr,
            dp,
            dr,
            iterations: it,
        }
    }

    fn random_into(&self, rng: &mut Pcg64Mcg, q: &mut [Real], hold: u64, keep: &[Real]) {
        for (c, (v, j)) in q.iter_mut().zip(&self.model.tree.active).enumerate() {
            *v = if hold & (1 << c) != 0 {
                keep[c]
            } else {
                rng.random_range(j.lower..=j.upper)
            };
        }
    }

    fn hold_mask(&self) -> u64 {
        self.free.iter().fold(0u64, |m, &f| m | (1 << f))
    }

    fn seed_rng(&self, target: &Pose) -> Pcg64Mcg {
        // Reproducible per target: the same call gives the same answer.
        let t = target.translation.vector;
        let q = target.rotation.coords;
        let mut h: u64 = 0x9E37_79B9_7F4A_7C15;
        for v in [t.x, t.y, t.z, q.x, q.y, q.z, q.w] {
            h = (h ^ v.to_bits()).wrapping_mul(0x0100_0000_01B3);
        }
        Pcg64Mcg::seed_from_u64(h)
    }
}

/// Solves (A + λI) y = b for a symmetric positive semi-definite 6 × 6 `A` by Cholesky
/// factorisation; `None` when A + λI is not positive definite. Written out for the fixed
/// size: nalgebra's generic `cholesky().solve()` took twice as long (199 against 95 ns),
/// and the LM step solves one of these per trial.
fn damped_solve(a: &Matrix6<Real>, lambda: Real, b: &Vector6<Real>) -> Option<Vector6<Real>> {
    let mut l = [[0.0; 6]; 6];
    let mut inv = [0.0; 6];
    for j in 0..6 {
        let (row_j, rest) = l.split_at_mut(j + 1);
        let lj = &mut row_j[j];
        let d = a[(j, j)] + lambda - lj[..j].iter().map(|v| v * v).sum::<Real>();
        // Also refuses NaN.
        if d.is_nan() || d <= 0.0 {
            return None;
        }
        inv[j] = 1.0 / d.sqrt();
        for (i, li) in (j + 1..6).zip(rest.iter_mut()) {
            let s = a[(i, j)]
                - li[..j]
                    .iter()
                    .zip(&lj[..j])
                    .map(|(x, y)| x * y)
                    .sum::<Real>();
            li[j] = s * inv[j];
        }
    }
    // L z = b, then Lᵀ y = z.
    let mut z = [0.0; 6];
    for i in 0..6 {
        let mut s = b[i];
        for k in 0..i {
            s -= l[i][k] * z[k];
        }
        z[i] = s * inv[i];
    }
    let mut y = Vector6::zeros();
    for i in (0..6).rev() {
        let mut s = z[i];
        for k in i + 1..6 {
            s -= l[k][i] * y[k];
        }
        y[i] = s * inv[i];
    }
    Some(y)
}

/// The task-space error (position; rotation vector), base frame; leaves the FK in `kin`.
fn task_error(
    m: &RobotModel,
    target: &Pose,
    q: &[Real],
    kin: &mut crate::model::KinData,
) -> Vector6<Real> {
    let tip = m.tip_kinematics(q, &Pose::identity(), kin);
    let dp = target.translation.vector - tip.translation.vector;
    let dr = (target.rotation * tip.rotation.inverse()).scaled_axis();
    Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z)
}

impl IkSolver for NumericIk {
    fn model(&self) -> &RobotModel {
        &self.model
    }

    fn solve_near(
        &self,
        target: &Pose,
        seed: &[Real],
        ws: &mut IkWorkspace,
        accept: &mut Accept<'_>,
        out: &mut [Real],
    ) -> IkReport {
        if let Some(r) = self.reach.refuse(target, self.opts.position_tolerance) {
            return r;
        }
        let mut rng = self.seed_rng(target);
        let mut iterations = 0;
        let mut best_res = (Real::INFINITY, Real::INFINITY);
        ws.q.copy_from_slice(seed);
        clamp_into_limits(&self.model, &mut ws.q);
        let seed_c: [Real; 64] = {
            let mut a = [0.0; 64];
            a[..seed.len()].copy_from_slice(&ws.q);
            a
        };
        let seed_c = &seed_c[..seed.len()];
        // The seed first; then the seed table's entries whose tips lie nearest the target,
        // the one nearest the seed (in joint space) first; then random configurations. The
        // first accepted solution is the answer.
        let mut cand = [0u32; super::seeds::MAX_CANDIDATES];
        let mut n_cand = 0;
        for attempt in 0..=self.opts.max_restarts {
            if attempt == 1 && self.opts.seed_table {
                let table = self.seeds();
                let k = self.opts.max_restarts.min(cand.len());
                n_cand = table.nearest(target, &mut cand[..k]);
                cand[..n_cand].sort_unstable_by(|&a, &b| {
                    dist2(table.get(a as usize), seed_c)
                        .total_cmp(&dist2(table.get(b as usize), seed_c))
                        .then(a.cmp(&b))
                });
            }
            if attempt > 0 && attempt <= n_cand {
                ws.q.copy_from_slice(self.seeds().get(cand[attempt - 1] as usize));
                clamp_into_limits(&self.model, &mut ws.q);
            } else if attempt > 0 {
                self.random_into(&mut rng, &mut ws.q, 0, seed_c);
            }
            let a = self.descend(target, ws, 0);
            iterations += a.iterations;
            if let Some(r) = a.accepted(ws, accept, out, iterations) {
                return r;
            }
            a.keep_best(&mut best_res);
        }
        IkReport::failed(best_res.0, best_res.1, iterations)
    }

    fn solve_all(
        &self,
        target: &Pose,
        ws: &mut IkWorkspace,
        accept: &mut Accept<'_>,
        out: &mut Solutions,
    ) -> IkReport {
        out.clear();
        if let Some(r) = self.reach.refuse(target, self.opts.position_tolerance) {
            return r;
        }
        let mut rng = self.seed_rng(target);
        let hold = self.hold_mask();
        let mut iterations = 0;
        let mut best_res = (Real::INFINITY, Real::INFINITY);
        let mut keep = vec![0.0; self.model.dof()];
        let free_values: Vec<Vec<Real>> = match self.free.first() {
            None => vec![vec![]],
            Some(&f) => {
                let j = &self.model.tree.active[f];
                let n = ((j.upper - j.lower) / self.opts.free_step).floor() as usize;
                (0..=n)
                    .map(|i| vec![j.lower + i as Real * self.opts.free_step])
                    .collect()
            }
        };
        // A 6-DOF arm: many random attempts. A redundant arm: the free joint swept, each value
        // seeded from the previous value's solutions (continuation along the self-motion
        // manifold), plus a few random attempts to pick up branches that appear on the way.
        let (first_attempts, later_attempts) = if self.free.is_empty() {
            (self.opts.all_attempts * 8, 0)
        } else {
            (self.opts.all_attempts, self.opts.all_attempts.div_ceil(4))
        };
        let dof = self.model.dof();
        let mut previous = Solutions::new(dof);
        let mut current = Solutions::new(dof);
        for (k, fv) in free_values.iter().enumerate() {
            for (i, &f) in self.free.iter().enumerate() {
                keep[f] = fv[i];
            }
            current.clear();
            for p in 0..previous.len() {
                ws.q.copy_from_slice(previous.get(p));
                for &f in &self.free {
                    ws.q[f] = keep[f];
                }
                let a = self.descend(target, ws, hold);
                iterations += a.iterations;
                if a.solved {
                    current.push_distinct(&ws.q, self.opts.dedup_tolerance);
                }
            }
            let attempts = if k == 0 {
                first_attempts
            } else {
                later_attempts
            };
            for _ in 0..attempts {
                self.random_into(&mut rng, &mut ws.q, hold, &keep);
                let a = self.descend(target, ws, hold);
                iterations += a.iterations;
                if a.solved {
                    current.push_distinct(&ws.q, self.opts.dedup_tolerance);
                } else {
                    a.keep_best(&mut best_res);
                }
            }
            for q in current.iter() {
                if accept(q) {
                    out.push_distinct(q, self.opts.dedup_tolerance);
                }
            }
            std::mem::swap(&mut previous, &mut current);
        }
        if out.is_empty() {
            IkReport::failed(best_res.0, best_res.1, iterations)
        } else {
            IkReport {
                solved: true,
                solutions: out.len(),
                position_error: 0.0,
                orientation_error: 0.0,
                iterations,
            }
        }
    }

    fn sample(
        &self,
        target: &Pose,
        near: &[Real],
        rng: &mut Pcg64Mcg,
        ws: &mut IkWorkspace,
        accept: &mut Accept<'_>,
        out: &mut [Real],
    ) -> IkReport {
        if let Some(r) = self.reach.refuse(target, self.opts.position_tolerance) {
            return r;
        }
        let hold = self.hold_mask();
        let r = self.opts.sample_radius;
        let mut iterations = 0;
        let mut best_res = (Real::INFINITY, Real::INFINITY);
        for _ in 0..=self.opts.max_restarts {
            // Free joints moved by at most r; the others start from near and move freely.
            for (c, (v, j)) in ws.q.iter_mut().zip(&self.model.tree.active).enumerate() {
                let jitter = if hold & (1 << c) != 0 { r } else { 0.1 };
                *v = (near[c] + rng.random_range(-jitter..=jitter)).clamp(j.lower, j.upper);
            }
            let a = self.descend(target, ws, hold);
            iterations += a.iterations;
            if let Some(r) = a.accepted(ws, accept, out, iterations) {
                return r;
            }
            a.keep_best(&mut best_res);
        }
        IkReport::failed(best_res.0, best_res.1, iterations)
    }
}
