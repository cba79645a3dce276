//! Closed-form IK for 6R arms with a spherical shoulder (axes 1 and 2 meet) and a spherical
//! wrist (axes 4, 5 and 6 meet), extra joints of a redundant arm held at a free value: the
//! Puma 560, the Manus, and the WAM with joint 3 free. Product of exponentials with the
//! Paden–Kahan subproblems: the elbow from the shoulder–wrist distance (subproblem 3), the
//! shoulder from the wrist centre (subproblem 2), the wrist from the remaining rotation
//! (subproblems 2 and 1). Up to 8 branches per free value; every angle is also tried ±2π
//! where the limits allow, and every solution is verified by FK.

use std::sync::Arc;

use nalgebra::{Translation3, UnitQuaternion};
use rand::Rng;
use rand_pcg::Pcg64Mcg;

use super::subproblems::{sp1, sp2, sp3};
use super::{
    Accept, IkOptions, IkReport, IkSolver, IkWorkspace, Solutions, clamp_into_limits, dist2,
    pose_error, wrap_pi,
};
use crate::math::{Pose, Real, Vec3};
use crate::model::{JointKind, RobotModel};

/// The closed-form solver.
pub struct SphericalWristIk {
    model: Arc<RobotModel>,
    opts: IkOptions,
    free: Vec<usize>,
    /// The six solved joints, in chain order.
    solved: [usize; 6],
    /// For a redundant arm, the numeric solver that `solve_near` and `sample` fall back on
    /// when the free-joint sweep misses a narrow self-motion range.
    fallback: Option<super::NumericIk>,
    /// The frame with every joint at zero, and the first free joint's axis (direction,
    /// point) there: the frame at any free value is this one moved by that joint's screw
    /// motion (product of exponentials), so no forward kinematics runs per solve.
    zero: Frame,
    free_axis: Option<(Vec3, Vec3)>,
    /// Whether the free joint's axis passes through the shoulder centre (the WAM's upper-arm
    /// roll): then the free joint cannot change the shoulder–wrist distance, so whether the
    /// elbow can reach a target is one test for every free value ([`Self::elbow_reaches`]).
    free_through_shoulder: bool,
    /// Whether, besides, the free joint comes before the elbow: then every joint before the
    /// elbow turns the arm about the shoulder centre, and whether the wrist's middle joint
    /// can bend as a target asks is part of that test.
    free_before_elbow: bool,
    /// The range of the cosine between the first and last wrist axes that the middle wrist
    /// joint's limits allow ([`Self::bend_range`]).
    bend_range: (Real, Real),
    reach: super::Reach,
    /// `solve_all`'s sweep: each value of the free joint (its lower limit, then every
    /// `free_step`) with the frame there, built once (`None`: degenerate at that value).
    sweep: Vec<(Real, Option<Frame>)>,
}

/// The twists of the solved joints at a reference configuration.
#[derive(Clone)]
struct Frame {
    w: [Vec3; 6],
    r: [Vec3; 6],
    /// Tip pose at the reference configuration, and its inverse.
    m: Pose,
    m_inv: Pose,
    shoulder: Vec3,
    wrist: Vec3,
}

fn closest_points(p1: &Vec3, d1: &Vec3, p2: &Vec3, d2: &Vec3) -> Option<(Vec3, Vec3)> {
    let w0 = p1 - p2;
    let (a, b, c) = (d1.dot(d1), d1.dot(d2), d2.dot(d2));
    let (d, e) = (d1.dot(&w0), d2.dot(&w0));
    let den = a * c - b * b;
    if den.abs() < 1e-12 {
        return None;
    }
    let s = (b * e - c * d) / den;
    let t = (a * e - b * d) / den;
    Some((p1 + d1 * s, p2 + d2 * t))
}

fn line_distance(p: &Vec3, r: &Vec3, w: &Vec3) -> Real {
    let v = p - r;
    (v - w * w.dot(&v)).norm()
}

/// The screw motion of `theta` about the unit axis `w` through `r`.
#[inline]
fn exp_pose(w: &Vec3, r: &Vec3, theta: Real) -> Pose {
    let rot = UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_unchecked(*w), theta);
    Pose::from_parts(Translation3::from(r - rot * r), rot)
}

