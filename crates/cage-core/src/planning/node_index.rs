//! The Randomized A* tree's duplicate test: is a kept node in the same object configuration
//! (lattice key) within a radius of q? Entry point (crate-internal): [`NodeIndex`] —
//! [`NodeIndex::new`], [`NodeIndex::insert`], [`NodeIndex::any_within`],
//! [`NodeIndex::clear`].
//!
//! Nodes are bucketed by their lattice key and a grid over the first two arm joints with
//! the radius as cell size. A node within the radius differs by less than the radius in
//! every joint, so it lies in one of the 3 × 3 cells around q: the answer is the one a scan
//! of every node at that configuration gives, at the cost of nine lookups however large
//! the tree (a search that sweeps a placement can keep thousands of nodes per
//! configuration).

use rustc_hash::FxHashMap;

use crate::math::Real;

/// See the module docs.
pub(crate) struct NodeIndex {
    radius: Real,
    /// Lattice key → its number (the cells' first coordinate).
    configs: FxHashMap<Vec<i64>, u32>,
    cells: FxHashMap<(u32, i64, i64), Vec<u32>>,
}

impl NodeIndex {
    pub fn new(radius: Real) -> Self {
        NodeIndex {
            radius,
            configs: FxHashMap::default(),
            cells: FxHashMap::default(),
        }
    }

    fn cell(&self, q: &[Real]) -> (i64, i64) {
        let c = |j: usize| q.get(j).map_or(0, |v| (v / self.radius).floor() as i64);
        (c(0), c(1))
    }

    /// Files node `id` (arm at `q`) under lattice key `key`.
    pub fn insert(&mut self, key: &[i64], q: &[Real], id: usize) {
        let n = self.configs.len() as u32;
        let c = match self.configs.get(key) {
            Some(&c) => c,
            None => {
                self.configs.insert(key.to_vec(), n);
                n
            }
        };
        let (a, b) = self.cell(q);
        self.cells.entry((c, a, b)).or_default().push(id as u32);
    }

    /// Whether a node filed under `key` has `dist(q_of(node), q) < radius`.
    pub fn any_within(&self, key: &[i64], q: &[Real], dist: impl Fn(usize) -> Real) -> bool {
        let Some(&c) = self.configs.get(key) else {
            return false;
        };
        let (a, b) = self.cell(q);
        let span = |v: i64, used: bool| if used { v - 1..=v + 1 } else { v..=v };
        for x in span(a, !q.is_empty()) {
            for y in span(b, q.len() > 1) {
                if let Some(ids) = self.cells.get(&(c, x, y))
                    && ids.iter().any(|&i| dist(i as usize) < self.radius)
                {
                    return true;
                }
            }
        }
        false
    }

    pub fn clear(&mut self) {
        self.configs.clear();
        self.cells.clear();
    }
}

#[cfg(test)]
mod tests {
    use rand::{Rng, SeedableRng};
    use rand_pcg::Pcg64Mcg;

    use super::*;

    /// The grid's answer is the scan's, near the radius too.
    #[test]
    fn any_within_agrees_with_a_scan_of_every_node() {
        let mut rng = Pcg64Mcg::seed_from_u64(3);
        let r = 0.05;
        let mut index = NodeIndex::new(r);
        let mut nodes: Vec<(i64, Vec<Real>)> = Vec::new();
        let dist = |a: &[Real], b: &[Real]| {
            a.iter()
                .zip(b)
                .map(|(x, y)| (x - y) * (x - y))
                .sum::<Real>()
                .sqrt()
        };
        let (mut near, mut far) = (0, 0);
        for _ in 0..4000 {
            let key = rng.random_range(0..3);
            let q: Vec<Real> = match nodes.len() {
                // Most queries just inside or outside the radius of a kept node.
                n if n > 0 && rng.random_bool(0.8) => {
                    let base = &nodes[rng.random_range(0..n)].1;
                    let t = rng.random_range(0.8..1.2) * r / 6f64.sqrt();
                    base.iter()
                        .map(|v| v + if rng.random_bool(0.5) { t } else { -t })
                        .collect()
                }
                _ => (0..6).map(|_| rng.random_range(-0.3..0.3)).collect(),
            };
            let scan = nodes.iter().any(|(k, p)| *k == key && dist(p, &q) < r);
            let grid = index.any_within(&[key], &q, |i| dist(&nodes[i].1, &q));
            assert_eq!(scan, grid, "{q:?}");
            if scan {
                near += 1;
            } else {
                far += 1;
                index.insert(&[key], &q, nodes.len());
                nodes.push((key, q));
            }
        }
        assert!(near > 500 && far > 500, "{near} near, {far} far");
    }
}
