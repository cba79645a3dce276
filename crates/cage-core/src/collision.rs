//! The collision world: robot (arm + hand), articulated object, static obstacles.
//!
//! Entry points: [`CollisionWorld::new`], [`CollisionWorld::data`],
//! [`CollisionWorld::in_collision`] (boolean, stops at the first contact),
//! [`CollisionWorld::report`] (every colliding pair with its depth),
//! [`CollisionWorld::hand_in_collision`] and [`CollisionWorld::hand_clearance`] (the hand
//! alone at a pose, against the object and optionally the obstacles: the caging test's
//! query), [`CollisionWorld::placed_shapes`] (every shape in the world, for peers and
//! pictures), [`CollisionWorld::allowed`] (the allowed-collision matrix with reasons).
//!
//! Culling: each link (or obstacle) has a bounding sphere around all its shapes and each
//! shape has its own; parry's narrow phase runs only when both spheres overlap.

use std::collections::BTreeSet;
use std::sync::Arc;

use nalgebra::Point3;
use parry3d_f64::query;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use serde::Serialize;

use crate::error::{Error, Result};
use crate::geometry::{Collider, ShapeKind};
use crate::math::{Pose, Real};
use crate::model::{KinData, KinematicTree, RobotModel};
use crate::object::ArticulatedObject;

/// A static obstacle: shapes placed in the world.
#[derive(Debug, Clone)]
pub struct Obstacle {
    pub name: String,
    pub pose: Pose,
    /// Shapes relative to `pose`.
    pub colliders: Vec<Collider>,
}

/// Which part of the world a body belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Group {
    Robot,
    Object,
    Environment,
}

/// Why a pair of robot links is never checked.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum AllowReason {
    /// The links never move relative to each other (fixed or frozen joints only).
    Rigid,
    /// Parent and child across one planned joint.
    Adjacent,
    /// Listed in the scene.
    User,
    /// Collided in every sampled configuration.
    AlwaysColliding,
}

/// One allowed pair.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Serialize)]
pub struct AllowedPair {
    pub a: String,
    pub b: String,
    pub reason: AllowReason,
}

/// Options of the collision world.
#[derive(Debug, Clone)]
pub struct CollisionOptions {
    /// Padding: shapes closer than this count as colliding (m, ≥ 0). Default 0.
    pub margin: Real,
    /// Extra allowed pairs: (robot link, robot link | object link | obstacle name).
    pub allowed: Vec<(String, String)>,
    /// Random configurations sampled to find always-colliding link pairs. Default 1000.
    pub acm_samples: usize,
}

impl Default for CollisionOptions {
    fn default() -> Self {
        CollisionOptions {
            margin: 0.0,
            allowed: Vec::new(),
            acm_samples: 1000,
        }
    }
}

#[derive(Debug, Clone, Copy)]
struct Sphere {
    center: Point3<Real>,
    radius: Real,
}

fn bound(colliders: &[Collider]) -> Option<Sphere> {
    let first = colliders.first()?;
    // Centre at the mean of the shape centres; radius covers every shape sphere.
    let mut c = nalgebra::Vector3::zeros();
    for k in colliders {
        c += k.center.coords;
    }
    let center = Point3::from(c / colliders.len() as Real);
    let radius = colliders
        .iter()
        .map(|k| (k.center - center).norm() + k.radius)
        .fold(first.radius, Real::max);
    Some(Sphere { center, radius })
}

/// The pair that a diagnostic query found, with the signed distance (negative: penetration).
#[derive(Debug, Clone, Serialize)]
pub struct Contact {
    pub a: String,
    pub a_group: Group,
    pub b: String,
    pub b_group: Group,
    /// Signed distance between the two shapes (m); ≤ margin means colliding.
    pub distance: Real,
}

/// Every colliding pair at a configuration, deepest first.
#[derive(Debug, Clone, Serialize, Default)]
pub struct CollisionReport {
    pub contacts: Vec<Contact>,
}

impl CollisionReport {
    pub fn in_collision(&self) -> bool {
        !self.contacts.is_empty()
    }
}

/// A shape placed in the world (URDF convention: cylinders along z).
#[derive(Debug, Clone)]
pub struct PlacedShape<'a> {
    pub group: Group,
    /// Link or obstacle name.
    pub owner: String,
    pub kind: &'a ShapeKind,
    pub pose: Pose,
}

/// Per-thread scratch space for collision queries.
#[derive(Debug, Clone)]
pub struct CollisionData {
    pub robot: KinData,
    pub object: KinData,
    hand: Vec<Pose>,
}