/// The free joint of a 7-DOF arm that leaves a closed-form 6R arm, if any.
pub(crate) fn choose_free(model: &Arc<RobotModel>) -> Option<Vec<usize>> {
    match model.dof() {
        6 => Some(vec![]),
        // Joint 3 first: the upper-arm roll, the WAM's usual free joint.
        7 => [2, 0, 1, 3, 4, 5, 6]
            .into_iter()
            .find(|&f| SphericalWristIk::structure(model, &[f]).is_ok())
            .map(|f| vec![f]),
        _ => None,
    }
}

impl SphericalWristIk {
    /// The solver, or the reason the arm does not have this structure.
    pub fn new(model: Arc<RobotModel>, opts: IkOptions, free: Vec<usize>) -> Result<Self, String> {
        let solved = Self::structure(&model, &free)?;
        let fallback = (!free.is_empty() && opts.numeric_fallback)
            .then(|| super::NumericIk::new(model.clone(), opts.clone(), free.clone()));
        let mut kin = model.data();
        let q0 = vec![0.0; model.dof()];
        let zero = frame(&model, &solved, &q0, &mut kin)
            .ok_or("axes 1 and 2 (or 4 and 5) are parallel at the zero configuration")?;
        let free_axis = free.first().map(|&f| {
            let link = model.tree.active[f].link;
            let pose = &kin.poses[link];
            (
                pose.rotation * model.tree.joint_axis(link),
                pose.translation.vector,
            )
        });
        let free_through_shoulder = free_axis.is_some_and(|(w, r)| {
            let scale = 1.0 + zero.r.iter().map(|r| r.norm()).fold(0.0, Real::max);
            line_distance(&zero.shoulder, &r, &w) < 1e-9 * scale
        });
        let free_before_elbow = free_through_shoulder && free.len() == 1 && free[0] < solved[2];
        let reach = super::Reach::of(&model);
        let bend_range = Self::bend_range(&model, &zero, &solved);
        let mut ik = SphericalWristIk {
            reach,
            free_before_elbow,
            bend_range,
            model,
            opts,
            free,
            solved,
            fallback,
            zero,
            free_axis,
            free_through_shoulder,
            sweep: Vec::new(),
        };
        ik.sweep = ik
            .free_values()
            .into_iter()
            .map(|v| (v, ik.frame_at_value(Some(v))))
            .collect();
        Ok(ik)
    }

    /// Free joint indices.
    pub fn free(&self) -> &[usize] {
        &self.free
    }

    /// The frame with the solved joints at zero and the free joint at its value in
    /// `q_ref`: the zero frame's parts beyond the free joint moved by its screw motion.
    fn frame_at(&self, q_ref: &[Real]) -> Option<Frame> {
        self.frame_at_value(self.free.first().map(|&f| q_ref[f]))
    }

    /// [`Self::frame_at`] with the first free joint at `value`.
    fn frame_at_value(&self, value: Option<Real>) -> Option<Frame> {
        let (Some(v), Some(&f), Some((wf, rf))) = (value, self.free.first(), self.free_axis) else {
            return Some(self.zero.clone());
        };
        let e = exp_pose(&wf, &rf, v);
        let z = &self.zero;
        let mut w = z.w;
        let mut r = z.r;
        for (k, &j) in self.solved.iter().enumerate() {
            if j > f {
                w[k] = e.rotation * z.w[k];
                r[k] = (e * nalgebra::Point3::from(z.r[k])).coords;
            }
        }
        let m = e * z.m;
        let (s1, s2) = closest_points(&r[0], &w[0], &r[1], &w[1])?;
        let (w1, w2) = closest_points(&r[3], &w[3], &r[4], &w[4])?;
        Some(Frame {
            w,
            r,
            m,
            m_inv: m.inverse(),
            shoulder: (s1 + s2) / 2.0,
            wrist: (w1 + w2) / 2.0,
        })
    }

