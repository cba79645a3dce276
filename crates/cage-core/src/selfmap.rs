//! Self-collision maps: for a robot self pair with one to three planned joints between its
//! links, what earlier queries learned about cells of those joints' ranges. Entry points:
//! [`SelfMap::new`], [`SelfMap::look`], [`SelfMap::wants_class`], [`SelfMap::learn`].
//!
//! The two links' relative pose depends only on the joints between them, so a cell of
//! those joints (a box of joint values) holds a verdict for the pair whatever the other
//! joints do. A cell where the pair has collided is *met*: the next query in it tests that
//! pair before every other ([`crate::collision::CollisionWorld::in_collision`]), since
//! configurations that collide come in clusters (an IK sweep, a search stuck against a
//! joint fold) and the pair loop would otherwise test the obstacle and object pairs first.
//! On its eighth collision (`CLASSIFY_AT`) a cell is classified, once, at its centre:
//! when the pair's shapes' signed distance there (penetration depth where they overlap),
//! plus the most any point of either link can move within the cell
//! ([`crate::model::KinematicTree::joints_between`]: lever arm × half the cell's width,
//! summed over the joints), is still at or below the collision margin for some pair of
//! convex shapes, the cell is *hit*: every query in it collides (the signed distance of
//! convex shapes changes by no more than the largest displacement of their points), and is
//! answered before the robot is even placed. Only the order and the shortcut depend on
//! what was learned, never a verdict.
//!
//! A map's cells are allocated on its pair's first collision (most pairs never collide),
//! and shared by every thread: atomic bytes; a cell's class depends only on the cell, so
//! threads that race agree.

use std::sync::OnceLock;
use std::sync::atomic::{AtomicBool, AtomicU8, Ordering};

use parry3d_f64::query;

use crate::geometry::Collider;
use crate::math::{Pose, Real};

const UNKNOWN: u8 = 0;
/// Met: the pair has collided in the cell `1..CLASSIFY_AT` times, not classified yet.
const MET: u8 = 1;
/// Classified: every configuration in the cell collides.
const HIT: u8 = 254;
/// Classified: not proven; the pair has collided here.
const OPEN: u8 = 255;

/// The collision in a cell that classifies it. A classification is a penetration depth
/// (tens of microseconds between two hull meshes): on random configurations, where few
/// cells are met twice, classifying at the second collision cost the UR5's whole-robot
/// check 40% of its instructions; a cell that clustered queries keep meeting reaches the
/// eighth soon.
const CLASSIFY_AT: u8 = 8;

/// The largest displacement (m) of either link within a cell per joint, at the finest:
/// cells are as wide as that allows, within the size limits.
const STEP: Real = 0.01;
/// Cells per joint at most, and per map.
const MAX_CELLS_1D: usize = 2048;
const MAX_CELLS: usize = 1 << 16;
/// Slack (m) on the proof, for the distance computation's own error.
const SLACK: Real = 1e-6;

/// A cell of a map: per mapped joint, its index in `q` and the cell's lower and upper value.
pub type MapCell = Vec<(usize, Real, Real)>;

/// The self-collision map of one robot self pair.
#[derive(Debug)]
pub struct SelfMap {
    /// The pair's number among the world's self pairs, and its robot links (model order).
    pub pair: u32,
    pub a: usize,
    pub b: usize,
    /// Per joint between them: index in `q`, lower bound, cells per unit, cell count.
    axes: Vec<(usize, Real, Real, usize)>,
    /// The most the pair's signed distance changes within a cell (m).
    delta: Real,
    /// Allocated on the pair's first collision.
    cells: OnceLock<Box<[AtomicU8]>>,
    /// Whether any cell is met (a map without costs a query one load).
    any_met: AtomicBool,
}

impl SelfMap {
    /// The map of self pair number `pair`, links `a` and `b`, given the joints between
    /// them (index in `q`, lever arm) and their limits; `None` when the pair cannot be
    /// mapped (no joint or more than three between the links, a joint without a finite
    /// range, or shapes that are not all convex).
    pub fn new(
        pair: u32,
        (a, b): (usize, usize),
        joints: &[(usize, Real)],
        limits: &[(Real, Real)],
        shapes: (&[Collider], &[Collider]),
    ) -> Option<Self> {
        if joints.is_empty() || joints.len() > 3 {
            return None;
        }
        if !(shapes.0.iter().chain(shapes.1))
            .all(|c| c.shape.is_convex() && c.shape.as_support_map().is_some())
        {
            return None;
        }
        let mut ranges = Vec::new();
        for &(k, arm) in joints {
            let (lo, hi) = *limits.get(k)?;
            let span = hi - lo;
            if !(span.is_finite() && span > 0.0 && arm.is_finite()) {
                return None;
            }
            ranges.push((k, lo, span, arm.max(1e-9)));
        }
        // The finest cells within the size limits: `STEP` per joint, doubled until they fit.
        let mut step = STEP;
        let (axes, delta) = loop {
            let (mut axes, mut delta, mut total) = (Vec::new(), 0.0, 1usize);
            for &(k, lo, span, arm) in &ranges {
                let n = ((span * arm / step).ceil() as usize).clamp(1, MAX_CELLS_1D);
                let h = span / n as Real;
                delta += arm * h / 2.0;
                total *= n;
                axes.push((k, lo, 1.0 / h, n));
            }
            if total <= MAX_CELLS {
                break (axes, delta);
            }
            step *= 2.0;
        };
        Some(SelfMap {
            pair,
            a,
            b,
            axes,
            delta,
            cells: OnceLock::new(),
            any_met: AtomicBool::new(false),
        })
    }