/// The robot, the object and the obstacles, with the pairs to check.
#[derive(Debug, Clone)]
pub struct CollisionWorld {
    pub robot: Arc<RobotModel>,
    pub object: Arc<ArticulatedObject>,
    pub obstacles: Vec<Obstacle>,
    pub margin: Real,
    robot_bounds: Vec<Option<Sphere>>,
    object_bounds: Vec<Option<Sphere>>,
    /// World-frame bounds of obstacles and their shapes' world poses.
    obstacle_bounds: Vec<Option<Sphere>>,
    self_pairs: Vec<(usize, usize)>,
    env_pairs: Vec<(usize, usize)>,
    object_pairs: Vec<(usize, usize)>,
    allowed: Vec<AllowedPair>,
}

#[inline]
fn spheres_apart(pa: &Pose, a: &Sphere, pb: &Pose, b: &Sphere, margin: Real) -> bool {
    let r = a.radius + b.radius + margin;
    (pa * a.center - pb * b.center).norm_squared() > r * r
}

#[inline]
fn shapes_hit(pa: &Pose, ca: &Collider, pb: &Pose, cb: &Collider, margin: Real) -> bool {
    let r = ca.radius + cb.radius + margin;
    if (pa * ca.center - pb * cb.center).norm_squared() > r * r {
        return false;
    }
    let (ga, gb) = (pa * ca.local, pb * cb.local);
    if margin <= 0.0 {
        // Unsupported shape pairs count as colliding: conservative, never silently free.
        query::intersection_test(&ga, ca.shape.as_ref(), &gb, cb.shape.as_ref()).unwrap_or(true)
    } else {
        query::distance(&ga, ca.shape.as_ref(), &gb, cb.shape.as_ref())
            .map(|d| d <= margin)
            .unwrap_or(true)
    }
}

#[inline]
#[allow(clippy::too_many_arguments)]
fn bodies_hit(
    pa: &Pose,
    ba: &Option<Sphere>,
    ca: &[Collider],
    pb: &Pose,
    bb: &Option<Sphere>,
    cb: &[Collider],
    margin: Real,
) -> bool {
    let (Some(sa), Some(sb)) = (ba, bb) else {
        return false;
    };
    if spheres_apart(pa, sa, pb, sb, margin) {
        return false;
    }
    ca.iter()
        .any(|a| cb.iter().any(|b| shapes_hit(pa, a, pb, b, margin)))
}

fn signed_distance(pa: &Pose, ca: &[Collider], pb: &Pose, cb: &[Collider]) -> Real {
    let mut best = Real::INFINITY;
    for a in ca {
        for b in cb {
            let (ga, gb) = (pa * a.local, pb * b.local);
            let d = match query::contact(&ga, a.shape.as_ref(), &gb, b.shape.as_ref(), 0.0) {
                Ok(Some(c)) => c.dist,
                _ => query::distance(&ga, a.shape.as_ref(), &gb, b.shape.as_ref()).unwrap_or(0.0),
            };
            best = best.min(d);
        }
    }
    best
}