    fn structure(model: &RobotModel, free: &[usize]) -> Result<[usize; 6], String> {
        let n = model.dof();
        if n != 6 + free.len() {
            return Err(format!(
                "{n} planned joints with {} free joints does not leave 6",
                free.len()
            ));
        }
        if let Some(j) = model
            .tree
            .active
            .iter()
            .find(|j| j.kind == JointKind::Prismatic)
        {
            return Err(format!("joint `{}` is prismatic", j.name));
        }
        let solved: Vec<usize> = (0..n).filter(|i| !free.contains(i)).collect();
        let solved: [usize; 6] = solved
            .try_into()
            .map_err(|_| "bad free joints".to_string())?;
        // The structure must hold whatever the free values: check at several.
        let mut kin = model.data();
        for v in [0.0_f64, 0.7, -1.3] {
            let mut q = vec![0.0; n];
            for &f in free {
                q[f] = v.clamp(model.tree.active[f].lower, model.tree.active[f].upper);
            }
            let fr = frame(model, &solved, &q, &mut kin)
                .ok_or("axes 1 and 2 (or 4 and 5) are parallel")?;
            let scale = 1.0 + fr.r.iter().map(|r| r.norm()).fold(0.0, Real::max);
            let tol = 1e-9 * scale;
            if line_distance(&fr.shoulder, &fr.r[0], &fr.w[0]) > tol
                || line_distance(&fr.shoulder, &fr.r[1], &fr.w[1]) > tol
            {
                return Err("axes 1 and 2 do not intersect".into());
            }
            for k in 3..6 {
                if line_distance(&fr.wrist, &fr.r[k], &fr.w[k]) > tol {
                    return Err(
                        "axes 4, 5 and 6 do not meet in a point (no spherical wrist)".into(),
                    );
                }
            }
            if line_distance(&fr.shoulder, &fr.r[2], &fr.w[2]) < 1e-6
                || line_distance(&fr.wrist, &fr.r[2], &fr.w[2]) < 1e-6
            {
                return Err("the elbow axis passes through the shoulder or the wrist".into());
            }
        }
        Ok(solved)
    }

    /// Every branch at the free values of `q_ref`, into `out` (the in-limit ones `accept`
    /// takes). With `near = (seed, limit²)`, a branch is dropped as soon as the joints
    /// solved so far put it beyond `limit` of `seed` (squared joint distance, each angle's
    /// nearest in-limit ±2π variant): such a branch can never be the nearest solution within
    /// the limit. Returns how many branches were dropped so.
    fn solve_at_free(
        &self,
        target: &Pose,
        q_ref: &[Real],
        near: Option<(&[Real], Real)>,
        ws: &mut IkWorkspace,
        accept: &mut Accept<'_>,
        out: &mut Solutions,
    ) -> usize {
        if self.free.is_empty() || self.free_axis.is_none() {
            // The zero frame itself (not a copy of it).
            return self.solve_in_frame(&self.zero, target, q_ref, near, ws, accept, out);
        }
        match self.frame_at(q_ref) {
            Some(fr) => self.solve_in_frame(&fr, target, q_ref, near, ws, accept, out),
            None => 0,
        }
    }

