//! The collision world: robot (arm + hand), articulated object, static obstacles.
//!
//! Entry points: [`CollisionWorld::new`], [`CollisionWorld::data`],
//! [`CollisionWorld::in_collision`] (boolean, stops at the first contact),
//! [`CollisionWorld::report`] (every colliding pair with its depth),
//! [`CollisionWorld::hand_in_collision`] and [`CollisionWorld::hand_clearance`] (the hand
//! alone at a pose, against the object and optionally the obstacles: the caging test's
//! query), [`CollisionWorld::placed_shapes`] (every shape in the world, for peers and
//! pictures), [`CollisionWorld::allowed`] (the allowed-collision matrix with reasons),
//! [`CollisionWorld::tip_blocked`] (whether a tip pose leaves the arm no collision-free
//! configuration: the shapes the tip's pose alone places, against the obstacles).
//!
//! Culling: [`CollisionWorld::place`] computes one merged world AABB per link per query; a
//! pair of shapes whose link AABBs, then shape AABBs (the link's own for a one-shape link)
//! overlap is first tried along its separating axis from an earlier query on the same
//! thread ([`crate::narrow::AxisCache`], kept in [`CollisionData`]: it answers nearly every
//! pair of a planner's consecutive queries), then reaches the narrow phase only when the
//! shapes' bounding capsules overlap, where a box against a round or hull shape is first
//! tried along the box's face normals ([`crate::narrow`]). GJK climbs a large hull's vertex
//! graph for its support points.
//! Obstacles are static and placed once, when the world is built. The shape AABBs of an
//! obstacle or object link with several shapes are kept (the object's computed when it is
//! placed at a new rho), not recomputed for every robot link tested against them.
//!
//! Self pairs with one to three planned joints between their links keep a joint-space map
//! ([`crate::selfmap`], shared by the world's clones and threads): a query whose cell of
//! such a pair is proven to collide is answered before the robot is placed, and a pair that
//! has collided in the query's cell is tested before every other pair (and not again).
//! Verdicts never depend on what the maps learned; [`CollisionWorld::report`] does not use
//! them. A query answered from a map leaves the scratch space's poses as they were (call
//! [`CollisionWorld::place`] for poses).

use std::cell::Cell;
use std::collections::BTreeSet;
use std::sync::Arc;

use nalgebra::Vector3;

use parry3d_f64::bounding_volume::{Aabb, BoundingVolume};
use parry3d_f64::query;
use parry3d_f64::shape::ShapeType;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use serde::Serialize;

use crate::error::{Error, Result};
use crate::geometry::{Collider, ShapeKind};
use crate::math::{Pose, Real};
use crate::model::{KinData, KinematicTree, RobotModel};
use crate::narrow::AxisCache;
use crate::object::ArticulatedObject;
use crate::selfmap::SelfMap;
use crate::tip_fixed::TipPieces;

/// A static obstacle: shapes placed in the world.
#[derive(Debug, Clone)]
pub struct Obstacle {
    pub name: String,
    pub pose: Pose,
    /// Shapes relative to `pose`.
    pub colliders: Vec<Collider>,
}

impl Obstacle {
    /// One shape at `pose` (`name` is used in messages and in `[collision] allowed`).
    pub fn shape(name: impl Into<String>, pose: Pose, kind: ShapeKind) -> Result<Self> {
        let name = name.into();
        let c = Collider::new(
            crate::geometry::ShapeSpec {
                kind,
                origin: Pose::identity(),
            },
            &format!("obstacle `{name}`"),
        )?;
        Ok(Obstacle {
            name,
            pose,
            colliders: vec![c],
        })
    }

    /// A box of full sizes `size` (x, y, z) centred on `pose`.
    pub fn cuboid(name: impl Into<String>, pose: Pose, size: [Real; 3]) -> Result<Self> {
        Self::shape(
            name,
            pose,
            ShapeKind::Box {
                half_extents: [size[0] / 2.0, size[1] / 2.0, size[2] / 2.0],
            },
        )
    }

    /// A mesh file (STL, OBJ, COLLADA) scaled by `scale`, as its convex hull or as triangles.
    pub fn mesh_file(
        name: impl Into<String>,
        pose: Pose,
        path: &std::path::Path,
        scale: [Real; 3],
        mode: crate::geometry::MeshMode,
    ) -> Result<Self> {
        let name = name.into();
        let kind =
            crate::geometry::mesh_shape(path, scale, mode).map_err(|message| Error::Mesh {
                file: path.display().to_string(),
                link: format!("obstacle `{name}`"),
                mesh: path.display().to_string(),
                message,
            })?;
        Self::shape(name, pose, kind)
    }

    /// Every link with geometry of a URDF file (its joints at zero), the root at `pose`:
    /// one obstacle per link, named `name/link`.
    pub fn urdf_file(
        name: &str,
        pose: Pose,
        path: &std::path::Path,
        load: &crate::model::LoadOptions,
    ) -> Result<Vec<Self>> {
        let text = crate::io::read_text(path, crate::io::MAX_MODEL_FILE_BYTES)?;
        let tree = KinematicTree::from_urdf_str(
            &text,
            &path.display().to_string(),
            path.parent(),
            &crate::model::ActiveSet::Named(vec![]),
            None,
            load,
        )?;
        let mut poses = vec![Pose::identity(); tree.links.len()];
        tree.forward(&[], &pose, &mut poses);
        Ok(tree
            .links
            .iter()
            .zip(&poses)
            .filter(|(l, _)| !l.colliders.is_empty())
            .map(|(l, p)| Obstacle {
                name: format!("{name}/{}", l.name),
                pose: *p,
                colliders: l.colliders.clone(),
            })
            .collect())
    }
}

/// Which contacts a query ignores.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Contacts {
    /// None: every pair counts.
    #[default]
    All,
    /// The hand's links may touch the object's handle link: the approach onto a grasp and
    /// the retreat off it, where the fingers close and open around the handle (whose
    /// motion is not modelled) — as MoveIt allows gripper–object contacts while approaching.
    HandOnHandle,
    /// The hand's links may touch obstacle `e` (an index into the world's obstacles): the
    /// straight lines onto and off a movable item (a cup), where the fingers close and open
    /// around it.
    HandOnObstacle(usize),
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
    /// The gap (m, in [0, 0.1]) that the whole task's free motions keep from the obstacles,
    /// the object and the items (every robot link, and what the hand holds), on top of the
    /// margin ([`CollisionWorld::keeping`]). A free motion whose end is closer keeps what its
    /// ends keep; the straight lines go on past their length (up to twice) until their far
    /// end keeps it. Self pairs, the straight lines themselves, the hand's motions and
    /// caging keep the exact check. Default 0.01.
    pub clearance: Real,
}

