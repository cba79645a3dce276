//! Robot shapes placed by the tip's pose alone, whatever the joints: every shape of the
//! links rigid with the tip (the hand and the flange), and every ball centred on a point
//! that all the joints between its link and the tip turn about (a spherical wrist's
//! centre). When one of them lies deep inside an obstacle at a target pose, no IK solution
//! for that target is collision-free, and the search need not solve for it
//! ([`crate::collision::CollisionWorld::tip_blocked`]).
//!
//! Entry point: [`TipPieces::of`].

use parry3d_f64::bounding_volume::{Aabb, BoundingVolume};
use parry3d_f64::shape::{ShapeType, SharedShape};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

use crate::math::{Pose, Real};
use crate::model::RobotModel;

/// One shape with its fixed pose in the tip frame.
#[derive(Debug, Clone)]
pub struct TipPiece {
    /// The robot link the shape belongs to.
    pub link: usize,
    pub shape: SharedShape,
    /// The shape's pose in the tip frame (a ball's rotation is the identity).
    pub in_tip: Pose,
    /// The shape's bounding box in its own frame.
    pub aabb: Aabb,
    /// How far the shape reaches from the tip frame's origin (m): an orientation error of
    /// the tip moves it by at most this much per radian.
    pub lever: Real,
    /// The obstacles (indices into the world's) that the link's pairs are checked against;
    /// filled by the collision world.
    pub obstacles: Vec<usize>,
}

/// The robot's shapes placed by the tip's pose alone, and their bounding box in the tip
/// frame (`None` without any).
#[derive(Debug, Clone, Default)]
pub struct TipPieces {
    pub pieces: Vec<TipPiece>,
    pub aabb: Option<Aabb>,
}

/// Configurations (besides all zeros) at which a ball's centre must stay put in the tip
/// frame to count as fixed there.
const PROBES: usize = 16;
/// How far (m) the centre may move between the probes: rounding only.
const FIXED_TOL: Real = 1e-9;

impl TipPieces {
    /// The pieces of `robot`: the shapes of the links rigid with the tip, and the balls
    /// whose centres stay put in the tip frame at all-zero joints and at [`PROBES`] random
    /// configurations within the limits (seeded: the same pieces every time). A point moves
    /// with the joints as an analytic function of them, so one that stays put at random
    /// configurations is fixed.
    pub fn of(robot: &RobotModel) -> TipPieces {
        let tree = &robot.tree;
        let body = tree.rigid_group(robot.tip);
        let mut rng = Pcg64Mcg::seed_from_u64(0x7195_f1ed);
        let mut configs = vec![vec![0.0; tree.dof()]];
        for _ in 0..PROBES {
            let q = tree
                .limits()
                .iter()
                .map(|&(lo, hi)| {
                    let (lo, hi) = (lo.max(-3.0), hi.min(3.0));
                    if hi > lo {
                        rng.random_range(lo..=hi)
                    } else {
                        lo
                    }
                })
                .collect();
            configs.push(q);
        }
        // Every link's pose in the tip frame at each configuration.
        let mut poses = vec![Pose::identity(); tree.links.len()];
        let in_tip: Vec<Vec<Pose>> = configs
            .iter()
            .map(|q| {
                tree.forward(q, &Pose::identity(), &mut poses);
                let tip_inv = poses[robot.tip].inverse();
                poses.iter().map(|p| tip_inv * p).collect()
            })
            .collect();
        let mut pieces = Vec::new();
        for (l, link) in tree.links.iter().enumerate() {
            let rigid = tree.rigid_group(l) == body;
            for c in &link.colliders {
                let at_zero = in_tip[0][l] * c.local;
                let pose = if rigid {
                    at_zero
                } else if c.shape.shape_type() == ShapeType::Ball {
                    let centre = |k: usize| (in_tip[k][l] * c.local).translation.vector;
                    let c0 = centre(0);
                    if (1..configs.len()).any(|k| (centre(k) - c0).norm() > FIXED_TOL) {
                        continue;
                    }
                    Pose::from_parts(c0.into(), Default::default())
                } else {
                    continue;
                };
                let aabb = c.shape.compute_local_aabb();
                let lever = pose.translation.vector.norm() + aabb.half_extents().norm();
                pieces.push(TipPiece {
                    link: l,
                    shape: c.shape.clone(),
                    in_tip: pose,
                    aabb,
                    lever,
                    obstacles: Vec::new(),
                });
            }
        }
        let aabb = pieces
            .iter()
            .map(|p| p.aabb.transform_by(&p.in_tip))
            .reduce(|a, b| a.merged(&b));
        TipPieces { pieces, aabb }
    }
}