    /// [`Self::solve_at_free`] in `fr`, the frame at `q_ref`'s free values.
    #[allow(clippy::too_many_arguments)]
    fn solve_in_frame(
        &self,
        fr: &Frame,
        target: &Pose,
        q_ref: &[Real],
        near: Option<(&[Real], Real)>,
        ws: &mut IkWorkspace,
        accept: &mut Accept<'_>,
        out: &mut Solutions,
    ) -> usize {
        let mut beyond = 0;
        // Squared distance of the free joints from the seed.
        let d0: Real = near.map_or(0.0, |(seed, _)| {
            self.free
                .iter()
                .map(|&f| (q_ref[f] - seed[f]).powi(2))
                .sum()
        });
        let limit = near.map_or(Real::INFINITY, |n| n.1);
        let seed = near.map(|n| n.0);
        let (g_all, p_w, elbows, ne) = Self::elbows(fr, target);
        // Points on axis 6 (fixed by e6) away from the wrist centre, and off it.
        let p = fr.wrist + fr.w[5] * 0.1;
        let perp = if fr.w[5].x.abs() < 0.9 {
            Vec3::x()
        } else {
            Vec3::y()
        };
        let qpt = fr.wrist + fr.w[5].cross(&perp).normalize() * 0.1;
        for &t3 in &elbows[..ne] {
            let Some(d3) = self.term(2, t3, seed).map(|d| d + d0) else {
                continue;
            };
            if d3 > limit {
                beyond += 1;
                continue;
            }
            let e3 = exp_pose(&fr.w[2], &fr.r[2], t3);
            let p1 = super::subproblems::rotate(&fr.w[2], &fr.r[2], t3, &fr.wrist);
            let mut sh = [(0.0, 0.0); 2];
            let ns = sp2(&fr.w[0], &fr.w[1], &fr.shoulder, &p1, &p_w.coords, &mut sh);
            for &(t1, t2) in &sh[..ns] {
                let (Some(a), Some(b)) = (self.term(0, t1, seed), self.term(1, t2, seed)) else {
                    continue;
                };
                let d12 = d3 + a + b;
                if d12 > limit {
                    beyond += 1;
                    continue;
                }
                let e123 = exp_pose(&fr.w[0], &fr.r[0], t1) * exp_pose(&fr.w[1], &fr.r[1], t2) * e3;
                let g = e123.inverse() * g_all; // = e4 e5 e6
                let gp = (g * nalgebra::Point3::from(p)).coords;
                let mut wr = [(0.0, 0.0); 2];
                let nw = sp2(&fr.w[3], &fr.w[4], &fr.wrist, &p, &gp, &mut wr);
                for &(t4, t5) in &wr[..nw] {
                    let (Some(a), Some(b)) = (self.term(3, t4, seed), self.term(4, t5, seed))
                    else {
                        continue;
                    };
                    let d45 = d12 + a + b;
                    if d45 > limit {
                        beyond += 1;
                        continue;
                    }
                    let e45 = exp_pose(&fr.w[3], &fr.r[3], t4) * exp_pose(&fr.w[4], &fr.r[4], t5);
                    let rhs = ((e45.inverse() * g) * nalgebra::Point3::from(qpt)).coords;
                    let t6 = sp1(&fr.w[5], &fr.r[5], &qpt, &rhs).unwrap_or(0.0);
                    let Some(c) = self.term(5, t6, seed) else {
                        continue;
                    };
                    if d45 + c > limit {
                        beyond += 1;
                        continue;
                    }
                    // Verify the branch by its own product of exponentials (the subproblems
                    // are approximate only at degenerate configurations).
                    let tip = e123 * e45 * exp_pose(&fr.w[5], &fr.r[5], t6) * fr.m;
                    let dp = (tip.translation.vector - target.translation.vector).norm();
                    let dr = (tip.rotation * target.rotation.inverse()).angle();
                    if dp < self.opts.position_tolerance && dr < self.opts.orientation_tolerance {
                        self.emit(q_ref, &[t1, t2, t3, t4, t5, t6], ws, accept, out);
                    }
                }
            }
        }
        beyond
    }

    /// The product of the six solved joints' exponentials that `target` asks for, the wrist
    /// centre it puts, and the elbow angles that give that shoulder–wrist distance
    /// (subproblem 3; `ne` of them).
    fn elbows(fr: &Frame, target: &Pose) -> (Pose, nalgebra::Point3<Real>, [Real; 2], usize) {
        let g_all = target * fr.m_inv; // = e1 e2 e3 e4 e5 e6
        let p_w = g_all * nalgebra::Point3::from(fr.wrist);
        let delta = (p_w.coords - fr.shoulder).norm();
        let mut elbows = [0.0; 2];
        let ne = sp3(
            &fr.w[2],
            &fr.r[2],
            &fr.wrist,
            &fr.shoulder,
            delta,
            &mut elbows,
        );
        (g_all, p_w, elbows, ne)
    }