/// The clearance default (m): a few centimetres of tracking lag at the elbow of a real arm
/// are a centimetre or less near the hand, where the free motions pass closest.
pub const DEFAULT_CLEARANCE: Real = 0.01;

impl Default for CollisionOptions {
    fn default() -> Self {
        CollisionOptions {
            margin: 0.0,
            allowed: Vec::new(),
            acm_samples: 1000,
            clearance: DEFAULT_CLEARANCE,
        }
    }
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

/// Per-thread scratch space for collision queries: link poses and world AABBs of the robot
/// and the object (refreshed by [`CollisionWorld::place`]), and the separating axes of
/// earlier queries ([`AxisCache`]: they make a query faster, never change its verdict).
#[derive(Debug, Clone)]
pub struct CollisionData {
    robot: KinData,
    object: KinData,
    robot_aabbs: Vec<Aabb>,
    object_aabbs: Vec<Aabb>,
    /// Every object shape's world AABB (unloosened), in shape order: placed with the
    /// object, so that a pair test against a link of many shapes looks them up.
    object_shape_aabbs: Vec<Aabb>,
    /// The rho the object was last placed at (placing is skipped when it is unchanged), and
    /// the padding of its boxes then (worlds keeping different gaps share scratch space).
    object_rho: Vec<Real>,
    object_pad: Real,
    object_valid: bool,
    /// Separating axes of shape pairs from earlier queries on this thread.
    axes: AxisCache,
    /// The self pair that made the last query collide (`NO_PAIR`: none did, or not a self pair).
    self_hit: Cell<u32>,
    /// Scratch for classifying a self map's cell: its centre and the links' poses there.
    centre_q: Vec<Real>,
    centre_poses: Vec<Pose>,
}

const NO_PAIR: u32 = u32::MAX;

impl CollisionData {
    /// The same scratch space without the remembered separating axes: every query runs the
    /// full narrow phase (the verdicts are the same; for measuring what the axes save).
    pub fn without_axis_cache(mut self) -> Self {
        self.axes = AxisCache::new(0);
        self
    }

    /// Robot link poses from the last placement (model link order).
    pub fn robot_poses(&self) -> &[Pose] {
        &self.robot.poses
    }

    /// Object link poses from the last placement.
    pub fn object_poses(&self) -> &[Pose] {
        &self.object.poses
    }
}

/// The local AABB of each link (all its shapes, in the link frame); `None` without geometry.
fn link_aabbs(tree: &KinematicTree) -> Vec<Option<Aabb>> {
    tree.links
        .iter()
        .map(|l| {
            let mut it = l.colliders.iter();
            let first = it.next()?.local_aabb;
            Some(it.fold(first, |acc, c| acc.merged(&c.local_aabb)))
        })
        .collect()
}

/// Each obstacle's box: its shapes' (in `shape_aabbs`, in order) merged, padded by `pad`.
fn obstacle_boxes(obstacles: &[Obstacle], shape_aabbs: &[Aabb], pad: Real) -> Vec<Aabb> {
    let mut shape_boxes = shape_aabbs.iter();
    obstacles
        .iter()
        .map(|o| {
            shape_boxes
                .by_ref()
                .take(o.colliders.len())
                .fold(Aabb::new_invalid(), |acc, b| acc.merged(b))
                .loosened(pad)
        })
        .collect()
}

fn world_aabbs(local: &[Option<Aabb>], poses: &[Pose], margin: Real, out: &mut [Aabb]) {
    for ((o, l), p) in out.iter_mut().zip(local).zip(poses) {
        if let Some(l) = l {
            *o = box_in_world(l, p).loosened(margin);
        }
    }
}

/// The world AABB of a local box at `pose`: parry's `Aabb::transform_by` with the rotation
/// matrix built once for both the centre and the extents (the hot loop of every query).
#[inline]
fn box_in_world(local: &Aabb, pose: &Pose) -> Aabb {
    let r = pose.rotation.to_rotation_matrix().into_inner();
    let centre = r * local.center().coords + pose.translation.vector;
    let half = r.abs() * local.half_extents();
    Aabb::new((centre - half).into(), (centre + half).into())
}

/// What a tip piece must lie inside an obstacle beyond the margin and the IK solution's
/// pose error for [`CollisionWorld::tip_blocked`] (m): far above the penetration depth's
/// own error, so that the full check of any solution finds the contact as well.
const TIP_SLACK: Real = 1e-5;

/// The range of body `i`'s `n` shapes among its group's shapes (`first`: the group's
/// first-shape numbers, in the world's numbering).
fn shape_range(first: &[usize], i: usize, n: usize) -> std::ops::Range<usize> {
    let start = first[i] - first[0];
    start..start + n
}

/// The self maps of the pairs that can have one (one to three planned joints between the
/// links, convex shapes): per pair its map's number, and the maps.
fn self_maps(rt: &KinematicTree, pairs: &[(usize, usize)]) -> (Vec<Option<u32>>, Arc<[SelfMap]>) {
    // How far a link's geometry reaches from its frame's origin.
    let radius = |l: usize| {
        rt.links[l]
            .colliders
            .iter()
            .map(|c| {
                let (lo, hi) = (c.local_aabb.mins, c.local_aabb.maxs);
                (0..3)
                    .map(|i| lo[i].abs().max(hi[i].abs()).powi(2))
                    .sum::<Real>()
                    .sqrt()
            })
            .fold(0.0, Real::max)
    };
    let limits = rt.limits();
    let mut maps = Vec::new();
    let of = pairs
        .iter()
        .enumerate()
        .map(|(k, &(a, b))| {
            let joints = rt.joints_between(a, b, radius(a), radius(b))?;
            let links = &rt.links;
            let map = SelfMap::new(
                k as u32,
                (a, b),
                &joints,
                &limits,
                (&links[a].colliders, &links[b].colliders),
            )?;
            maps.push(map);
            Some((maps.len() - 1) as u32)
        })
        .collect();
    (of, maps.into())
}

/// One link (or obstacle) placed in the world: its shapes, its pose, its world AABB.
#[derive(Clone, Copy)]
struct Body<'a> {
    colliders: &'a [Collider],
    pose: &'a Pose,
    aabb: &'a Aabb,
    /// The colliders' world AABBs (unloosened) when they are kept (obstacles, the placed
    /// object); else each pair test computes them.
    shape_aabbs: Option<&'a [Aabb]>,
    /// The number of the body's first shape among every shape in the world, and the
    /// thread's separating axes (the first body's: see [`AxisCache`]).
    first: usize,
    axes: Option<&'a AxisCache>,
}