impl CollisionWorld {
    /// Builds the world and its allowed-collision matrix (sampling `acm_samples` random
    /// arm configurations with a fixed seed, so the matrix is deterministic).
    pub fn new(
        robot: Arc<RobotModel>,
        object: Arc<ArticulatedObject>,
        obstacles: Vec<Obstacle>,
        opts: &CollisionOptions,
    ) -> Result<Self> {
        if !(opts.margin.is_finite() && opts.margin >= 0.0) {
            return Err(Error::OutOfRange {
                file: "<collision options>".into(),
                element: "margin".into(),
                value: opts.margin,
                lower: 0.0,
                upper: f64::INFINITY,
            });
        }
        let rt = &robot.tree;
        let robot_bounds: Vec<Option<Sphere>> =
            rt.links.iter().map(|l| bound(&l.colliders)).collect();
        let object_bounds: Vec<Option<Sphere>> = object
            .tree
            .links
            .iter()
            .map(|l| bound(&l.colliders))
            .collect();
        let obstacle_bounds: Vec<Option<Sphere>> =
            obstacles.iter().map(|o| bound(&o.colliders)).collect();
        let geo: Vec<usize> = (0..rt.links.len())
            .filter(|&l| robot_bounds[l].is_some())
            .collect();

        // User pairs, resolved by name.
        let mut user_self: BTreeSet<(usize, usize)> = BTreeSet::new();
        let mut user_env: BTreeSet<(usize, usize)> = BTreeSet::new();
        let mut user_obj: BTreeSet<(usize, usize)> = BTreeSet::new();
        for (a, b) in &opts.allowed {
            let ra = rt.link_index(a).map_err(|_| Error::UnknownName {
                file: "<allowed_collisions>".into(),
                kind: "robot link",
                name: a.clone(),
                known: rt.link_names(),
            })?;
            let in_robot = rt.link_index(b).ok();
            let in_object = object.tree.link_index(b).ok();
            let in_env = obstacles.iter().position(|o| &o.name == b);
            match (in_robot, in_object, in_env) {
                (Some(rb), None, None) => {
                    user_self.insert((ra.min(rb), ra.max(rb)));
                }
                (None, Some(ob), None) => {
                    user_obj.insert((ra, ob));
                }
                (None, None, Some(e)) => {
                    user_env.insert((ra, e));
                }
                (None, None, None) => {
                    let mut known = rt.link_names();
                    known.extend(object.tree.link_names());
                    known.extend(obstacles.iter().map(|o| o.name.clone()));
                    return Err(Error::UnknownName {
                        file: "<allowed_collisions>".into(),
                        kind: "link or obstacle",
                        name: b.clone(),
                        known,
                    });
                }
                _ => {
                    return Err(Error::Invalid {
                        what: format!("allowed_collisions [{a}, {b}]"),
                        message: format!(
                            "`{b}` names more than one of: a robot link, an object link, an obstacle"
                        ),
                    });
                }
            }
        }

        let group_of = |l: usize| rt.rigid_group(l);
        let mut allowed = Vec::new();
        let mut candidates = Vec::new();
        for (i, &a) in geo.iter().enumerate() {
            for &b in &geo[i + 1..] {
                let (ga, gb) = (group_of(a), group_of(b));
                // The group a moving link's parent belongs to (None: the base's rigid group).
                let parent_group =
                    |g: Option<usize>| g.map(|g| rt.links[g].parent.and_then(group_of));
                let reason = if ga == gb {
                    Some(AllowReason::Rigid)
                } else if parent_group(ga) == Some(gb) || parent_group(gb) == Some(ga) {
                    Some(AllowReason::Adjacent)
                } else if user_self.contains(&(a.min(b), a.max(b))) {
                    Some(AllowReason::User)
                } else {
                    None
                };
                match reason {
                    Some(r) => allowed.push(AllowedPair {
                        a: rt.links[a].name.clone(),
                        b: rt.links[b].name.clone(),
                        reason: r,
                    }),
                    None => candidates.push((a, b)),
                }
            }
        }
        // Pairs colliding in every sampled configuration.
        let mut always = vec![opts.acm_samples > 0; candidates.len()];
        if opts.acm_samples > 0 && !candidates.is_empty() {
            let mut rng = Pcg64Mcg::seed_from_u64(0xCA6E_AC3);
            let mut data = robot.data();
            let limits = rt.limits();
            let mut q = vec![0.0; rt.dof()];
            for _ in 0..opts.acm_samples {
                for (v, (lo, hi)) in q.iter_mut().zip(&limits) {
                    *v = if hi > lo {
                        rng.random_range(*lo..=*hi)
                    } else {
                        *lo
                    };
                }
                rt.forward(&q, &Pose::identity(), &mut data.poses);
                let mut any = false;
                for (k, &(a, b)) in candidates.iter().enumerate() {
                    if always[k] {
                        let hit = bodies_hit(
                            &data.poses[a],
                            &robot_bounds[a],
                            &rt.links[a].colliders,
                            &data.poses[b],
                            &robot_bounds[b],
                            &rt.links[b].colliders,
                            0.0,
                        );
                        always[k] = hit;
                        any |= hit;
                    }
                }
                if !any {
                    break;
                }
            }
        }
        let mut self_pairs = Vec::new();
        for (k, &(a, b)) in candidates.iter().enumerate() {
            if always[k] {
                allowed.push(AllowedPair {
                    a: rt.links[a].name.clone(),
                    b: rt.links[b].name.clone(),
                    reason: AllowReason::AlwaysColliding,
                });
            } else {
                self_pairs.push((a, b));
            }
        }
        allowed.sort();
        let mut env_pairs = Vec::new();
        let mut object_pairs = Vec::new();
        for &a in &geo {
            for (e, b) in obstacle_bounds.iter().enumerate() {
                if b.is_some() && !user_env.contains(&(a, e)) {
                    env_pairs.push((a, e));
                }
            }
            for (o, b) in object_bounds.iter().enumerate() {
                if b.is_some() && !user_obj.contains(&(a, o)) {
                    object_pairs.push((a, o));
                }
            }
        }
        Ok(CollisionWorld {
            robot,
            object,
            obstacles,
            margin: opts.margin,
            robot_bounds,
            object_bounds,
            obstacle_bounds,
            self_pairs,
            env_pairs,
            object_pairs,
            allowed,
        })
    }

