//! Time-optimal parameterization of a joint path under velocity and acceleration limits
//! (TOPP-RA: Pham & Pham 2018, reachability analysis over a grid of the path parameter).
//!
//! Entry points: [`Spline`] (a clamped cubic spline through waypoints, the path q(s)),
//! [`parameterize`] with [`Limits`] → [`Timing`] (ṡ² at each grid point, the time of each,
//! the duration), [`Timing::sample`] (positions, velocities and accelerations at a period).
//!
//! With x = ṡ² and u = s̈, the limits at a grid point are linear in (u, x): |q'ⱼ|²x ≤ vⱼ² and
//! |q'ⱼu + q''ⱼx| ≤ aⱼ (collocation: checked at the grid points). The backward pass computes
//! each grid point's controllable set of x; the forward pass takes the largest admissible u
//! from rest to rest. Each step is a linear program in two variables, solved exactly by its
//! vertices.

use serde::{Deserialize, Serialize};

use super::search::dist;
use crate::error::{Error, Result, check_range};
use crate::math::Real;

/// A clamped cubic spline (zero first derivative at both ends) through waypoints at path
/// parameters `s` (strictly increasing), one cubic per interval and dimension.
#[derive(Debug, Clone, PartialEq)]
pub struct Spline {
    pub s: Vec<Real>,
    /// Waypoints, `dim` values each.
    pub q: Vec<Vec<Real>>,
    /// Second derivatives at the knots, per knot and dimension.
    m: Vec<Vec<Real>>,
}

impl Spline {
    /// The spline through `q` at `s`; with `s = None`, at the cumulative Euclidean distance
    /// between waypoints (repeated waypoints are dropped).
    pub fn new(q: &[Vec<Real>], s: Option<&[Real]>) -> Result<Spline> {
        let bad = |message: String| Error::Invalid {
            what: "path".into(),
            message,
        };
        let dim = q.first().map_or(0, |r| r.len());
        if q.iter()
            .any(|r| r.len() != dim || r.iter().any(|v| !v.is_finite()))
        {
            return Err(bad(
                "waypoints of different lengths or non-finite values".into()
            ));
        }
        let (q, s): (Vec<Vec<Real>>, Vec<Real>) = match s {
            Some(s) => {
                if s.len() != q.len()
                    || s.windows(2)
                        .any(|w| w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater))
                {
                    return Err(bad("path parameters must increase, one per waypoint".into()));
                }
                (q.to_vec(), s.to_vec())
            }
            None => {
                let mut qs = vec![q[0].clone()];
                let mut ss = vec![0.0];
                for w in &q[1..] {
                    let d = dist(qs.last().expect("nonempty"), w);
                    if d > 1e-12 {
                        ss.push(ss.last().expect("nonempty") + d);
                        qs.push(w.clone());
                    }
                }
                (qs, ss)
            }
        };
        if q.len() < 2 {
            return Err(bad("a path needs two distinct waypoints".into()));
        }
        // Clamped spline: solve the tridiagonal system for the knot second derivatives of
        // each dimension (Thomas algorithm).
        let n = q.len();
        let h: Vec<Real> = s.windows(2).map(|w| w[1] - w[0]).collect();
        let mut m = vec![vec![0.0; dim]; n];
        for d in 0..dim {
            let y: Vec<Real> = q.iter().map(|r| r[d]).collect();
            let mut a = vec![0.0; n];
            let mut b = vec![0.0; n];
            let mut c = vec![0.0; n];
            let mut r = vec![0.0; n];
            b[0] = 2.0 * h[0];
            c[0] = h[0];
            r[0] = 6.0 * ((y[1] - y[0]) / h[0]);
            for i in 1..n - 1 {
                a[i] = h[i - 1];
                b[i] = 2.0 * (h[i - 1] + h[i]);
                c[i] = h[i];
                r[i] = 6.0 * ((y[i + 1] - y[i]) / h[i] - (y[i] - y[i - 1]) / h[i - 1]);
            }
            a[n - 1] = h[n - 2];
            b[n - 1] = 2.0 * h[n - 2];
            r[n - 1] = -6.0 * ((y[n - 1] - y[n - 2]) / h[n - 2]);
            for i in 1..n {
                let w = a[i] / b[i - 1];
                b[i] -= w * c[i - 1];
                r[i] -= w * r[i - 1];
            }
            m[n - 1][d] = r[n - 1] / b[n - 1];
            for i in (0..n - 1).rev() {
                m[i][d] = (r[i] - c[i] * m[i + 1][d]) / b[i];
            }
        }
        Ok(Spline { s, q, m })
    }

    /// The path's parameter range end (it starts at `s[0]`).
    pub fn length(&self) -> Real {
        *self.s.last().expect("two knots") - self.s[0]
    }

    /// q(s), q'(s), q''(s) into the three buffers.
    pub fn eval(&self, s: Real, q: &mut [Real], dq: &mut [Real], ddq: &mut [Real]) {
        let k = match self.s.binary_search_by(|x| x.total_cmp(&s)) {
            Ok(i) => i.min(self.s.len() - 2),
            Err(i) => i.clamp(1, self.s.len() - 1) - 1,
        };
        let h = self.s[k + 1] - self.s[k];
        let (t0, t1) = (s - self.s[k], self.s[k + 1] - s);
        for d in 0..q.len() {
            let (m0, m1) = (self.m[k][d], self.m[k + 1][d]);
            let (y0, y1) = (self.q[k][d], self.q[k + 1][d]);
            q[d] = m0 * t1.powi(3) / (6.0 * h)
                + m1 * t0.powi(3) / (6.0 * h)
                + (y0 / h - m0 * h / 6.0) * t1
                + (y1 / h - m1 * h / 6.0) * t0;
            dq[d] = -m0 * t1 * t1 / (2.0 * h) + m1 * t0 * t0 / (2.0 * h) - (y0 / h - m0 * h / 6.0)
                + (y1 / h - m1 * h / 6.0);
            ddq[d] = m0 * t1 / h + m1 * t0 / h;
        }
    }
}