    /// Whether some elbow angle within the elbow's limits puts the wrist centre at the
    /// target's distance from the shoulder (subproblem 3) and, when the free joint comes
    /// before the elbow (`free_before_elbow`), lets the wrist's middle joint bend as the
    /// target asks. Only for a free axis through the shoulder (`free_through_shoulder`),
    /// where both answers are the same for every free value, so that a `false` proves the
    /// target unreachable and no sweep or numeric fallback is run.
    ///
    /// The elbow: a rotation about an axis through the shoulder moves the elbow's axis and
    /// the wrist together and keeps their distances to the shoulder, and the wrist centre's
    /// target does not depend on the free value either.
    ///
    /// The wrist bend: the joints before the elbow make one rotation T about the shoulder
    /// centre S, and T must take the wrist centre (with the elbow at its angle) to the
    /// target's: T is a rotation by some angle about n = (p_w − S)/|p_w − S| after a fixed
    /// one. So the first wrist axis a3 lies on a cone about n, with a3·n the same for every
    /// T, while the last wrist axis a5 is fixed by the target's orientation. Then a3·a5 lies
    /// in [αβ − √((1−α²)(1−β²)), αβ + √((1−α²)(1−β²))] (α = a3·n, β = a5·n), whatever the
    /// free value. On the wrist's side a3·a5 = w3·rot(w4, θ) w5 depends on the middle wrist
    /// angle θ alone: its range over θ's limits is an interval too. No overlap (beyond a
    /// slack for the solver's tolerances): no solution at that elbow angle.
    fn elbow_reaches(&self, target: &Pose) -> bool {
        let z = &self.zero;
        let (g_all, p_w, elbows, ne) = Self::elbows(z, target);
        let in_limits = |t3: &Real| self.term(2, *t3, None).is_some();
        let to_wrist = p_w.coords - z.shoulder;
        let reach = to_wrist.norm();
        if !self.free_before_elbow || reach < 1e-6 {
            return elbows[..ne].iter().any(in_limits);
        }
        let n = to_wrist / reach;
        let a5 = g_all.rotation * z.w[5];
        let beta = a5.dot(&n).clamp(-1.0, 1.0);
        let (c_lo, c_hi) = self.bend_range;
        // The solver accepts a branch within its position and orientation tolerances, and
        // its subproblems admit near-tangent cases: a generous slack (in cosine), so that
        // the test never refuses a target the sweep would solve.
        let slack = 1e-5
            + 4.0 * self.opts.orientation_tolerance
            + 4.0 * self.opts.position_tolerance / reach.max(0.05);
        elbows[..ne].iter().filter(|t| in_limits(t)).any(|&t3| {
            let w_e = super::subproblems::rotate(&z.w[2], &z.r[2], t3, &z.wrist) - z.shoulder;
            let len = w_e.norm();
            if len < 1e-6 {
                return true;
            }
            let axis = nalgebra::Unit::new_normalize(z.w[2]);
            let a3 = nalgebra::Rotation3::from_axis_angle(&axis, t3) * z.w[3];
            let alpha = a3.dot(&(w_e / len)).clamp(-1.0, 1.0);
            let spread = ((1.0 - alpha * alpha) * (1.0 - beta * beta))
                .max(0.0)
                .sqrt();
            alpha * beta - spread <= c_hi + slack && c_lo <= alpha * beta + spread + slack
        })
    }

    /// The range of w3·rot(w4, θ) w5 (zero frame) over the middle wrist joint's limits θ:
    /// P + Q cos θ + R sin θ, at the ends of the range and at its extremes θ = φ and
    /// φ + π (φ = atan2(R, Q)) where some 2π-shift of them lies within the limits.
    fn bend_range(model: &RobotModel, zero: &Frame, solved: &[usize; 6]) -> (Real, Real) {
        let (w3, w4, w5) = (zero.w[3], zero.w[4], zero.w[5]);
        let p = w3.dot(&w4) * w4.dot(&w5);
        let (qc, rs) = (w3.dot(&w5) - p, w3.dot(&w4.cross(&w5)));
        let amp = qc.hypot(rs);
        let lim = &model.tree.active[solved[4]];
        let (lo, hi) = (lim.lower - 1e-9, lim.upper + 1e-9);
        let tau = std::f64::consts::TAU;
        if lim.kind == JointKind::Continuous || hi - lo >= tau {
            return (p - amp, p + amp);
        }
        let c = |t: Real| p + qc * t.cos() + rs * t.sin();
        let (mut c_lo, mut c_hi) = (c(lo).min(c(hi)), c(lo).max(c(hi)));
        let phi = rs.atan2(qc);
        let within = |t: Real| t + ((lo - t) / tau).ceil() * tau <= hi;
        if within(phi) {
            c_hi = p + amp;
        }
        if within(phi + std::f64::consts::PI) {
            c_lo = p - amp;
        }
        (c_lo, c_hi)
    }