    /// Fresh per-thread scratch space.
    pub fn data(&self) -> CollisionData {
        CollisionData {
            robot: self.robot.data(),
            object: self.object.data(),
            hand: vec![Pose::identity(); self.robot.hand.len()],
        }
    }

    /// The allowed-collision matrix (robot self pairs never checked), with reasons.
    pub fn allowed(&self) -> &[AllowedPair] {
        &self.allowed
    }

    /// Numbers of (self, environment, object) pairs checked.
    pub fn pair_counts(&self) -> (usize, usize, usize) {
        (
            self.self_pairs.len(),
            self.env_pairs.len(),
            self.object_pairs.len(),
        )
    }

    /// Places robot and object (FK into `data`).
    pub fn place(&self, base: &Pose, q: &[Real], rho: &[Real], data: &mut CollisionData) {
        self.robot.tree.forward(q, base, &mut data.robot.poses);
        self.object.forward(rho, &mut data.object);
    }

    /// Whether the robot at `base` with joints `q` collides with the obstacles, the object
    /// at `rho`, or itself. Stops at the first contact.
    pub fn in_collision(
        &self,
        base: &Pose,
        q: &[Real],
        rho: &[Real],
        data: &mut CollisionData,
    ) -> bool {
        self.place(base, q, rho, data);
        self.placed_in_collision(data)
    }

    /// As [`CollisionWorld::in_collision`], for poses already in `data` (see [`CollisionWorld::place`]).
    pub fn placed_in_collision(&self, data: &CollisionData) -> bool {
        let rl = &self.robot.tree.links;
        let rp = &data.robot.poses;
        let m = self.margin;
        for &(a, e) in &self.env_pairs {
            let o = &self.obstacles[e];
            if bodies_hit(
                &rp[a],
                &self.robot_bounds[a],
                &rl[a].colliders,
                &o.pose,
                &self.obstacle_bounds[e],
                &o.colliders,
                m,
            ) {
                return true;
            }
        }
        let ol = &self.object.tree.links;
        let op = &data.object.poses;
        for &(a, b) in &self.object_pairs {
            if bodies_hit(
                &rp[a],
                &self.robot_bounds[a],
                &rl[a].colliders,
                &op[b],
                &self.object_bounds[b],
                &ol[b].colliders,
                m,
            ) {
                return true;
            }
        }
        for &(a, b) in &self.self_pairs {
            if bodies_hit(
                &rp[a],
                &self.robot_bounds[a],
                &rl[a].colliders,
                &rp[b],
                &self.robot_bounds[b],
                &rl[b].colliders,
                m,
            ) {
                return true;
            }
        }
        false
    }

    /// Every colliding pair (signed distance ≤ margin), deepest first.
    pub fn report(
        &self,
        base: &Pose,
        q: &[Real],
        rho: &[Real],
        data: &mut CollisionData,
    ) -> CollisionReport {
        self.place(base, q, rho, data);
        let rl = &self.robot.tree.links;
        let ol = &self.object.tree.links;
        let rp = &data.robot.poses;
        let op = &data.object.poses;
        let m = self.margin;
        let mut contacts = Vec::new();
        let mut push = |a: String, ag, b: String, bg, d: Real| {
            if d <= m {
                contacts.push(Contact {
                    a,
                    a_group: ag,
                    b,
                    b_group: bg,
                    distance: d,
                });
            }
        };
        for &(a, e) in &self.env_pairs {
            let o = &self.obstacles[e];
            if bodies_hit(
                &rp[a],
                &self.robot_bounds[a],
                &rl[a].colliders,
                &o.pose,
                &self.obstacle_bounds[e],
                &o.colliders,
                m,
            ) {
                let d = signed_distance(&rp[a], &rl[a].colliders, &o.pose, &o.colliders);
                push(
                    rl[a].name.clone(),
                    Group::Robot,
                    o.name.clone(),
                    Group::Environment,
                    d.min(m),
                );
            }
        }
        for &(a, b) in &self.object_pairs {
            if bodies_hit(
                &rp[a],
                &self.robot_bounds[a],
                &rl[a].colliders,
                &op[b],
                &self.object_bounds[b],
                &ol[b].colliders,
                m,
            ) {
                let d = signed_distance(&rp[a], &rl[a].colliders, &op[b], &ol[b].colliders);
                push(
                    rl[a].name.clone(),
                    Group::Robot,
                    ol[b].name.clone(),
                    Group::Object,
                    d.min(m),
                );
            }
        }
        for &(a, b) in &self.self_pairs {
            if bodies_hit(
                &rp[a],
                &self.robot_bounds[a],
                &rl[a].colliders,
                &rp[b],
                &self.robot_bounds[b],
                &rl[b].colliders,
                m,
            ) {
                let d = signed_distance(&rp[a], &rl[a].colliders, &rp[b], &rl[b].colliders);
                push(
                    rl[a].name.clone(),
                    Group::Robot,
                    rl[b].name.clone(),
                    Group::Robot,
                    d.min(m),
                );
            }
        }
        contacts.sort_by(|x, y| x.distance.total_cmp(&y.distance));
        CollisionReport { contacts }
    }