/// Velocity and acceleration limits per dimension (symmetric).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Limits {
    pub velocity: Vec<Real>,
    pub acceleration: Vec<Real>,
}

impl Limits {
    fn validate(&self, dim: usize) -> Result<()> {
        if self.velocity.len() != dim || self.acceleration.len() != dim {
            return Err(Error::Dimension {
                what: "velocity and acceleration limits".into(),
                expected: dim,
                got: self.velocity.len().min(self.acceleration.len()),
            });
        }
        for (i, (&v, &a)) in self.velocity.iter().zip(&self.acceleration).enumerate() {
            check_range("<limits>", &format!("velocity[{i}]"), v, 1e-9, 1e6)?;
            check_range("<limits>", &format!("acceleration[{i}]"), a, 1e-9, 1e7)?;
        }
        Ok(())
    }
}

/// One sample of a timed path: time, q, q̇, q̈.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    pub t: Real,
    pub q: Vec<Real>,
    pub qd: Vec<Real>,
    pub qdd: Vec<Real>,
}

/// The parameterization on the grid: ṡ² and the time at each grid point.
#[derive(Debug, Clone, PartialEq)]
pub struct Timing {
    pub grid: Vec<Real>,
    /// ṡ² at each grid point.
    pub x: Vec<Real>,
    /// s̈ on each interval (constant).
    pub u: Vec<Real>,
    /// Time at each grid point.
    pub t: Vec<Real>,
}

impl Timing {
    pub fn duration(&self) -> Real {
        *self.t.last().expect("a grid")
    }

    /// (s, ṡ, s̈) at time `time` (clamped to the duration).
    pub fn at(&self, time: Real) -> (Real, Real, Real) {
        let time = time.clamp(0.0, self.duration());
        let i = match self.t.binary_search_by(|x| x.total_cmp(&time)) {
            Ok(i) => i.min(self.t.len() - 2),
            Err(i) => i.clamp(1, self.t.len() - 1) - 1,
        };
        let tau = time - self.t[i];
        let sd0 = self.x[i].max(0.0).sqrt();
        let s = (self.grid[i] + sd0 * tau + 0.5 * self.u[i] * tau * tau).min(self.grid[i + 1]);
        (s, (sd0 + self.u[i] * tau).max(0.0), self.u[i])
    }

    /// Samples every `period` seconds from 0 to the duration (both ends included): time,
    /// q, q̇, q̈ along `path`.
    pub fn sample(&self, path: &Spline, period: Real) -> Vec<Sample> {
        let n = (self.duration() / period).ceil() as usize;
        let dim = path.q[0].len();
        let (mut q, mut dq, mut ddq) = (vec![0.0; dim], vec![0.0; dim], vec![0.0; dim]);
        (0..=n)
            .map(|k| {
                let time = (k as Real * period).min(self.duration());
                let (s, sd, sdd) = self.at(time);
                path.eval(s, &mut q, &mut dq, &mut ddq);
                let v: Vec<Real> = dq.iter().map(|d| d * sd).collect();
                let a: Vec<Real> = dq
                    .iter()
                    .zip(&ddq)
                    .map(|(d, dd)| dd * sd * sd + d * sdd)
                    .collect();
                Sample {
                    t: time,
                    q: q.clone(),
                    qd: v,
                    qdd: a,
                }
            })
            .collect()
    }
}

