//! Start points for the numeric solver's restarts: a fixed table of in-limit joint
//! configurations and their tip poses, indexed by a grid over tip position. Entry points:
//! [`SeedTable::new`] (a numeric solver builds its table on its first restart, a few
//! milliseconds, and keeps it) and [`SeedTable::nearest`].
//!
//! A restart from a random configuration lands in the basin of some solution only now and
//! then; one from a configuration whose tip is already a few centimetres and a fraction of a
//! radian from the target converges in a handful of iterations. The table is drawn from a
//! fixed seed, so every solver of the same model restarts from the same points.

use nalgebra::UnitQuaternion;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

use crate::math::{Pose, Real, Vec3};
use crate::model::RobotModel;

/// Configurations in the table.
const SIZE: usize = 16_384;
/// Cells per axis across the box holding every tip position.
const CELLS: usize = 16;
/// Metres per radian in the pose score: 1 rad of tip rotation weighs as 10 cm.
const ROT_LENGTH: Real = 0.1;
/// The most candidates one query returns.
pub(crate) const MAX_CANDIDATES: usize = 8;

/// The table (see the module docs).
pub struct SeedTable {
    dof: usize,
    /// Configurations, `dof` values each, in cell order.
    q: Vec<Real>,
    pos: Vec<Vec3>,
    rot: Vec<UnitQuaternion<Real>>,
    lo: Vec3,
    cell: Real,
    /// `start[c]..start[c + 1]`: the entries of cell `c` (x fastest).
    start: Vec<u32>,
}

impl std::fmt::Debug for SeedTable {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "SeedTable({} configurations)", self.pos.len())
    }
}

impl SeedTable {
    /// The table of `model` (16,384 FK calls).
    pub fn new(model: &RobotModel) -> SeedTable {
        let dof = model.dof();
        let mut rng = Pcg64Mcg::seed_from_u64(0x5eed_7ab1e);
        let mut kin = model.data();
        let limits = model.tree.limits();
        let mut q = vec![0.0; dof];
        let mut raw: Vec<(Vec<Real>, Pose)> = Vec::with_capacity(SIZE);
        for _ in 0..SIZE {
            for (v, (l, h)) in q.iter_mut().zip(&limits) {
                *v = rng.random_range(*l..=*h);
            }
            let tip = model.tip_kinematics(&q, &Pose::identity(), &mut kin);
            raw.push((q.clone(), tip));
        }
        let mut lo = Vec3::repeat(Real::INFINITY);
        let mut hi = Vec3::repeat(Real::NEG_INFINITY);
        for (_, p) in &raw {
            lo = lo.inf(&p.translation.vector);
            hi = hi.sup(&p.translation.vector);
        }
        let cell = ((hi - lo).max() / CELLS as Real).max(1e-6);
        let mut table = SeedTable {
            dof,
            q: Vec::with_capacity(SIZE * dof),
            pos: Vec::with_capacity(SIZE),
            rot: Vec::with_capacity(SIZE),
            lo,
            cell,
            start: vec![0; CELLS * CELLS * CELLS + 1],
        };
        let mut keyed: Vec<(usize, usize)> = raw
            .iter()
            .enumerate()
            .map(|(i, (_, p))| (table.cell_index(&p.translation.vector), i))
            .collect();
        keyed.sort_unstable();
        for &(c, i) in &keyed {
            table.start[c + 1] += 1;
            table.q.extend_from_slice(&raw[i].0);
            table.pos.push(raw[i].1.translation.vector);
            table.rot.push(raw[i].1.rotation);
        }
        for c in 0..CELLS * CELLS * CELLS {
            table.start[c + 1] += table.start[c];
        }
        table
    }

    fn coords(&self, p: &Vec3) -> [usize; 3] {
        let f = |v: Real, l: Real| (((v - l) / self.cell).floor().max(0.0) as usize).min(CELLS - 1);
        [f(p.x, self.lo.x), f(p.y, self.lo.y), f(p.z, self.lo.z)]
    }

    fn cell_index(&self, p: &Vec3) -> usize {
        let [x, y, z] = self.coords(p);
        x + CELLS * (y + CELLS * z)
    }

    /// How many configurations the table holds.
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// Whether the table is empty (never: it is built full).
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Configuration `i` of the table.
    pub fn get(&self, i: usize) -> &[Real] {
        &self.q[i * self.dof..(i + 1) * self.dof]
    }

    /// The entries whose tips lie nearest `target` (base frame) in position and rotation,
    /// best first, written into `out`; returns how many (at most `out.len()`, at most
    /// [`MAX_CANDIDATES`]). Searches the target's cell and its neighbours, widening the ring
    /// up to three cells while fewer than `out.len()` are found.
    pub fn nearest(&self, target: &Pose, out: &mut [u32]) -> usize {
        let want = out.len().min(MAX_CANDIDATES);
        let mut best = [(Real::INFINITY, 0u32); MAX_CANDIDATES];
        let mut have = 0;
        let p = target.translation.vector;
        let r = target.rotation;
        let [cx, cy, cz] = self.coords(&p);
        let mut ring = 1;
        loop {
            let range = |c: usize| c.saturating_sub(ring)..(c + ring + 1).min(CELLS);
            for z in range(cz) {
                for y in range(cy) {
                    let row = CELLS * (y + CELLS * z);
                    let xs = range(cx);
                    let (a, b) = (
                        self.start[row + xs.start] as usize,
                        self.start[row + xs.end] as usize,
                    );
                    for i in a..b {
                        let dot = self.rot[i].coords.dot(&r.coords);
                        let s = (self.pos[i] - p).norm_squared()
                            + 4.0 * ROT_LENGTH * ROT_LENGTH * (1.0 - dot * dot).max(0.0);
                        if have < want || s < best[want - 1].0 {
                            let mut k = have.min(want - 1);
                            while k > 0 && best[k - 1].0 > s {
                                best[k] = best[k - 1];
                                k -= 1;
                            }
                            best[k] = (s, i as u32);
                            have = (have + 1).min(want);
                        }
                    }
                }
            }
            if have == want || ring >= 3 {
                break;
            }
            // A wider ring searches the inner cells again: start over.
            have = 0;
            ring += 1;
        }
        for (o, b) in out.iter_mut().zip(&best[..have]) {
            *o = b.1;
        }
        have
    }
}
