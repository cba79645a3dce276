//! The object's path over a task: a polyline of waypoints in the object's joint space.
//!
//! Entry points: [`TaskPath::new`] (waypoints, checked), [`TaskPath::straight`],
//! [`TaskPath::sampled`] (the discrete planners' levels: every waypoint exact),
//! [`TaskPath::at`] / [`TaskPath::at_fraction`] (a point by arc length),
//! [`TaskPath::advance`] (a move along the path that stops at the next waypoint),
//! [`TaskPath::param`] (where a configuration lies on the path), [`TaskPath::between`]
//! (the part of the path between two of its points, in either direction).
//!
//! A task with one segment is the paper's straight object path (`start` → `goal`). More
//! segments say the object must follow them: a lever turned before the door swings, with
//! the latch the object model leaves out. Arc length is Euclidean in joint units (rad or
//! m), so a move of r along an axis-aligned segment changes one joint by r.

use crate::error::{Error, Result};
use crate::math::{Real, joint_distance as dist};

/// A polyline in the object's joint space, start to goal.
#[derive(Debug, Clone, PartialEq)]
pub struct TaskPath {
    points: Vec<Vec<Real>>,
    /// Arc length at each point (0 at the start).
    cum: Vec<Real>,
}

/// How far from the polyline a configuration may be and still lie on it (joint units).
pub const ON_PATH: Real = 1e-9;

impl TaskPath {
    /// The straight path from `start` to `goal` (the same number of joints).
    pub fn straight(start: &[Real], goal: &[Real]) -> TaskPath {
        let cum = vec![0.0, dist(start, goal)];
        TaskPath {
            points: vec![start.to_vec(), goal.to_vec()],
            cum,
        }
    }

    /// The path start → `via` → goal, as a built problem holds it (checked when built).
    pub(crate) fn through(start: &[Real], via: &[Vec<Real>], goal: &[Real]) -> TaskPath {
        let mut points = Vec::with_capacity(via.len() + 2);
        points.push(start.to_vec());
        points.extend(via.iter().cloned());
        points.push(goal.to_vec());
        let mut cum = vec![0.0];
        for w in points.windows(2) {
            cum.push(cum.last().unwrap() + dist(&w[0], &w[1]));
        }
        TaskPath { points, cum }
    }

    /// The path through `points` in order. Errors name `what[i]`: fewer than two points,
    /// a point with another number of joints than the first, a non-finite value, or a
    /// point equal to the one before it.
    pub fn new(points: Vec<Vec<Real>>, what: &str) -> Result<TaskPath> {
        if points.len() < 2 {
            return Err(Error::Invalid {
                what: what.into(),
                message: format!(
                    "has {} point(s); a path needs at least two (start and goal)",
                    points.len()
                ),
            });
        }
        let k = points[0].len();
        let mut cum = vec![0.0];
        for (i, p) in points.iter().enumerate() {
            if p.len() != k {
                return Err(Error::Dimension {
                    what: format!("{what}[{i}] (as many joints as {what}[0])"),
                    expected: k,
                    got: p.len(),
                });
            }
            crate::error::check_finite_pub(&format!("{what}[{i}]"), p)?;
            if i > 0 {
                let d = dist(&points[i - 1], p);
                if d <= ON_PATH {
                    return Err(Error::Invalid {
                        what: format!("{what}[{i}]"),
                        message: format!("repeats the point before it ({p:?})"),
                    });
                }
                cum.push(cum[i - 1] + d);
            }
        }
        Ok(TaskPath { points, cum })
    }

    /// The waypoints, start to goal.
    pub fn points(&self) -> &[Vec<Real>] {
        &self.points
    }

    pub fn start(&self) -> &[Real] {
        &self.points[0]
    }

    pub fn goal(&self) -> &[Real] {
        self.points.last().expect("a path has two points")
    }

    /// The waypoints strictly between start and goal (none for a straight path).
    pub fn via(&self) -> &[Vec<Real>] {
        &self.points[1..self.points.len() - 1]
    }

    /// One segment: the paper's straight object path.
    pub fn is_straight(&self) -> bool {
        self.points.len() == 2
    }

    /// Total arc length.
    pub fn length(&self) -> Real {
        *self.cum.last().expect("a path has two points")
    }

    /// Arc length at each waypoint (0 first, [`TaskPath::length`] last).
    pub fn corners(&self) -> &[Real] {
        &self.cum
    }