/// One constraint α·u + β·x ≤ γ.
type Row = (Real, Real, Real);

/// max or min of x subject to the rows (u free), or None when infeasible: the feasible x
/// are where h(x) = min over rows with α > 0 of the u bound − max over rows with α < 0 of
/// the u bound is ≥ 0 (a concave piecewise-linear function) within the rows' bounds on x.
/// From the x bound, Newton steps on h's active pieces reach its outermost root (each step
/// lands between the root and the current point). O(rows) per step, a few steps.
fn lp_x(rows: &[Row], maximize: bool) -> Option<Real> {
    let (mut x_lo, mut x_hi): (Real, Real) = (0.0, 1e12);
    for &(a, b, g) in rows {
        if a == 0.0 {
            if b > 0.0 {
                x_hi = x_hi.min(g / b);
            } else if b < 0.0 {
                x_lo = x_lo.max(g / b);
            } else if g < 0.0 {
                return None;
            }
        }
    }
    if x_lo > x_hi + 1e-12 {
        return None;
    }
    // h at x with its active pieces: (h, slope of the upper piece, of the lower piece,
    // their values and slopes to intersect).
    let eval = |x: Real, leftward: bool| {
        let (mut up, mut up_s, mut up_k) = (Real::INFINITY, 0.0, usize::MAX);
        let (mut lo, mut lo_s, mut lo_k) = (Real::NEG_INFINITY, 0.0, usize::MAX);
        for (k, &(a, b, g)) in rows.iter().enumerate() {
            if a == 0.0 {
                continue;
            }
            let v = (g - b * x) / a;
            let sl = -b / a;
            let tie = |c: Real| (v - c).abs() <= 1e-12 * (1.0 + v.abs());
            if a > 0.0 {
                // The piece that is smallest on the side we move to.
                if v < up && !tie(up) || tie(up) && (if leftward { sl > up_s } else { sl < up_s }) {
                    (up, up_s, up_k) = (v, sl, k);
                }
            } else if v > lo && !tie(lo)
                || tie(lo) && (if leftward { sl < lo_s } else { sl > lo_s })
            {
                (lo, lo_s, lo_k) = (v, sl, k);
            }
        }
        (up, up_s, up_k, lo, lo_s, lo_k)
    };
    let mut x = if maximize { x_hi } else { x_lo };
    for _ in 0..rows.len() + 4 {
        let (up, up_s, up_k, lo, lo_s, lo_k) = eval(x, maximize);
        let h = up - lo;
        if h >= -1e-12 * (1.0 + up.abs().max(lo.abs())) {
            return (x >= x_lo - 1e-12 && x <= x_hi + 1e-12).then_some(x.clamp(x_lo, x_hi));
        }
        let slope = up_s - lo_s;
        // Moving left (maximize), h grows only where its slope is negative; moving right
        // (minimize), where it is positive. Otherwise h < 0 on that whole side: infeasible.
        if (maximize && slope >= 0.0) || (!maximize && slope <= 0.0) {
            return None;
        }
        // The two active pieces' intersection, from the rows themselves (exact, whatever
        // the magnitude of the x it starts from).
        let ((a1, b1, g1), (a2, b2, g2)) = (rows[up_k], rows[lo_k]);
        x = (g1 / a1 - g2 / a2) / (b1 / a1 - b2 / a2);
        if x < x_lo - 1e-9 || x > x_hi + 1e-9 {
            return None;
        }
    }
    lp_x_vertices(rows, maximize)
}

/// The same LP by enumerating vertices (O(rows³)): the reference the fast one is tested
/// against, and its fallback.
fn lp_x_vertices(rows: &[Row], maximize: bool) -> Option<Real> {
    let feasible = |u: Real, x: Real| rows.iter().all(|&(a, b, g)| a * u + b * x <= g + 1e-9);
    let mut best: Option<Real> = None;
    for i in 0..rows.len() {
        for j in i + 1..rows.len() {
            let (a1, b1, g1) = rows[i];
            let (a2, b2, g2) = rows[j];
            let det = a1 * b2 - a2 * b1;
            if det.abs() < 1e-14 {
                continue;
            }
            let u = (g1 * b2 - g2 * b1) / det;
            let x = (a1 * g2 - a2 * g1) / det;
            if feasible(u, x) {
                best = Some(match best {
                    None => x,
                    Some(b) if maximize => b.max(x),
                    Some(b) => b.min(x),
                });
            }
        }
    }
    best
}