    /// Whether `target` is proven out of reach at every free value before any sweep: beyond
    /// the arm's ball, or (free axis through the shoulder) by the elbow and wrist bend test
    /// ([`Self::elbow_reaches`]). A proven target costs the solvers no sweep
    /// and no numeric fallback.
    pub fn proves_unreachable(&self, target: &Pose) -> bool {
        self.out_of_reach(target).is_some()
    }

    /// The failure when `target` is proven out of reach at every free value: beyond the
    /// arm's ball ([`super::Reach`]), or (free axis through the shoulder) by
    /// [`Self::elbow_reaches`].
    fn out_of_reach(&self, target: &Pose) -> Option<IkReport> {
        self.reach
            .refuse(target, self.opts.position_tolerance)
            .or_else(|| {
                (self.free_through_shoulder && !self.elbow_reaches(target))
                    .then(|| IkReport::failed(Real::INFINITY, Real::INFINITY, 0))
            })
    }

    /// Solved joint `k` at angle `a`: `None` when neither `a` nor `a` ± 2π is within the
    /// limits (the test [`Self::emit`] applies, made as soon as the angle is known, so a
    /// branch out of the limits costs none of the subproblems after it); else the squared
    /// distance of its in-limit variant nearest `seed`'s value (0 without a seed).
    #[inline]
    fn term(&self, k: usize, a: Real, seed: Option<&[Real]>) -> Option<Real> {
        let j = self.solved[k];
        let lim = &self.model.tree.active[j];
        let base = wrap_pi(a);
        let to = |c: Real| seed.map_or(0.0, |s| (c - s[j]).powi(2));
        if lim.kind == JointKind::Continuous {
            return Some(to(base));
        }
        let tau = std::f64::consts::TAU;
        let mut best: Option<Real> = None;
        for c in [base - tau, base, base + tau] {
            if c >= lim.lower - 1e-9 && c <= lim.upper + 1e-9 {
                let d = to(c.clamp(lim.lower, lim.upper));
                best = Some(best.map_or(d, |b: Real| b.min(d)));
            }
        }
        best
    }

    /// Writes every in-limit variant (±2π) of one branch, once FK confirms the branch (a
    /// shift by 2π does not change the pose, so variants are not re-verified).
    fn emit(
        &self,
        q_ref: &[Real],
        angles: &[Real; 6],
        ws: &mut IkWorkspace,
        accept: &mut Accept<'_>,
        out: &mut Solutions,
    ) {
        let model = &*self.model;
        ws.q.copy_from_slice(q_ref);
        for (k, &j) in self.solved.iter().enumerate() {
            ws.q[j] = wrap_pi(angles[k]);
        }
        let tau = std::f64::consts::TAU;
        let mut options = [[Real::NAN; 3]; 6];
        for (k, &j) in self.solved.iter().enumerate() {
            let lim = &model.tree.active[j];
            let base = ws.q[j];
            let mut m = 0;
            if lim.kind == JointKind::Continuous {
                options[k][0] = base;
                m = 1;
            } else {
                for c in [base - tau, base, base + tau] {
                    if c >= lim.lower - 1e-9 && c <= lim.upper + 1e-9 {
                        options[k][m] = c.clamp(lim.lower, lim.upper);
                        m += 1;
                    }
                }
            }
            if m == 0 {
                return;
            }
        }
        let mut idx = [0usize; 6];
        loop {
            for (k, &j) in self.solved.iter().enumerate() {
                ws.q[j] = options[k][idx[k]];
            }
            if accept(&ws.q) {
                out.push_distinct(&ws.q, self.opts.dedup_tolerance);
            }
            let mut k = 0;
            loop {
                if k == 6 {
                    return;
                }
                idx[k] += 1;
                if idx[k] < 3 && !options[k][idx[k]].is_nan() {
                    break;
                }
                idx[k] = 0;
                k += 1;
            }
        }
    }

    fn free_values(&self) -> Vec<Real> {
        // One free joint at most in practice (7-DOF); sweep it at free_step.
        let Some(&f) = self.free.first() else {
            return vec![];
        };
        let j = &self.model.tree.active[f];
        let n = ((j.upper - j.lower) / self.opts.free_step).floor() as usize;
        (0..=n)
            .map(|i| j.lower + i as Real * self.opts.free_step)
            .collect()
    }