    fn len(&self) -> usize {
        self.axes.iter().map(|a| a.3).product()
    }

    /// The cell of `q`, if `q` lies within the mapped joints' ranges.
    #[inline]
    fn cell(&self, q: &[Real]) -> Option<usize> {
        let mut idx = 0usize;
        for &(k, lo, inv_h, n) in &self.axes {
            let t = (q[k] - lo) * inv_h;
            if !(t >= 0.0 && t < n as Real) {
                return None;
            }
            idx = idx * n + t as usize;
        }
        Some(idx)
    }

    #[inline]
    fn state(&self, q: &[Real]) -> u8 {
        match (self.cells.get(), self.cell(q)) {
            (Some(c), Some(i)) => c[i].load(Ordering::Relaxed),
            _ => UNKNOWN,
        }
    }

    /// What the map knows of `q`'s cell: `Some(true)` proven to collide, `Some(false)` met
    /// (the pair has collided there: test it first), `None` nothing.
    #[inline]
    pub fn look(&self, q: &[Real]) -> Option<bool> {
        // A cell is hit only after it was met.
        if !self.any_met.load(Ordering::Relaxed) {
            return None;
        }
        match self.state(q) {
            UNKNOWN => None,
            HIT => Some(true),
            _ => Some(false),
        }
    }

    /// After a query at `q` found this pair colliding: the cell's first such query marks
    /// it met, the next ones count, and the `CLASSIFY_AT`-th returns the cell to classify
    /// and its centre (`q` with the mapped joints moved there, written into `centre`).
    /// `None`: nothing to do.
    pub fn wants_class(&self, q: &[Real], centre: &mut [Real]) -> Option<usize> {
        let i = self.cell(q)?;
        let cells = self
            .cells
            .get_or_init(|| (0..self.len()).map(|_| AtomicU8::new(UNKNOWN)).collect());
        match cells[i].load(Ordering::Relaxed) {
            UNKNOWN => {
                cells[i].store(MET, Ordering::Relaxed);
                self.any_met.store(true, Ordering::Relaxed);
                None
            }
            HIT | OPEN => None,
            n if n + 1 < CLASSIFY_AT => {
                cells[i].store(n + 1, Ordering::Relaxed);
                None
            }
            _ => {
                centre.copy_from_slice(q);
                self.each_bound(i, |k, lo, hi| centre[k] = 0.5 * (lo + hi));
                Some(i)
            }
        }
    }

    /// Classifies cell `i` (from [`SelfMap::wants_class`]) from the links' poses at its
    /// centre.
    pub fn learn(
        &self,
        i: usize,
        poses: (&Pose, &Pose),
        shapes: (&[Collider], &[Collider]),
        margin: Real,
    ) {
        let Some(cells) = self.cells.get() else {
            return;
        };
        let hit = shapes.0.iter().any(|ca| {
            let pa = poses.0 * ca.local;
            shapes.1.iter().any(|cb| {
                let pb = poses.1 * cb.local;
                matches!(
                    query::contact(&pa, &*ca.shape.0, &pb, &*cb.shape.0, margin),
                    Ok(Some(c)) if c.dist + self.delta + SLACK <= margin
                )
            })
        });
        cells[i].store(if hit { HIT } else { OPEN }, Ordering::Relaxed);
    }

    /// Forgets every cell: the map as if no query had been made (for measuring cold
    /// queries; a query running meanwhile on another thread may keep what it learns).
    pub fn forget(&self) {
        self.any_met.store(false, Ordering::Relaxed);
        if let Some(cells) = self.cells.get() {
            for c in cells.iter() {
                c.store(UNKNOWN, Ordering::Relaxed);
            }
        }
    }

    /// The cells proven to collide, each as its ranges of the mapped joints (index in
    /// `q`, lower, upper): for tests.
    pub fn hit_cells(&self) -> Vec<MapCell> {
        let Some(cells) = self.cells.get() else {
            return vec![];
        };
        (0..cells.len())
            .filter(|&i| cells[i].load(Ordering::Relaxed) == HIT)
            .map(|i| {
                let mut out = MapCell::new();
                self.each_bound(i, |k, lo, hi| out.push((k, lo, hi)));
                out.reverse();
                out
            })
            .collect()
    }

    /// Cell `i`'s range of each mapped joint (index in `q`, lower, upper), last joint
    /// first; nothing is allocated.
    fn each_bound(&self, i: usize, mut f: impl FnMut(usize, Real, Real)) {
        let mut rest = i;
        for &(k, lo, inv_h, n) in self.axes.iter().rev() {
            let c = rest % n;
            rest /= n;
            f(k, lo + c as Real / inv_h, lo + (c + 1) as Real / inv_h);
        }
    }
}
