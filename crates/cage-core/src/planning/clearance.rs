//! The clearance a free motion keeps from the obstacles, the object and the items, and the
//! check that holds it to it.
//!
//! A real arm lags its trajectory by a few centimetres at the elbow; a free motion that
//! grazes the open door pushes it. So every free motion keeps
//! [`crate::collision::CollisionOptions::clearance`] (default 1 cm) — except near an end that
//! is closer than that (a pre-grasp pose beside the door, a start the user gave): there it
//! keeps what the end keeps, and the gap grows back to the full clearance within
//! [`GAP_RAMP`] of joint travel from the end. A motion may thus leave a place near
//! something, and never comes nearer to anything than its ends are.
//!
//! Entry points: [`motion_gap`] → [`MotionGap`] (the rule: [`MotionGap::at`]);
//! [`GapCheck`] (a free motion's point and edge checks under its gap, and the failure at a
//! point named for the validators).

use serde::{Deserialize, Serialize};

use super::search::dist;
use crate::collision::{CollisionData, Contacts};
use crate::math::{Pose, Real};
use crate::problem::Problem;

/// Joint-space distance (rad or m, Euclidean) from a free motion's end over which its gap
/// grows from what the end keeps to the full clearance.
pub const GAP_RAMP: Real = 0.25;

/// Below the full clearance, the gap is rounded down to a multiple of this (m): one world
/// per step answers every check with one query.
pub const GAP_STEP: Real = 5e-4;

/// The gap a free motion keeps ([`motion_gap`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MotionGap {
    /// The clearance asked for (m).
    pub full: Real,
    /// What the motion keeps at its ends (m, at most `full`): a hair less than the closer
    /// end's distance to anything, when that is less than `full`.
    pub ends: Real,
}

impl MotionGap {
    /// The exact check: no gap.
    pub const NONE: MotionGap = MotionGap {
        full: 0.0,
        ends: 0.0,
    };

    /// The gap (m) at `q` on a motion from `from` to `to`: `ends` at the ends, growing
    /// linearly with the joint distance to the nearer end up to `full` at [`GAP_RAMP`];
    /// below `full`, rounded down to a multiple of [`GAP_STEP`].
    pub fn at(&self, from: &[Real], to: &[Real], q: &[Real]) -> Real {
        if self.ends >= self.full {
            return self.full;
        }
        let d = dist(q, from).min(dist(q, to));
        let g = self.ends + (self.full - self.ends) * d / GAP_RAMP;
        if g >= self.full {
            self.full
        } else {
            (g / GAP_STEP).floor() * GAP_STEP
        }
    }

    /// The same gap with `slack` (m) more wherever it is above `ends`: what a search checks
    /// at a coarse resolution keeps, so that its edges keep this gap when checked finely.
    pub fn with_slack(&self, slack: Real) -> MotionGap {
        if self.full <= 0.0 {
            return *self;
        }
        MotionGap {
            full: (self.full + slack).min(0.1),
            ends: self.ends,
        }
    }

    /// Whether the motion keeps the full clearance everywhere.
    pub fn is_full(&self) -> bool {
        self.ends >= self.full
    }
}

/// The gap of a free motion from `from` to `to` in `problem` (its world as built: the
/// exact check), the base at `base` and the object at `rho`.
pub fn motion_gap(
    problem: &Problem,
    base: &Pose,
    rho: &[Real],
    from: &[Real],
    to: &[Real],
) -> MotionGap {
    let w = &problem.world;
    let full = w.clearance();
    if full <= 0.0 {
        return MotionGap::NONE;
    }
    let mut ends = full;
    let mut cd = w.data();
    for q in [from, to] {
        w.place(base, q, rho, &mut cd);
        if let Some((d, ..)) = w.placed_clearance(&cd, w.margin + full) {
            ends = ends.min((d - w.margin) * (1.0 - 1e-6) - 1e-9);
        }
    }
    MotionGap {
        full,
        ends: ends.max(0.0),
    }
}

/// A free motion's collision checks under its [`MotionGap`]: a configuration is free when
/// it is collision-free and every robot link keeps the gap at that configuration from the
/// obstacles, the object and the items: one query in the world that keeps that gap (one
/// world per gap, built on first use).
pub struct GapCheck {
    exact: Problem,
    gap: MotionGap,
    from: Vec<Real>,
    to: Vec<Real>,
    /// The worlds keeping each gap met so far (they share the scratch space `cd`).
    worlds: Vec<(u64, Problem)>,
    cd: CollisionData,
    q: Vec<Real>,
    /// Configurations checked so far.
    pub checks: usize,
}

impl GapCheck {
    /// The checks of a free motion from `from` to `to` in `problem` (the exact world, the
    /// hand at its opening), its gap from [`motion_gap`].
    pub fn new(problem: &Problem, base: &Pose, rho: &[Real], from: &[Real], to: &[Real]) -> Self {
        let gap = motion_gap(problem, base, rho, from, to);
        Self::with_gap(problem, gap, from, to)
    }