    /// The accepted solution nearest `seed` (within `near_limit`, if set): candidates
    /// are tried nearest first, so the filter (a collision check) runs as rarely as possible.
    fn best_near(
        &self,
        seed: &[Real],
        sols: &Solutions,
        accept: &mut Accept<'_>,
        out: &mut [Real],
    ) -> bool {
        let limit = self.opts.near_limit.map_or(Real::INFINITY, |w| w * w);
        let mut order: [(Real, usize); 64] = [(0.0, 0); 64];
        let n = sols.len().min(64);
        for (i, slot) in order.iter_mut().enumerate().take(n) {
            *slot = (dist2(sols.get(i), seed), i);
        }
        let order = &mut order[..n];
        order.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        for &(d, i) in order.iter() {
            if d > limit {
                break;
            }
            if accept(sols.get(i)) {
                out.copy_from_slice(sols.get(i));
                return true;
            }
        }
        false
    }

    fn report(
        &self,
        target: &Pose,
        q: &[Real],
        ws: &mut IkWorkspace,
        solved: bool,
        n: usize,
    ) -> IkReport {
        let (dp, dr) = if solved {
            pose_error(&self.model, q, target, &mut ws.kin)
        } else {
            (Real::INFINITY, Real::INFINITY)
        };
        IkReport {
            solved,
            solutions: n,
            position_error: dp,
            orientation_error: dr,
            iterations: 0,
        }
    }
}

fn frame(
    model: &RobotModel,
    solved: &[usize; 6],
    q_ref: &[Real],
    kin: &mut crate::model::KinData,
) -> Option<Frame> {
    let tip = model.tip_kinematics(q_ref, &Pose::identity(), kin);
    let mut w = [Vec3::zeros(); 6];
    let mut r = [Vec3::zeros(); 6];
    for (k, &j) in solved.iter().enumerate() {
        let link = model.tree.active[j].link;
        let pose = &kin.poses[link];
        w[k] = pose.rotation * model.tree.joint_axis(link);
        r[k] = pose.translation.vector;
    }
    let (s1, s2) = closest_points(&r[0], &w[0], &r[1], &w[1])?;
    let (w1, w2) = closest_points(&r[3], &w[3], &r[4], &w[4])?;
    Some(Frame {
        w,
        r,
        m: tip,
        m_inv: tip.inverse(),
        shoulder: (s1 + s2) / 2.0,
        wrist: (w1 + w2) / 2.0,
    })
}

impl IkSolver for SphericalWristIk {
    fn model(&self) -> &RobotModel {
        &self.model
    }

    fn solve_all(
        &self,
        target: &Pose,
        ws: &mut IkWorkspace,
        accept: &mut Accept<'_>,
        out: &mut Solutions,
    ) -> IkReport {
        out.clear();
        let mut q_ref = vec![0.0; self.model.dof()];
        if let Some(r) = self.out_of_reach(target) {
            return r;
        }
        if self.free.is_empty() {
            self.solve_at_free(target, &q_ref, None, ws, accept, out);
        } else {
            for (v, fr) in &self.sweep {
                q_ref[self.free[0]] = *v;
                if let Some(fr) = fr {
                    self.solve_in_frame(fr, target, &q_ref, None, ws, accept, out);
                }
            }
        }
        let n = out.len();
        if n == 0 {
            return IkReport::failed(Real::INFINITY, Real::INFINITY, 0);
        }
        let first = out.get(0).to_vec();
        self.report(target, &first, ws, true, n)
    }