/// The constraint rows of interval i (from grid point `s` to `s + delta`) in (u, x_i):
/// the limits at s, and the limits at s + delta with x_{i+1} = x_i + 2Δu (the
/// interpolation scheme: the constraints hold at both ends of every interval).
fn rows_at(
    path: &Spline,
    lim: &Limits,
    s: Real,
    delta: Real,
    rows: &mut Vec<Row>,
    buf: &mut [Vec<Real>; 3],
) {
    rows.clear();
    rows.push((0.0, -1.0, 0.0)); // x ≥ 0
    for (end, at) in [(false, s), (true, s + delta)] {
        if end && at > path.s[0] + path.length() + 1e-12 {
            continue;
        }
        let [q, dq, ddq] = &mut *buf;
        path.eval(at.min(path.s[0] + path.length()), q, dq, ddq);
        // At the interval's end x' = x + 2Δu: a row (α, β, γ) becomes (α + 2Δβ, β, γ).
        let k = if end { 2.0 * delta } else { 0.0 };
        for j in 0..dq.len() {
            let (d, dd) = (dq[j], ddq[j]);
            if d * d > 1e-18 {
                let v2 = lim.velocity[j] * lim.velocity[j];
                rows.push((k * d * d, d * d, v2));
            }
            rows.push((d + k * dd, dd, lim.acceleration[j]));
            rows.push((-d - k * dd, -dd, lim.acceleration[j]));
        }
    }
    // Keep the LP bounded in u when no joint moves here.
    rows.push((1.0, 0.0, 1e9));
    rows.push((-1.0, 0.0, 1e9));
}