    /// The checks of a motion from `from` to `to` keeping `gap`.
    pub fn with_gap(problem: &Problem, gap: MotionGap, from: &[Real], to: &[Real]) -> Self {
        GapCheck {
            cd: problem.world.data(),
            exact: problem.clone(),
            gap,
            from: from.to_vec(),
            to: to.to_vec(),
            worlds: Vec::new(),
            q: vec![0.0; from.len()],
            checks: 0,
        }
    }

    /// The gap kept.
    pub fn gap(&self) -> MotionGap {
        self.gap
    }

    /// The gap (m) at `q`.
    pub fn gap_at(&self, q: &[Real]) -> Real {
        self.gap.at(&self.from, &self.to, q)
    }

    /// Whether (q, rho) is free and keeps the gap.
    pub fn free(&mut self, base: &Pose, q: &[Real], rho: &[Real]) -> bool {
        self.checks += 1;
        let g = self.gap_at(q);
        if g <= 0.0 {
            return !self.exact.world.in_collision(base, q, rho, &mut self.cd);
        }
        let key = g.to_bits();
        let i = match self.worlds.iter().position(|w| w.0 == key) {
            Some(i) => i,
            None => {
                self.worlds.push((key, self.exact.keeping(g)));
                self.worlds.len() - 1
            }
        };
        !self.worlds[i]
            .1
            .world
            .in_collision(base, q, rho, &mut self.cd)
    }

    /// Whether the straight edge from `a` to `b` (the object at `rho`) is free at every
    /// interior point spaced at most `resolution` apart in every joint (the points the
    /// validator checks), coarse to fine. The endpoints are not checked.
    pub fn edge(
        &mut self,
        base: &Pose,
        a: &[Real],
        b: &[Real],
        rho: &[Real],
        resolution: Real,
    ) -> bool {
        let span = a
            .iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, Real::max);
        let n = (span / resolution).ceil() as usize;
        if n < 2 {
            return true;
        }
        let mut q = std::mem::take(&mut self.q);
        let free = crate::problem::CoarseToFine::new(n).all(|m| {
            let t = m as Real / n as Real;
            for (v, (x, y)) in q.iter_mut().zip(a.iter().zip(b)) {
                *v = x + t * (y - x);
            }
            self.free(base, &q, rho)
        });
        self.q = q;
        free
    }

    /// Why (q, rho) is not free, or `None` when it is. With `graze`, a contact or a
    /// shortfall of the gap of at most [`GRAZE`] counts as free (a point between two
    /// waypoints, which the planner's differently placed edge checks could not see).
    pub fn failure(
        &mut self,
        base: &Pose,
        q: &[Real],
        rho: &[Real],
        graze: bool,
    ) -> Option<String> {
        if self.free(base, q, rho) {
            return None;
        }
        let tolerance = if graze { GRAZE } else { 0.0 };
        let w = &self.exact.world;
        if w.in_collision(base, q, rho, &mut self.cd) {
            let c = deepest_contact(&self.exact, base, q, rho, Contacts::All)?;
            return (-c.distance > tolerance).then(|| {
                format!(
                    "`{}` touches `{}` ({:.2} mm deep)",
                    c.a,
                    c.b,
                    -c.distance * 1e3
                )
            });
        }
        let g = self.gap_at(q);
        let (d, link, other) = w.placed_clearance(&self.cd, w.margin + g)?;
        let short = w.margin + g - d;
        (short > tolerance).then(|| {
            format!(
                "`{link}` comes within {:.2} mm of `{other}` (the motion keeps {:.2} mm here)",
                (d - w.margin) * 1e3,
                g * 1e3
            )
        })
    }
}

/// The deepest colliding pair that `allow` does not permit.
pub(crate) fn deepest_contact(
    world: &Problem,
    base: &Pose,
    q: &[Real],
    rho: &[Real],
    allow: Contacts,
) -> Option<crate::collision::Contact> {
    let mut cd = world.world.data();
    let r = world.world.report(base, q, rho, &mut cd);
    let handle = &world.object.tree.links[world.object.handle].name;
    let hand: Vec<&str> = world
        .robot
        .hand
        .iter()
        .map(|&l| world.robot.tree.links[l].name.as_str())
        .collect();
    let item = match allow {
        Contacts::HandOnObstacle(e) => world.world.obstacles.get(e).map(|o| o.name.as_str()),
        _ => None,
    };
    r.contacts.into_iter().find(|c| {
        let hand_on = hand.contains(&c.a.as_str());
        !((allow == Contacts::HandOnHandle && hand_on && &c.b == handle)
            || (hand_on && item == Some(c.b.as_str())))
    })
}

/// Penetration (m) below which a trajectory sample's contact is a graze, not a collision:
/// edges are checked at discrete points (free motions finally at 0.001 rad: a millimetre of
/// fingertip travel on a one-metre arm), and a surface the path passes tangentially can be
/// touched between two of them by up to about half that spacing.
pub const GRAZE: Real = 5e-4;