    fn solve_near(
        &self,
        target: &Pose,
        seed: &[Real],
        ws: &mut IkWorkspace,
        accept: &mut Accept<'_>,
        out: &mut [Real],
    ) -> IkReport {
        if let Some(r) = self.out_of_reach(target) {
            return r;
        }
        // The workspace's buffers (no allocation per call); returned below.
        let mut seed_c = std::mem::take(&mut ws.trial);
        seed_c.clear();
        seed_c.extend_from_slice(seed);
        clamp_into_limits(&self.model, &mut seed_c);
        let mut sols = std::mem::take(&mut ws.scratch);
        sols.clear();
        let mut q_ref = std::mem::take(&mut ws.best);
        q_ref.clear();
        q_ref.resize(self.model.dof(), 0.0);
        // Whether the sweep met any solution within the limits (then the numeric fallback,
        // meant for self-motion ranges narrower than the sweep's step, is not run).
        let mut seen = false;
        let found = if let Some(&f) = self.free.first() {
            // Free joint at the seed's value first, then further out in both directions. A
            // direction stops once every solution at a value in it is beyond `near_limit`:
            // along the self-motion the distance from the seed grows with the free joint's
            // change (it is at least that change), so values further out cannot come back
            // within the limit.
            let j = &self.model.tree.active[f];
            let limit = self.opts.near_limit.map_or(Real::INFINITY, |w| w * w);
            let mut found = false;
            let range = self
                .opts
                .near_window
                .unwrap_or(j.upper - j.lower)
                .min(j.upper - j.lower);
            let mut alive = [true, true];
            for k in 0..=(range / self.opts.free_step) as usize {
                for (d, s) in [1.0, -1.0].into_iter().enumerate() {
                    let v = seed_c[f] + s * k as Real * self.opts.free_step;
                    if !alive[d] || v < j.lower || v > j.upper || (k == 0 && s < 0.0) {
                        alive[d] &= k == 0 || (v >= j.lower && v <= j.upper);
                        continue;
                    }
                    q_ref[f] = v;
                    let before = sols.len();
                    let beyond = self.solve_at_free(
                        target,
                        &q_ref,
                        Some((&seed_c, limit)),
                        ws,
                        &mut |_| true,
                        &mut sols,
                    );
                    seen |= beyond > 0 || sols.len() > before;
                    if k > 0 && beyond > 0 && sols.len() == before {
                        alive[d] = false;
                    }
                }
                if !sols.is_empty() && self.best_near(&seed_c, &sols, accept, out) {
                    found = true;
                    break;
                }
                sols.clear();
                if !alive[0] && !alive[1] {
                    break;
                }
            }
            found
        } else {
            let limit = self.opts.near_limit.map_or(Real::INFINITY, |w| w * w);
            self.solve_at_free(
                target,
                &q_ref,
                Some((&seed_c, limit)),
                ws,
                &mut |_| true,
                &mut sols,
            );
            self.best_near(&seed_c, &sols, accept, out)
        };
        ws.scratch = sols;
        ws.trial = seed_c;
        ws.best = q_ref;
        if !found
            && !seen
            && let Some(num) = &self.fallback
        {
            return num.solve_near(target, seed, ws, accept, out);
        }
        self.report(target, out, ws, found, found as usize)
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
        if let Some(r) = self.out_of_reach(target) {
            return r;
        }
        let mut near_c = std::mem::take(&mut ws.trial);
        near_c.clear();
        near_c.extend_from_slice(near);
        clamp_into_limits(&self.model, &mut near_c);
        let mut sols = std::mem::take(&mut ws.scratch);
        let mut q_ref = std::mem::take(&mut ws.best);
        q_ref.clear();
        q_ref.resize(self.model.dof(), 0.0);
        let mut found = false;
        let limit = self.opts.near_limit.map_or(Real::INFINITY, |w| w * w);
        let mut seen = false;
        for _ in 0..self.opts.sample_tries.max(1) {
            sols.clear();
            if let Some(&f) = self.free.first() {
                let j = &self.model.tree.active[f];
                let r = self.opts.sample_radius;
                q_ref[f] = (near_c[f] + rng.random_range(-r..=r)).clamp(j.lower, j.upper);
            }
            let beyond = self.solve_at_free(
                target,
                &q_ref,
                Some((&near_c, limit)),
                ws,
                &mut |_| true,
                &mut sols,
            );
            seen |= beyond > 0 || !sols.is_empty();
            if self.best_near(&near_c, &sols, accept, out) {
                found = true;
                break;
            }
            if self.free.is_empty() {
                break;
            }
        }
        ws.scratch = sols;
        ws.trial = near_c;
        ws.best = q_ref;
        if !found
            && !seen
            && let Some(num) = &self.fallback
        {
            return num.sample(target, near, rng, ws, accept, out);
        }
        self.report(target, out, ws, found, found as usize)
    }
}