/// The time-optimal parameterization of `path` from rest to rest on a uniform grid of
/// `intervals` intervals (at least 2), or an error naming what cannot be done (limits of
/// zero, a path the limits cannot follow).
pub fn parameterize(path: &Spline, limits: &Limits, intervals: usize) -> Result<Timing> {
    let dim = path.q[0].len();
    limits.validate(dim)?;
    check_range("<timing>", "intervals", intervals as Real, 2.0, 1e6)?;
    let s0 = path.s[0];
    let len = path.length();
    let grid: Vec<Real> = (0..=intervals)
        .map(|i| s0 + len * i as Real / intervals as Real)
        .collect();
    let delta = len / intervals as Real;
    let n = intervals;
    let mut buf = [vec![0.0; dim], vec![0.0; dim], vec![0.0; dim]];
    let mut rows = Vec::new();
    // Backward pass: controllable sets [lo, hi] of x, ending at rest.
    let mut lo = vec![0.0; n + 1];
    let mut hi = vec![0.0; n + 1];
    for i in (0..n).rev() {
        rows_at(path, limits, grid[i], delta, &mut rows, &mut buf);
        // lo[i+1] ≤ x + 2Δu ≤ hi[i+1]
        rows.push((2.0 * delta, 1.0, hi[i + 1]));
        rows.push((-2.0 * delta, -1.0, -lo[i + 1]));
        match (lp_x(&rows, true), lp_x(&rows, false)) {
            (Some(h), Some(l)) => {
                hi[i] = h.max(0.0);
                lo[i] = l.max(0.0);
            }
            _ => {
                return Err(Error::Invalid {
                    what: "time parameterization".into(),
                    message: format!(
                        "the limits cannot bring the path to rest from s = {:.4}",
                        grid[i]
                    ),
                });
            }
        }
    }
    if lo[0] > 1e-12 {
        return Err(Error::Invalid {
            what: "time parameterization".into(),
            message: "the path cannot start from rest under these limits".into(),
        });
    }
    // Forward pass: from rest, the largest admissible u at each grid point.
    let mut x = vec![0.0; n + 1];
    let mut u = vec![0.0; n];
    for i in 0..n {
        rows_at(path, limits, grid[i], delta, &mut rows, &mut buf);
        let xi = x[i];
        let mut umax = (hi[i + 1] - xi) / (2.0 * delta);
        let mut umin = (lo[i + 1] - xi) / (2.0 * delta);
        for &(a, b, g) in &rows {
            if a > 0.0 {
                umax = umax.min((g - b * xi) / a);
            } else if a < 0.0 {
                umin = umin.max((g - b * xi) / a);
            }
        }
        let ui = if umax >= umin { umax } else { umin };
        u[i] = ui;
        x[i + 1] = (xi + 2.0 * delta * ui).clamp(lo[i + 1], hi[i + 1]);
        u[i] = (x[i + 1] - xi) / (2.0 * delta);
    }
    let mut t = vec![0.0; n + 1];
    for i in 0..n {
        let v = x[i].sqrt() + x[i + 1].sqrt();
        if v <= 1e-12 {
            return Err(Error::Invalid {
                what: "time parameterization".into(),
                message: format!("the path stalls at s = {:.4}", grid[i]),
            });
        }
        t[i + 1] = t[i] + 2.0 * delta / v;
    }
    Ok(Timing { grid, x, u, t })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spline_interpolates_and_is_clamped() {
        let q = vec![vec![0.0, 1.0], vec![1.0, 0.0], vec![3.0, 2.0]];
        let sp = Spline::new(&q, Some(&[0.0, 1.0, 2.5])).unwrap();
        let (mut a, mut b, mut c) = (vec![0.0; 2], vec![0.0; 2], vec![0.0; 2]);
        for (k, s) in [0.0, 1.0, 2.5].iter().enumerate() {
            sp.eval(*s, &mut a, &mut b, &mut c);
            assert!((a[0] - q[k][0]).abs() < 1e-12 && (a[1] - q[k][1]).abs() < 1e-12);
        }
        sp.eval(0.0, &mut a, &mut b, &mut c);
        assert!(b.iter().all(|v| v.abs() < 1e-12), "{b:?}");
        sp.eval(2.5, &mut a, &mut b, &mut c);
        assert!(b.iter().all(|v| v.abs() < 1e-12), "{b:?}");
    }

    #[test]
    fn a_straight_line_at_the_acceleration_limit_is_bang_bang() {
        // A long straight line with generous velocity: accelerate at a, then decelerate;
        // the duration of a bang-bang profile over distance d is 2·sqrt(d/a). The clamped
        // spline is not a straight line at constant speed, so allow a margin.
        let q = vec![vec![0.0], vec![1.0]];
        let sp = Spline::new(&q, None).unwrap();
        let lim = Limits {
            velocity: vec![100.0],
            acceleration: vec![1.0],
        };
        let t = parameterize(&sp, &lim, 400).unwrap();
        assert!(t.duration() > 2.0 && t.duration() < 3.0, "{}", t.duration());
        for x in t.sample(&sp, 0.004) {
            assert!(
                x.qd[0].abs() <= 100.0 + 1e-6 && x.qdd[0].abs() <= 1.0 + 1e-3,
                "{x:?}"
            );
        }
    }

    #[test]
    fn the_fast_lp_agrees_with_vertex_enumeration() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(9);
        let mut agree = 0;
        for _ in 0..3000 {
            let mut rows: Vec<Row> = vec![(0.0, -1.0, 0.0), (1.0, 0.0, 1e3), (-1.0, 0.0, 1e3)];
            for _ in 0..rng.random_range(1..12) {
                rows.push((
                    rng.random_range(-2.0..2.0),
                    rng.random_range(-2.0..2.0),
                    rng.random_range(-1.0..3.0),
                ));
            }
            if rng.random_bool(0.3) {
                rows.push((0.0, rng.random_range(0.1..2.0), rng.random_range(0.0..5.0)));
            }
            for maximize in [true, false] {
                let (a, b) = (lp_x(&rows, maximize), lp_x_vertices(&rows, maximize));
                match (a, b) {
                    // Unbounded in x: the fast LP stops at its 1e12 cap, vertex enumeration
                    // reports the last vertex; neither is wrong for a bounded use.
                    (Some(x), _) if x >= 1e11 => {}
                    (Some(x), Some(y)) => {
                        assert!((x - y).abs() <= 1e-7 * (1.0 + y.abs()), "{rows:?}: {x} {y}");
                        agree += 1;
                    }
                    (None, None) => {}
                    _ => panic!("{rows:?} maximize {maximize}: {a:?} vs {b:?}"),
                }
            }
        }
        assert!(agree > 1000, "{agree}");
    }

    #[test]
    fn zero_limits_are_refused() {
        let sp = Spline::new(&[vec![0.0], vec![1.0]], None).unwrap();
        let lim = Limits {
            velocity: vec![0.0],
            acceleration: vec![1.0],
        };
        assert!(
            parameterize(&sp, &lim, 10)
                .unwrap_err()
                .to_string()
                .contains("velocity")
        );
    }
}