#[inline]
fn narrow_hit(
    pa: &Pose,
    ca: &Collider,
    pb: &Pose,
    cb: &Collider,
    margin: Real,
    slot: Option<&Cell<[f32; 3]>>,
) -> bool {
    let (sa, sb) = (support(ca), support(cb));
    // The second shape's pose in the first's frame (not needed by every path).
    let rel = || pa.inv_mul(pb);
    let keep = |d: &Vector3<Real>| {
        if let (Some(slot), Some(a), Some(b)) = (slot, &sa, &sb) {
            AxisCache::remember(slot, d, a, b, &rel(), margin);
        }
    };
    // A box against anything but a box (parry's box–box is already a separating-axis
    // test): the box's face normals first.
    let (xa, xb) = (ca.shape.as_cuboid(), cb.shape.as_cuboid());
    if xa.is_some() != xb.is_some() {
        let (box_is_a, bp, bx, op, os) = match xa {
            Some(x) => (true, pa, x, pb, &sb),
            None => (false, pb, xb.expect("one is a box"), pa, &sa),
        };
        if let Some(os) = os
            && let Some(n) = crate::narrow::box_axes_separate(bp, &bx.half_extents, op, os, margin)
        {
            // The normal in the first shape's frame (`remember` tries both signs).
            if slot.is_some() {
                keep(&if box_is_a { n } else { rel().rotation * n });
            }
            return false;
        }
    }
    if (ca.hull.is_some() || cb.hull.is_some())
        && let (Some(a), Some(b)) = (&sa, &sb)
    {
        return if margin <= 0.0 {
            let (hit, dir) = crate::narrow::intersects(pa, a, pb, b);
            if !hit {
                keep(&dir);
            }
            hit
        } else {
            crate::narrow::distance(pa, a, pb, b) <= margin
        };
    }
    if margin <= 0.0 {
        // The pairs parry answers by GJK or by separating axes, answered the same way here
        // so that the separating direction can be kept; the rest (a ball: a point query;
        // triangles and half-spaces: their own tests) by parry's dispatcher.
        let special = |c: &Collider| {
            matches!(
                c.shape.shape_type(),
                ShapeType::Ball | ShapeType::Triangle | ShapeType::HalfSpace
            )
        };
        if let (Some(x), Some(y)) = (xa, xb) {
            return match crate::narrow::cuboids_apart(&rel(), x, y) {
                Some(n) => {
                    keep(&n);
                    false
                }
                None => true,
            };
        }
        if !special(ca)
            && !special(cb)
            && let (Some(a), Some(b)) = (&sa, &sb)
        {
            let (hit, dir) = crate::narrow::intersects(pa, a, pb, b);
            if !hit {
                keep(&dir);
            }
            return hit;
        }
        // Unsupported shape pairs count as colliding: conservative, never silently free.
        query::intersection_test(pa, ca.shape.as_ref(), pb, cb.shape.as_ref()).unwrap_or(true)
    } else {
        query::distance(pa, ca.shape.as_ref(), pb, cb.shape.as_ref())
            .map(|d| d <= margin)
            .unwrap_or(true)
    }
}

/// Whether a shape's pairs keep a separating axis between queries: primitives only, whose
/// support points cost a few flops. For a hull, a missed axis costs two support climbs and
/// a new one two or four more, which on random configurations outweighs the hits (UR5 and
/// Panda hull meshes: 2.9 → 3.9 µs per whole-robot check with the cache).
#[inline]
fn axis_kept(c: &Collider) -> bool {
    c.prim.is_some()
}

/// A collider's support function: its hull's climb, else parry's (none for meshes).
#[inline]
fn support(c: &Collider) -> Option<crate::narrow::Support<'_>> {
    use crate::narrow::Support;
    match (&c.prim, &c.hull) {
        (Some(p), _) => Some(Support::Primitive(p)),
        (None, Some(h)) => Some(Support::Hull(h)),
        (None, None) => c.shape.as_support_map().map(Support::Parry),
    }
}

/// Link AABBs, then shape AABBs, then bounding capsules, then the narrow phase (a
/// remembered separating axis first, when `a` carries the thread's [`AxisCache`]).
#[inline]
fn placed_hit(a: Body<'_>, b: Body<'_>, margin: Real) -> bool {
    if a.colliders.is_empty() || b.colliders.is_empty() || !a.aabb.intersects(b.aabb) {
        return false;
    }
    // A body with one shape has that shape's box as its own (tested above against `b`'s).
    let (one_a, one_b) = (a.colliders.len() == 1, b.colliders.len() == 1);
    let shape_aabb = |body: &Body<'_>, c: &Collider, k: usize| match body.shape_aabbs {
        Some(s) => s[k],
        None => box_in_world(&c.local_aabb, body.pose),
    };
    for (i, ca) in a.colliders.iter().enumerate() {
        let ba = if one_a {
            // Its box is padded by the margin the body was placed with, which may be less
            // than this pair's (a robot link against an obstacle where a gap is kept).
            a.aabb.loosened(margin)
        } else {
            let ba = shape_aabb(&a, ca, i).loosened(margin);
            if !ba.intersects(b.aabb) {
                continue;
            }
            ba
        };
        let pa = a.pose * ca.local;
        for (j, cb) in b.colliders.iter().enumerate() {
            if !one_b && !ba.intersects(&shape_aabb(&b, cb, j)) {
                continue;
            }
            let slot = (axis_kept(ca) && axis_kept(cb))
                .then(|| a.axes.and_then(|c| c.slot(a.first + i, b.first + j)))
                .flatten();
            let pb = b.pose * cb.local;
            // The axis that separated this pair last time, if it still does: first, as it
            // answers nearly every pair of a planner's consecutive queries.
            if let Some(slot) = slot
                && slot.get() != [0.0; 3]
                && let (Some(sa), Some(sb)) = (support(ca), support(cb))
                && AxisCache::apart(slot, &sa, &sb, &pa.inv_mul(&pb), margin)
            {
                continue;
            }
            if let (Some(x), Some(y)) = (&ca.bound, &cb.bound)
                && x.apart(a.pose, y, b.pose, margin)
            {
                continue;
            }
            if narrow_hit(&pa, ca, &pb, cb, margin, slot) {
                return true;
            }
        }
    }
    false
}

fn placed_distance(a: Body<'_>, b: Body<'_>) -> Real {
    let mut best = Real::INFINITY;
    for ca in a.colliders {
        let pa = a.pose * ca.local;
        for cb in b.colliders {
            let pb = b.pose * cb.local;
            let d = match query::contact(&pa, ca.shape.as_ref(), &pb, cb.shape.as_ref(), 0.0) {
                Ok(Some(c)) => c.dist,
                _ => query::distance(&pa, ca.shape.as_ref(), &pb, cb.shape.as_ref()).unwrap_or(0.0),
            };
            best = best.min(d);
        }
    }
    best
}