    /// The configuration at arc length `s` (clamped into [0, length]); waypoints exactly.
    pub fn at(&self, s: Real) -> Vec<Real> {
        let mut out = vec![0.0; self.points[0].len()];
        self.at_into(s, &mut out);
        out
    }

    /// As [`TaskPath::at`], into `out` (no allocation).
    pub fn at_into(&self, s: Real, out: &mut [Real]) {
        let s = s.clamp(0.0, self.length());
        // The segment [cum[i], cum[i+1]] holding s; a waypoint's own value when s is one.
        let i = self.cum.partition_point(|&c| c <= s).saturating_sub(1);
        if i + 1 >= self.points.len() || s == self.cum[i] {
            out.copy_from_slice(&self.points[i.min(self.points.len() - 1)]);
            return;
        }
        let t = (s - self.cum[i]) / (self.cum[i + 1] - self.cum[i]);
        for ((o, a), b) in out.iter_mut().zip(&self.points[i]).zip(&self.points[i + 1]) {
            *o = a + t * (b - a);
        }
    }

    /// The configuration at fraction `f` of the arc length (0: start, 1: goal).
    pub fn at_fraction(&self, f: Real) -> Vec<Real> {
        if f >= 1.0 {
            return self.goal().to_vec();
        }
        if self.is_straight() {
            let f = f.max(0.0);
            return self.points[0]
                .iter()
                .zip(&self.points[1])
                .map(|(a, b)| a + f * (b - a))
                .collect();
        }
        self.at(f * self.length())
    }

    /// Points no more than `step` apart in any joint along each segment, every waypoint
    /// exact and once: the discrete planners' levels.
    pub fn sampled(&self, step: Real) -> Vec<Vec<Real>> {
        let mut out = vec![self.points[0].clone()];
        for w in self.points.windows(2) {
            out.extend(segment_at_step(&w[0], &w[1], step).into_iter().skip(1));
        }
        out
    }

    /// From arc length `s`, a move of `delta` along the path: clamped into [0, length]
    /// and stopped at the first waypoint it would pass, so that the straight edge between
    /// the two configurations stays on one segment.
    pub fn advance(&self, s: Real, delta: Real) -> Real {
        let to = (s + delta).clamp(0.0, self.length());
        let inner = &self.cum[1..self.cum.len() - 1];
        if to > s {
            inner
                .iter()
                .copied()
                .find(|&c| c > s + ON_PATH && c < to)
                .unwrap_or(to)
        } else {
            inner
                .iter()
                .rev()
                .copied()
                .find(|&c| c < s - ON_PATH && c > to)
                .unwrap_or(to)
        }
    }

    /// The arc length of the first point of the path within `tol` of `rho`, if any.
    pub fn param(&self, rho: &[Real], tol: Real) -> Option<Real> {
        if rho.len() != self.points[0].len() {
            return None;
        }
        self.points.windows(2).enumerate().find_map(|(i, w)| {
            let (t, d) = project(&w[0], &w[1], rho);
            (d <= tol).then(|| self.cum[i] + t * (self.cum[i + 1] - self.cum[i]))
        })
    }

    /// The part of the path from `a` to `b` (both on it), reversed when `b` comes first;
    /// `None` when either is off the path or they are the same point.
    pub fn between(&self, a: &[Real], b: &[Real]) -> Option<TaskPath> {
        let (sa, sb) = (self.param(a, ON_PATH)?, self.param(b, ON_PATH)?);
        let (lo, hi) = (sa.min(sb), sa.max(sb));
        let mut points = vec![if sa <= sb { a.to_vec() } else { b.to_vec() }];
        for (p, &c) in self.points.iter().zip(&self.cum) {
            if c > lo + ON_PATH && c < hi - ON_PATH {
                points.push(p.clone());
            }
        }
        points.push(if sa <= sb { b.to_vec() } else { a.to_vec() });
        if sa > sb {
            points.reverse();
        }
        TaskPath::new(points, "path").ok()
    }
}