    /// Whether the hand alone, with its tip frame at `tip_world`, touches the object at
    /// `rho` (and the obstacles when `with_environment`). The arm is ignored.
    pub fn hand_in_collision(
        &self,
        tip_world: &Pose,
        rho: &[Real],
        with_environment: bool,
        data: &mut CollisionData,
    ) -> bool {
        self.object.forward(rho, &mut data.object);
        self.robot.hand_poses(tip_world, &mut data.hand);
        self.placed_hand_in_collision(with_environment, data)
    }

    /// As [`CollisionWorld::hand_in_collision`] with the object already placed in `data`
    /// (the caging test moves the object, then the hand, without recomputing the other).
    pub fn placed_hand_in_collision(&self, with_environment: bool, data: &CollisionData) -> bool {
        let rl = &self.robot.tree.links;
        let ol = &self.object.tree.links;
        let m = self.margin;
        for (h, &a) in self.robot.hand.iter().enumerate() {
            let pa = &data.hand[h];
            for (b, l) in ol.iter().enumerate() {
                if bodies_hit(
                    pa,
                    &self.robot_bounds[a],
                    &rl[a].colliders,
                    &data.object.poses[b],
                    &self.object_bounds[b],
                    &l.colliders,
                    m,
                ) {
                    return true;
                }
            }
            if with_environment {
                for (e, o) in self.obstacles.iter().enumerate() {
                    if bodies_hit(
                        pa,
                        &self.robot_bounds[a],
                        &rl[a].colliders,
                        &o.pose,
                        &self.obstacle_bounds[e],
                        &o.colliders,
                        m,
                    ) {
                        return true;
                    }
                }
            }
        }
        false
    }

    /// The smallest signed distance between the hand (tip at `tip_world`) and the object at
    /// `rho`, with the pair's names (hand link, object link). Negative: penetration.
    pub fn hand_clearance(
        &self,
        tip_world: &Pose,
        rho: &[Real],
        data: &mut CollisionData,
    ) -> (Real, String, String) {
        self.object.forward(rho, &mut data.object);
        self.robot.hand_poses(tip_world, &mut data.hand);
        let rl = &self.robot.tree.links;
        let ol = &self.object.tree.links;
        let mut best = (Real::INFINITY, String::new(), String::new());
        for (h, &a) in self.robot.hand.iter().enumerate() {
            for (b, l) in ol.iter().enumerate() {
                if rl[a].colliders.is_empty() || l.colliders.is_empty() {
                    continue;
                }
                let d = signed_distance(
                    &data.hand[h],
                    &rl[a].colliders,
                    &data.object.poses[b],
                    &l.colliders,
                );
                if d < best.0 {
                    best = (d, rl[a].name.clone(), l.name.clone());
                }
            }
        }
        best
    }

    /// Every shape in the world with its pose (after [`CollisionWorld::place`]).
    pub fn placed_shapes<'a>(&'a self, data: &CollisionData) -> Vec<PlacedShape<'a>> {
        let mut out = Vec::new();
        let mut add = |tree: &'a KinematicTree, poses: &[Pose], group| {
            for (l, link) in tree.links.iter().enumerate() {
                for c in &link.colliders {
                    out.push(PlacedShape {
                        group,
                        owner: link.name.clone(),
                        kind: &c.spec.kind,
                        pose: poses[l] * c.spec.origin,
                    });
                }
            }
        };
        add(&self.robot.tree, &data.robot.poses, Group::Robot);
        add(&self.object.tree, &data.object.poses, Group::Object);
        for o in &self.obstacles {
            for c in &o.colliders {
                out.push(PlacedShape {
                    group: Group::Environment,
                    owner: o.name.clone(),
                    kind: &c.spec.kind,
                    pose: o.pose * c.spec.origin,
                });
            }
        }
        out
    }
}