/// The robot, the object and the obstacles, with the pairs to check.
#[derive(Debug, Clone)]
pub struct CollisionWorld {
    pub robot: Arc<RobotModel>,
    pub object: Arc<ArticulatedObject>,
    pub obstacles: Vec<Obstacle>,
    pub margin: Real,
    /// The gap (m) the robot keeps here from the obstacles and the object, on top of the
    /// margin ([`CollisionWorld::keeping`]; 0: the exact check).
    gap: Real,
    /// The margin plus the gap: the distance at which a robot link collides with an
    /// obstacle or the object, and the padding of the obstacles' and the object's boxes
    /// (the links' are padded by the margin: a pair's boxes meet whenever the narrow phase
    /// could find the pair colliding, and self pairs see no more pairs than without a gap).
    box_pad: Real,
    robot_local: Vec<Option<Aabb>>,
    object_local: Vec<Option<Aabb>>,
    /// Obstacles are static: their world AABBs are computed once (and each shape's, in
    /// shape order).
    obstacle_aabbs: Vec<Aabb>,
    obstacle_shape_aabbs: Vec<Aabb>,
    /// Object links (with geometry) that move with the actuated joints.
    object_moving: Vec<usize>,
    self_pairs: Vec<(usize, usize)>,
    /// Per self pair, its joint-space map ([`SelfMap`]) if it has one: shared by every
    /// clone of the world and every thread.
    self_map_of: Vec<Option<u32>>,
    self_maps: Arc<[SelfMap]>,
    env_pairs: Vec<(usize, usize)>,
    object_pairs: Vec<(usize, usize)>,
    /// (moving object link, obstacle): the object must not swing or slide into the scene.
    object_env_pairs: Vec<(usize, usize)>,
    allowed: Vec<AllowedPair>,
    /// The robot's shapes placed by the tip's pose alone, each with the obstacles its
    /// link is checked against ([`CollisionWorld::tip_blocked`]).
    tip: TipPieces,
    /// The options the world was built with.
    options: CollisionOptions,
    /// The number of each robot link's, object link's and obstacle's first shape among
    /// every shape in the world (robot, then object, then obstacles), and the total.
    robot_first: Vec<usize>,
    object_first: Vec<usize>,
    obstacle_first: Vec<usize>,
    shapes: usize,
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
        Self::build(robot, object, obstacles, opts, None)
    }

    /// The same robot (its links possibly carrying more shapes: a held item) and object
    /// among other obstacles: the robot pairs this world found colliding in every sample
    /// stay allowed, the rest is rebuilt without sampling again (pairs new to the robot are
    /// checked). A multi-stage task's worlds, one per state of its items.
    pub fn rebuilt(&self, robot: Arc<RobotModel>, obstacles: Vec<Obstacle>) -> Result<Self> {
        let rt = &robot.tree;
        let always: BTreeSet<(usize, usize)> = self
            .allowed
            .iter()
            .filter(|p| p.reason == AllowReason::AlwaysColliding)
            .filter_map(|p| {
                let (a, b) = (rt.link_index(&p.a).ok()?, rt.link_index(&p.b).ok()?);
                Some((a.min(b), a.max(b)))
            })
            .collect();
        let opts = self.options.clone();
        Self::build(robot, self.object.clone(), obstacles, &opts, Some(&always))
    }

    fn build(
        robot: Arc<RobotModel>,
        object: Arc<ArticulatedObject>,
        obstacles: Vec<Obstacle>,
        opts: &CollisionOptions,
        known_always: Option<&BTreeSet<(usize, usize)>>,
    ) -> Result<Self> {
        crate::error::check_range("<collision options>", "margin", opts.margin, 0.0, 1.0)?;
        crate::error::check_range("<collision options>", "clearance", opts.clearance, 0.0, 0.1)?;
        let rt = &robot.tree;
        let robot_local = link_aabbs(rt);
        let object_local = link_aabbs(&object.tree);
        let obstacle_shape_aabbs: Vec<Aabb> = obstacles
            .iter()
            .flat_map(|o| {
                o.colliders
                    .iter()
                    .map(|c| box_in_world(&c.local_aabb, &o.pose))
            })
            .collect();
        let obstacle_aabbs = obstacle_boxes(&obstacles, &obstacle_shape_aabbs, opts.margin);
        let geo: Vec<usize> = (0..rt.links.len())
            .filter(|&l| !rt.links[l].colliders.is_empty())
            .collect();

        // User pairs, resolved by name.
        let mut user_self: BTreeSet<(usize, usize)> = BTreeSet::new();
        let mut user_env: BTreeSet<(usize, usize)> = BTreeSet::new();
        let mut user_obj: BTreeSet<(usize, usize)> = BTreeSet::new();
        let mut user_obj_env: BTreeSet<(usize, usize)> = BTreeSet::new();
        for (a, b) in &opts.allowed {
            // [object link, obstacle]: a part of the object allowed to touch an obstacle.
            if rt.link_index(a).is_err()
                && let Ok(oa) = object.tree.link_index(a)
                && let Some(e) = obstacles.iter().position(|o| &o.name == b)
            {
                user_obj_env.insert((oa, e));
                continue;
            }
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

        // Adjacency is between rigid bodies (links joined by fixed or frozen joints): two
        // links are adjacent when one planned joint separates their bodies.
        let group_of = |l: usize| rt.rigid_group(l);
        // The body a moving link's parent belongs to (None: the base's body).
        let parent_group = |g: Option<usize>| g.map(|g| rt.links[g].parent.and_then(group_of));
        let mut allowed = Vec::new();
        let mut candidates = Vec::new();
        for (i, &a) in geo.iter().enumerate() {
            for &b in &geo[i + 1..] {
                let (ga, gb) = (group_of(a), group_of(b));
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
        if let Some(known) = known_always {
            for (k, p) in candidates.iter().enumerate() {
                always[k] = known.contains(p);
            }
        } else if opts.acm_samples > 0 && !candidates.is_empty() {
            let mut rng = Pcg64Mcg::seed_from_u64(0x0CA6_EAC3);
            let mut data = robot.data();
            let mut aabbs = vec![Aabb::new_invalid(); rt.links.len()];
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
                world_aabbs(&robot_local, &data.poses, 0.0, &mut aabbs);
                let mut any = false;
                for (k, &(a, b)) in candidates.iter().enumerate() {
                    if always[k] {
                        let body = |l: usize| Body {
                            colliders: &rt.links[l].colliders,
                            pose: &data.poses[l],
                            aabb: &aabbs[l],
                            shape_aabbs: None,
                            first: 0,
                            axes: None,
                        };
                        let hit = placed_hit(body(a), body(b), 0.0);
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
        let (self_map_of, self_maps) = self_maps(rt, &self_pairs);
        let mut env_pairs = Vec::new();
        let mut object_pairs = Vec::new();
        for &a in &geo {
            for (e, o) in obstacles.iter().enumerate() {
                if !o.colliders.is_empty() && !user_env.contains(&(a, e)) {
                    env_pairs.push((a, e));
                }
            }
            for (o, l) in object.tree.links.iter().enumerate() {
                if !l.colliders.is_empty() && !user_obj.contains(&(a, o)) {
                    object_pairs.push((a, o));
                }
            }
        }
        let object_moving: Vec<usize> = (0..object.tree.links.len())
            .filter(|&l| {
                !object.tree.links[l].colliders.is_empty()
                    && object
                        .tree
                        .active
                        .iter()
                        .any(|j| object.tree.is_ancestor(j.link, l))
            })
            .collect();
        let object_env_pairs: Vec<(usize, usize)> = object_moving
            .iter()
            .flat_map(|&l| (0..obstacles.len()).map(move |e| (l, e)))
            .filter(|&(l, e)| !obstacles[e].colliders.is_empty() && !user_obj_env.contains(&(l, e)))
            .collect();
        // Every shape's number: the robot's links, then the object's, then the obstacles.
        let counts = (robot.tree.links.iter().map(|l| l.colliders.len()))
            .chain(object.tree.links.iter().map(|l| l.colliders.len()))
            .chain(obstacles.iter().map(|o| o.colliders.len()));
        let mut robot_first = Vec::new();
        let mut shapes = 0;
        for c in counts {
            robot_first.push(shapes);
            shapes += c;
        }
        let mut tip = TipPieces::of(&robot);
        for p in &mut tip.pieces {
            p.obstacles = env_pairs
                .iter()
                .filter(|&&(a, _)| a == p.link)
                .map(|&(_, e)| e)
                .collect();
        }
        let obstacle_first =
            robot_first.split_off(robot.tree.links.len() + object.tree.links.len());
        let object_first = robot_first.split_off(robot.tree.links.len());
        Ok(CollisionWorld {
            robot_first,
            object_first,
            obstacle_first,
            shapes,
            object_moving,
            object_env_pairs,
            robot,
            object,
            obstacles,
            margin: opts.margin,
            gap: 0.0,
            box_pad: opts.margin,
            robot_local,
            object_local,
            obstacle_aabbs,
            obstacle_shape_aabbs,
            self_pairs,
            self_map_of,
            self_maps,
            env_pairs,
            object_pairs,
            allowed,
            tip,
            options: opts.clone(),
        })
    }

    /// Fresh per-thread scratch space (it serves this world and every world
    /// [`CollisionWorld::keeping`] a gap made from it).
    pub fn data(&self) -> CollisionData {
        CollisionData {
            robot: self.robot.data(),
            object: self.object.data(),
            robot_aabbs: vec![Aabb::new_invalid(); self.robot.tree.links.len()],
            object_aabbs: vec![Aabb::new_invalid(); self.object.tree.links.len()],
            object_shape_aabbs: vec![
                Aabb::new_invalid();
                self.object
                    .tree
                    .links
                    .iter()
                    .map(|l| l.colliders.len())
                    .sum()
            ],
            object_rho: vec![Real::NAN; self.object.dof()],
            object_pad: self.box_pad,
            object_valid: false,
            axes: AxisCache::new(self.shapes),
            self_hit: Cell::new(NO_PAIR),
            centre_q: vec![0.0; self.robot.dof()],
            centre_poses: vec![Pose::identity(); self.robot.tree.links.len()],
        }
    }

    /// The allowed-collision matrix (robot self pairs never checked), with reasons.
    pub fn allowed(&self) -> &[AllowedPair] {
        &self.allowed
    }

    /// Number of (moving object link, obstacle) pairs checked along the task.
    pub fn object_environment_pairs(&self) -> usize {
        self.object_env_pairs.len()
    }

    /// Numbers of (self, environment, object) link pairs checked.
    pub fn pair_counts(&self) -> (usize, usize, usize) {
        (
            self.self_pairs.len(),
            self.env_pairs.len(),
            self.object_pairs.len(),
        )
    }

    fn robot_body<'a>(&'a self, data: &'a CollisionData, l: usize) -> Body<'a> {
        Body {
            colliders: &self.robot.tree.links[l].colliders,
            pose: &data.robot.poses[l],
            aabb: &data.robot_aabbs[l],
            shape_aabbs: None,
            first: self.robot_first[l],
            axes: Some(&data.axes),
        }
    }

    fn object_body<'a>(&'a self, data: &'a CollisionData, l: usize) -> Body<'a> {
        Body {
            colliders: &self.object.tree.links[l].colliders,
            pose: &data.object.poses[l],
            aabb: &data.object_aabbs[l],
            shape_aabbs: Some(self.object_shapes(&data.object_shape_aabbs, l)),
            first: self.object_first[l],
            axes: Some(&data.axes),
        }
    }

    /// Object link `l`'s shapes' world AABBs, from the last placement.
    fn object_shapes<'a>(&self, all: &'a [Aabb], l: usize) -> &'a [Aabb] {
        let n = self.object.tree.links[l].colliders.len();
        &all[shape_range(&self.object_first, l, n)]
    }

    fn obstacle_body(&self, e: usize) -> Body<'_> {
        let o = &self.obstacles[e];
        Body {
            colliders: &o.colliders,
            pose: &o.pose,
            aabb: &self.obstacle_aabbs[e],
            shape_aabbs: Some(
                &self.obstacle_shape_aabbs[shape_range(&self.obstacle_first, e, o.colliders.len())],
            ),
            first: self.obstacle_first[e],
            axes: None,
        }
    }

    /// Places the object at `rho` (FK and AABBs into `data`); nothing to do when `data`
    /// already holds that configuration.
    pub fn place_object(&self, rho: &[Real], data: &mut CollisionData) {
        if data.object_valid && data.object_rho == rho && data.object_pad == self.box_pad {
            return;
        }
        self.object.forward(rho, &mut data.object);
        world_aabbs(
            &self.object_local,
            &data.object.poses,
            self.box_pad,
            &mut data.object_aabbs,
        );
        // Only links of several shapes look theirs up (a link's one shape has its box).
        let mut k = 0;
        for (l, p) in self.object.tree.links.iter().zip(&data.object.poses) {
            let n = l.colliders.len();
            if n > 1 {
                for (out, c) in data.object_shape_aabbs[k..k + n]
                    .iter_mut()
                    .zip(&l.colliders)
                {
                    *out = box_in_world(&c.local_aabb, p);
                }
            }
            k += n;
        }
        data.object_rho.copy_from_slice(rho);
        data.object_pad = self.box_pad;
        data.object_valid = true;
    }

    /// Places robot and object (FK and AABBs into `data`).
    pub fn place(&self, base: &Pose, q: &[Real], rho: &[Real], data: &mut CollisionData) {
        self.robot.tree.forward(q, base, &mut data.robot.poses);
        world_aabbs(
            &self.robot_local,
            &data.robot.poses,
            self.margin,
            &mut data.robot_aabbs,
        );
        self.place_object(rho, data);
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
        self.in_collision_with(base, q, rho, data, Contacts::All)
    }

    /// As [`CollisionWorld::in_collision`], for poses already in `data` (see [`CollisionWorld::place`]).
    pub fn placed_in_collision(&self, data: &CollisionData) -> bool {
        self.placed_in_collision_with(data, Contacts::All, 0)
    }

    /// As [`CollisionWorld::in_collision`] with the contacts `allow` permits.
    pub fn in_collision_with(
        &self,
        base: &Pose,
        q: &[Real],
        rho: &[Real],
        data: &mut CollisionData,
        allow: Contacts,
    ) -> bool {
        // The self maps first: a cell proven to collide answers at once; pairs that have
        // collided in their cell are tested before the others.
        let mut met = 0u64;
        for (i, m) in self.self_maps.iter().enumerate() {
            match m.look(q) {
                Some(true) => return true,
                Some(false) if i < 64 => met |= 1 << i,
                _ => {}
            }
        }
        self.place(base, q, rho, data);
        let hit = (met != 0 && self.met_self_hit(data, met))
            || self.placed_in_collision_with(data, allow, met);
        if hit {
            self.learn_self_hit(q, data);
        }
        hit
    }

    /// Whether one of the self maps' pairs in `met` (a bit per map) collides.
    #[inline]
    fn met_self_hit(&self, data: &CollisionData, mut met: u64) -> bool {
        let ra = &data.robot_aabbs;
        while met != 0 {
            let m = &self.self_maps[met.trailing_zeros() as usize];
            met &= met - 1;
            if ra[m.a].intersects(&ra[m.b])
                && placed_hit(
                    self.robot_body(data, m.a),
                    self.robot_body(data, m.b),
                    self.margin,
                )
            {
                data.self_hit.set(m.pair);
                return true;
            }
        }
        false
    }

    /// After a colliding query at `q`: the self map of the pair that collided learns.
    fn learn_self_hit(&self, q: &[Real], data: &mut CollisionData) {
        let p = data.self_hit.get();
        let Some(m) = self.self_map_of.get(p as usize).copied().flatten() else {
            return;
        };
        let map = &self.self_maps[m as usize];
        if let Some(i) = map.wants_class(q, &mut data.centre_q) {
            self.robot
                .tree
                .forward(&data.centre_q, &Pose::identity(), &mut data.centre_poses);
            let links = &self.robot.tree.links;
            map.learn(
                i,
                (&data.centre_poses[map.a], &data.centre_poses[map.b]),
                (&links[map.a].colliders, &links[map.b].colliders),
                self.margin,
            );
        }
    }

    /// Forgets what the self maps learned, in this world and its clones: the next query
    /// runs as on a world just built. For benches that time cold queries.
    #[doc(hidden)]
    pub fn forget_learned(&self) {
        for m in self.self_maps.iter() {
            m.forget();
        }
    }

    /// Every self map's cells proven to collide, with the pair's link names: for tests.
    #[doc(hidden)]
    pub fn self_map_hits(&self) -> Vec<(String, String, Vec<crate::selfmap::MapCell>)> {
        let links = &self.robot.tree.links;
        self.self_maps
            .iter()
            .map(|m| {
                (
                    links[m.a].name.clone(),
                    links[m.b].name.clone(),
                    m.hit_cells(),
                )
            })
            .collect()
    }

    /// Whether the pair (robot link `a`, object link `b`) is one `allow` permits to touch.
    pub fn contact_allowed(&self, a: usize, b: usize, allow: Contacts) -> bool {
        allow == Contacts::HandOnHandle && b == self.object.handle && self.robot.hand.contains(&a)
    }

    /// Whether the pair (robot link `a`, obstacle `e`) is one `allow` permits to touch.
    pub fn obstacle_contact_allowed(&self, a: usize, e: usize, allow: Contacts) -> bool {
        allow == Contacts::HandOnObstacle(e) && self.robot.hand.contains(&a)
    }

    /// The robot's shapes placed by the tip's pose alone ([`crate::tip_fixed`]).
    pub fn tip_pieces(&self) -> &TipPieces {
        &self.tip
    }

    /// Whether every configuration that puts the tip at `tip_world` collides: one of the
    /// robot's shapes placed by the tip's pose alone ([`crate::tip_fixed`]: the hand, the
    /// flange, a ball at a spherical wrist's centre) lies inside an obstacle deeper than
    /// the margin plus the tip's pose error, `err` = (position tolerance, orientation
    /// tolerance) of the IK solution, plus 10 µm. `true` only when the full check of any
    /// such solution would find that contact too; pairs `allow` permits are skipped, as
    /// there. The object is not tested (the hand is often close around its handle, and a
    /// penetration depth costs more than the IK solve it would save).
    pub fn tip_blocked(&self, tip_world: &Pose, allow: Contacts, err: (Real, Real)) -> bool {
        let Some(all) = &self.tip.aabb else {
            return false;
        };
        let m = self.margin;
        let around = box_in_world(all, tip_world).loosened(m);
        if !self.obstacle_aabbs.iter().any(|o| o.intersects(&around)) {
            return false;
        }
        self.tip.pieces.iter().any(|p| {
            let pw = tip_world * p.in_tip;
            let bw = box_in_world(&p.aabb, &pw).loosened(m);
            let depth = m - (TIP_SLACK + err.0 + err.1 * p.lever);
            p.obstacles.iter().any(|&e| {
                let o = &self.obstacles[e];
                let boxes = &self.obstacle_shape_aabbs
                    [shape_range(&self.obstacle_first, e, o.colliders.len())];
                bw.intersects(&self.obstacle_aabbs[e])
                    && !self.obstacle_contact_allowed(p.link, e, allow)
                    && o.colliders.iter().zip(boxes).any(|(c, b)| {
                        let pc = o.pose * c.local;
                        bw.intersects(b)
                            && matches!(
                                query::contact(&pw, p.shape.as_ref(), &pc, c.shape.as_ref(), depth.max(0.0)),
                                Ok(Some(k)) if k.dist < depth
                            )
                    })
            })
        })
    }

    /// The pair loop; the self maps' pairs in `met` (a bit per map) were just tested free
    /// by [`Self::met_self_hit`] and are not tested again.
    fn placed_in_collision_with(&self, data: &CollisionData, allow: Contacts, met: u64) -> bool {
        let m = self.margin;
        // The links' boxes first, inline: most pairs end there (a link without geometry has
        // an empty box, which meets nothing).
        let (ra, oa) = (&data.robot_aabbs, &data.object_aabbs);
        data.self_hit.set(NO_PAIR);
        let pad = self.box_pad;
        self.env_pairs.iter().any(|&(a, e)| {
            ra[a].intersects(&self.obstacle_aabbs[e])
                && !self.obstacle_contact_allowed(a, e, allow)
                && placed_hit(self.robot_body(data, a), self.obstacle_body(e), pad)
        }) || self.object_pairs.iter().any(|&(a, b)| {
            ra[a].intersects(&oa[b])
                && !self.contact_allowed(a, b, allow)
                && placed_hit(self.robot_body(data, a), self.object_body(data, b), pad)
        }) || self.self_pairs.iter().enumerate().any(|(k, &(a, b))| {
            let tested =
                met != 0 && matches!(self.self_map_of[k], Some(i) if i < 64 && met & (1 << i) != 0);
            let hit = !tested
                && ra[a].intersects(&ra[b])
                && placed_hit(self.robot_body(data, a), self.robot_body(data, b), m);
            if hit {
                data.self_hit.set(k as u32);
            }
            hit
        })
    }

    /// Every colliding pair (signed distance ≤ margin; against the obstacles and the object,
    /// ≤ the margin plus the gap this world keeps), deepest first.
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
        let m = self.margin;
        let mut contacts = Vec::new();
        let mut push = |a: &str, ag, b: &str, bg, x: Body<'_>, y: Body<'_>, m: Real| {
            if placed_hit(x, y, m) {
                let d = placed_distance(x, y).min(m);
                contacts.push(Contact {
                    a: a.to_string(),
                    a_group: ag,
                    b: b.to_string(),
                    b_group: bg,
                    distance: d,
                });
            }
        };
        for &(a, e) in &self.env_pairs {
            push(
                &rl[a].name,
                Group::Robot,
                &self.obstacles[e].name,
                Group::Environment,
                self.robot_body(data, a),
                self.obstacle_body(e),
                self.box_pad,
            );
        }
        for &(a, b) in &self.object_pairs {
            push(
                &rl[a].name,
                Group::Robot,
                &ol[b].name,
                Group::Object,
                self.robot_body(data, a),
                self.object_body(data, b),
                self.box_pad,
            );
        }
        for &(a, b) in &self.self_pairs {
            push(
                &rl[a].name,
                Group::Robot,
                &rl[b].name,
                Group::Robot,
                self.robot_body(data, a),
                self.robot_body(data, b),
                m,
            );
        }
        contacts.sort_by(|x, y| x.distance.total_cmp(&y.distance));
        CollisionReport { contacts }
    }

    /// Obstacle `e` against the other obstacles and the object at `rho`: every touching
    /// pair (a = obstacle `e`, b = the other), deepest first (an item where it rests).
    pub fn obstacle_report(
        &self,
        e: usize,
        rho: &[Real],
        data: &mut CollisionData,
    ) -> Vec<Contact> {
        self.place_object(rho, data);
        let m = self.margin;
        let me = self.obstacle_body(e);
        let name = &self.obstacles[e].name;
        let contact = |b: String, bg, other: Body<'_>| {
            placed_hit(me, other, m).then(|| Contact {
                a: name.clone(),
                a_group: Group::Environment,
                b,
                b_group: bg,
                distance: placed_distance(me, other).min(m),
            })
        };
        let mut out: Vec<Contact> = (0..self.obstacles.len())
            .filter(|&o| o != e && !self.obstacles[o].colliders.is_empty())
            .filter_map(|o| {
                contact(
                    self.obstacles[o].name.clone(),
                    Group::Environment,
                    self.obstacle_body(o),
                )
            })
            .collect();
        out.extend(
            (0..self.object.tree.links.len())
                .filter(|&l| !self.object.tree.links[l].colliders.is_empty())
                .filter_map(|l| {
                    contact(
                        self.object.tree.links[l].name.clone(),
                        Group::Object,
                        self.object_body(data, l),
                    )
                }),
        );
        out.sort_by(|x, y| x.distance.total_cmp(&y.distance));
        out
    }

    /// The object's moving links against the obstacles with the object at `rho`: every
    /// colliding pair (a = object link, b = obstacle), deepest first. Empty when the object
    /// moves freely there. The robot plays no part.
    pub fn object_report(&self, rho: &[Real], data: &mut CollisionData) -> Vec<Contact> {
        self.place_object(rho, data);
        let m = self.margin;
        let mut contacts: Vec<Contact> = self
            .object_env_pairs
            .iter()
            .filter(|&&(l, e)| placed_hit(self.object_body(data, l), self.obstacle_body(e), m))
            .map(|&(l, e)| Contact {
                a: self.object.tree.links[l].name.clone(),
                a_group: Group::Object,
                b: self.obstacles[e].name.clone(),
                b_group: Group::Environment,
                distance: placed_distance(self.object_body(data, l), self.obstacle_body(e)).min(m),
            })
            .collect();
        contacts.sort_by(|x, y| x.distance.total_cmp(&y.distance));
        contacts
    }

    /// Whether the object at `rho` touches an obstacle (see [`CollisionWorld::object_report`]).
    pub fn object_in_collision(&self, rho: &[Real], data: &mut CollisionData) -> bool {
        self.place_object(rho, data);
        let m = self.margin;
        self.object_env_pairs
            .iter()
            .any(|&(l, e)| placed_hit(self.object_body(data, l), self.obstacle_body(e), m))
    }

    /// Places the hand alone with its tip frame at `tip_world` (the arm is not moved: its
    /// link poses in `data` are stale until the next [`CollisionWorld::place`]).
    pub fn place_hand(&self, tip_world: &Pose, data: &mut CollisionData) {
        self.place_hand_shaped(tip_world, &self.robot.hand_offsets, data);
    }

    /// As [`CollisionWorld::place_hand`] with the hand links at `offsets` (their poses in
    /// the tip frame, in the order of the robot's `hand`): the hand opened or closed
    /// ([`crate::hand::Hand::offsets`]).
    pub fn place_hand_shaped(&self, tip_world: &Pose, offsets: &[Pose], data: &mut CollisionData) {
        debug_assert_eq!(offsets.len(), self.robot.hand.len());
        for (&l, off) in self.robot.hand.iter().zip(offsets) {
            data.robot.poses[l] = tip_world * off;
            if let Some(local) = &self.robot_local[l] {
                data.robot_aabbs[l] =
                    box_in_world(local, &data.robot.poses[l]).loosened(self.margin);
            }
        }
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
        self.place_object(rho, data);
        self.place_hand(tip_world, data);
        self.placed_hand_in_collision(with_environment, data)
    }

    /// As [`CollisionWorld::hand_in_collision`] with the object and the hand already placed
    /// ([`CollisionWorld::place_object`], [`CollisionWorld::place_hand`]): the caging test
    /// moves one without recomputing the other.
    pub fn placed_hand_in_collision(&self, with_environment: bool, data: &CollisionData) -> bool {
        let m = self.margin;
        self.robot.hand.iter().any(|&a| {
            let body = self.robot_body(data, a);
            (0..self.object.tree.links.len())
                .any(|b| placed_hit(body, self.object_body(data, b), m))
                || (with_environment
                    && (0..self.obstacles.len())
                        .any(|e| placed_hit(body, self.obstacle_body(e), m)))
        })
    }

    /// The first pair of the placed hand (after [`CollisionWorld::place_hand_shaped`] and
    /// [`CollisionWorld::place_object`]) and the object or an obstacle that touches, as
    /// (hand link, object link or obstacle, signed distance in m).
    pub fn placed_hand_contact(&self, data: &CollisionData) -> Option<(String, String, Real)> {
        let m = self.margin;
        let rl = &self.robot.tree.links;
        for &a in &self.robot.hand {
            let body = self.robot_body(data, a);
            for (b, link) in self.object.tree.links.iter().enumerate() {
                let other = self.object_body(data, b);
                if placed_hit(body, other, m) {
                    return Some((
                        rl[a].name.clone(),
                        link.name.clone(),
                        placed_distance(body, other),
                    ));
                }
            }
            for (e, o) in self.obstacles.iter().enumerate() {
                let other = self.obstacle_body(e);
                if placed_hit(body, other, m) {
                    return Some((
                        rl[a].name.clone(),
                        o.name.clone(),
                        placed_distance(body, other),
                    ));
                }
            }
        }
        None
    }

    /// As [`CollisionWorld::placed_hand_in_collision`] without obstacles, against only the
    /// object links that move with its joints: what can newly touch a still hand while the
    /// object moves (the caging tests' inner loop).
    pub fn placed_hand_hits_moving_object(&self, data: &CollisionData) -> bool {
        let m = self.margin;
        self.robot.hand.iter().any(|&a| {
            let body = self.robot_body(data, a);
            self.object_moving
                .iter()
                .any(|&b| placed_hit(body, self.object_body(data, b), m))
        })
    }

    /// Whether the hand alone, tip at `tip_world`, touches any obstacle (the object ignored).
    pub fn hand_hits_environment(&self, tip_world: &Pose, data: &mut CollisionData) -> bool {
        self.place_hand(tip_world, data);
        let m = self.margin;
        self.robot.hand.iter().any(|&a| {
            (0..self.obstacles.len())
                .any(|e| placed_hit(self.robot_body(data, a), self.obstacle_body(e), m))
        })
    }

    /// The smallest signed distance between the hand (tip at `tip_world`) and the object at
    /// `rho`, with the pair's names (hand link, object link). Negative: penetration. Infinite
    /// (with empty names) when the hand or the object has no geometry.
    pub fn hand_clearance(
        &self,
        tip_world: &Pose,
        rho: &[Real],
        data: &mut CollisionData,
    ) -> (Real, String, String) {
        self.place_object(rho, data);
        self.place_hand(tip_world, data);
        let rl = &self.robot.tree.links;
        let ol = &self.object.tree.links;
        let mut best = (Real::INFINITY, String::new(), String::new());
        for &a in &self.robot.hand {
            for (b, link) in ol.iter().enumerate() {
                let (x, y) = (self.robot_body(data, a), self.object_body(data, b));
                if x.colliders.is_empty() || y.colliders.is_empty() {
                    continue;
                }
                let d = placed_distance(x, y);
                if d < best.0 {
                    best = (d, rl[a].name.clone(), link.name.clone());
                }
            }
        }
        best
    }

    /// This world with the robot keeping `gap` (m, on top of the margin; clamped into
    /// [0, 0.1]) from the obstacles, the object and the items: a query there collides when a
    /// robot link comes closer than that. Self pairs and the hand-only queries keep the
    /// margin. Cheap (no sampling; the pairs and the learned self maps shared).
    pub fn keeping(&self, gap: Real) -> CollisionWorld {
        let gap = if gap.is_finite() {
            gap.clamp(0.0, 0.1)
        } else {
            0.0
        };
        let box_pad = self.margin + gap;
        CollisionWorld {
            gap,
            obstacle_aabbs: obstacle_boxes(&self.obstacles, &self.obstacle_shape_aabbs, box_pad),
            box_pad,
            ..self.clone()
        }
    }

    /// The gap (m) the robot keeps in this world ([`CollisionWorld::keeping`]; 0: exact).
    pub fn gap(&self) -> Real {
        self.gap
    }

    /// The clearance asked for ([`CollisionOptions::clearance`]).
    pub fn clearance(&self) -> Real {
        self.options.clearance
    }

    /// The smallest signed distance (m) from a robot link to an obstacle or the object,
    /// with the pair (link, obstacle or object link), for the robot placed in `data`
    /// ([`CollisionWorld::place`]); pairs whose boxes are farther apart than `within` are
    /// skipped (their distance is larger). `None` when no pair is that close.
    pub fn placed_clearance(
        &self,
        data: &CollisionData,
        within: Real,
    ) -> Option<(Real, String, String)> {
        let (ra, oa) = (&data.robot_aabbs, &data.object_aabbs);
        let near = |x: &Aabb, y: &Aabb| x.loosened(within).intersects(y);
        let mut best: Option<(Real, usize, Option<usize>, usize)> = None;
        let mut take = |d: Real, a: usize, obstacle: Option<usize>, b: usize| {
            if d <= within && best.is_none_or(|x| d < x.0) {
                best = Some((d, a, obstacle, b));
            }
        };
        for &(a, e) in &self.env_pairs {
            if near(&ra[a], &self.obstacle_aabbs[e]) {
                let d = placed_distance(self.robot_body(data, a), self.obstacle_body(e));
                take(d, a, Some(e), 0);
            }
        }
        for &(a, b) in &self.object_pairs {
            if near(&ra[a], &oa[b]) {
                let d = placed_distance(self.robot_body(data, a), self.object_body(data, b));
                take(d, a, None, b);
            }
        }
        best.map(|(d, a, e, b)| {
            let other = match e {
                Some(e) => self.obstacles[e].name.clone(),
                None => self.object.tree.links[b].name.clone(),
            };
            (d, self.robot.tree.links[a].name.clone(), other)
        })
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