/// The fraction along segment a→b of the point nearest `p`, and its distance.
fn project(a: &[Real], b: &[Real], p: &[Real]) -> (Real, Real) {
    let ab2: Real = a.iter().zip(b).map(|(x, y)| (y - x) * (y - x)).sum();
    let t = if ab2 > 0.0 {
        let dot: Real = a
            .iter()
            .zip(b)
            .zip(p)
            .map(|((x, y), v)| (y - x) * (v - x))
            .sum();
        (dot / ab2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let d = a
        .iter()
        .zip(b)
        .zip(p)
        .map(|((x, y), v)| {
            let e = x + t * (y - x) - v;
            e * e
        })
        .sum::<Real>()
        .sqrt();
    (t, d)
}

/// Points from `start` to `goal` no more than `step` apart in any joint (both ends exact).
pub(crate) fn segment_at_step(start: &[Real], goal: &[Real], step: Real) -> Vec<Vec<Real>> {
    let span = start
        .iter()
        .zip(goal)
        .map(|(a, b)| (b - a).abs())
        .fold(0.0, Real::max);
    let n = ((span / step) - 1e-9).ceil().max(1.0) as usize;
    (0..=n)
        .map(|i| {
            if i == n {
                return goal.to_vec();
            }
            let t = i as Real / n as Real;
            start
                .iter()
                .zip(goal)
                .map(|(a, b)| a + t * (b - a))
                .collect()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lever() -> TaskPath {
        TaskPath::new(
            vec![vec![0.0, 0.0], vec![0.8, 0.0], vec![0.8, 1.0]],
            "task.waypoints",
        )
        .unwrap()
    }

    #[test]
    fn sampled_keeps_every_waypoint_once_and_the_step() {
        let p = lever();
        let l = p.sampled(0.3);
        assert_eq!(l.first().unwrap(), &vec![0.0, 0.0]);
        assert_eq!(l.last().unwrap(), &vec![0.8, 1.0]);
        assert_eq!(l.iter().filter(|x| **x == vec![0.8, 0.0]).count(), 1);
        for w in l.windows(2) {
            let m = w[0]
                .iter()
                .zip(&w[1])
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, Real::max);
            assert!(m <= 0.3 + 1e-12 && m > 0.0, "{w:?}");
        }
        // 0.8 in 3 steps, then 1.0 in 4.
        assert_eq!(l.len(), 1 + 3 + 4);
    }

    #[test]
    fn advance_stops_at_the_next_waypoint_in_either_direction() {
        let p = lever();
        assert_eq!(p.length(), 1.8);
        assert_eq!(p.advance(0.7, 0.2), 0.8);
        assert_eq!(p.advance(0.8, 0.2), 1.0);
        assert_eq!(p.advance(0.9, -0.2), 0.8);
        assert_eq!(p.advance(0.1, -0.2), 0.0);
        assert_eq!(p.advance(1.7, 0.2), 1.8);
        assert_eq!(p.at(0.8), vec![0.8, 0.0]);
        let mid = p.at(1.3);
        assert!((mid[0] - 0.8).abs() < 1e-15 && (mid[1] - 0.5).abs() < 1e-12);
    }

    #[test]
    fn param_and_between_follow_the_polyline() {
        let p = lever();
        assert!((p.param(&[0.8, 0.5], 1e-9).unwrap() - 1.3).abs() < 1e-12);
        assert_eq!(p.param(&[0.4, 0.5], 1e-6), None);
        let back = p.between(&[0.8, 1.0], &[0.0, 0.0]).unwrap();
        assert_eq!(
            back.points(),
            &[vec![0.8, 1.0], vec![0.8, 0.0], vec![0.0, 0.0]]
        );
        let part = p.between(&[0.4, 0.0], &[0.8, 0.5]).unwrap();
        assert_eq!(
            part.points(),
            &[vec![0.4, 0.0], vec![0.8, 0.0], vec![0.8, 0.5]]
        );
        assert!(p.between(&[0.4, 0.4], &[0.0, 0.0]).is_none());
    }

    #[test]
    fn bad_waypoints_are_named() {
        let e = TaskPath::new(vec![vec![0.0]], "task.waypoints").unwrap_err();
        assert!(e.to_string().contains("task.waypoints"), "{e}");
        let e = TaskPath::new(vec![vec![0.0, 0.0], vec![1.0]], "task.waypoints").unwrap_err();
        assert!(e.to_string().contains("task.waypoints[1]"), "{e}");
        let e = TaskPath::new(vec![vec![0.0], vec![0.0]], "task.waypoints").unwrap_err();
        assert!(e.to_string().contains("repeats"), "{e}");
    }
}
