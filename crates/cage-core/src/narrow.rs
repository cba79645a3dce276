//! The narrow phase's fast paths: bounding capsules (a cheap test that two shapes are
//! apart, run before GJK) and a hill-climbing support function for convex hulls.
//!
//! Entry points: [`BoundingCapsule::of_points`] (a capsule around a point cloud, along its
//! principal axis), [`BoundingCapsule::of_collider_shape`] (exact for spheres, capsules and
//! cylinders; around the vertices for boxes, hulls and meshes), [`BoundingCapsule::moved`],
//! [`BoundingCapsule::apart`] (the two capsules, each at its pose, are farther apart than a
//! margin: then so are the shapes they enclose); [`box_axes_separate`] (a box's face
//! normals as separating axes); [`Primitive::of`] (a primitive held by value, for direct
//! support calls); [`HullSupport::new`] (a hull's vertex
//! graph) and [`intersects`] / [`distance`] (GJK through [`Support`], which climbs a
//! hull's vertex graph instead of scanning every vertex; [`intersects`] asks the boolean
//! GJK of [`crate::gjk`] first and parry's only near contact); [`AxisCache`] (a separating axis
//! per pair of shapes, remembered between queries: [`AxisCache::apart`] tries it first,
//! [`AxisCache::remember`] keeps the axis a test found).
//!
//! An arm link is long and thin, so its world AABB is loose whenever the link is turned,
//! and many link pairs whose boxes overlap are far apart. GJK on a convex hull of a few
//! hundred vertices costs a microsecond or more, because every support point scans every
//! vertex. A segment–segment distance costs a few dozen flops.

use std::cell::Cell;

use nalgebra::{Matrix3, Point3, SymmetricEigen, Unit, Vector3};
use parry3d_f64::query::details::{
    closest_points_segment_segment_with_locations_nD, distance_support_map_support_map,
    intersection_test_support_map_support_map_with_params,
};
use parry3d_f64::query::gjk::VoronoiSimplex;
use parry3d_f64::query::sat;
use parry3d_f64::shape::{
    Ball, Capsule, Cone, ConvexPolyhedron, Cuboid, Cylinder, Segment, Shape, SupportMap, TypedShape,
};

use crate::math::{Pose, Real};

/// Cells along each side of a cube-map face in [`HullSupport`]'s table of starting vertices.
const SEED_GRID: usize = 8;

/// The cube-map cell of a direction: the face of its largest coordinate (and that
/// coordinate's sign), then the other two coordinates over it, each in `SEED_GRID` bins.
#[inline]
fn seed_cell(dir: &Vector3<Real>) -> usize {
    let k = dir.iamax();
    let m = dir[k].abs();
    let bin = |x: Real| (((x / m + 1.0) * 0.5 * SEED_GRID as Real) as usize).min(SEED_GRID - 1);
    let face = 2 * k + usize::from(dir[k] > 0.0);
    (face * SEED_GRID + bin(dir[(k + 1) % 3])) * SEED_GRID + bin(dir[(k + 2) % 3])
}

/// Below this many vertices a hull's support point is a plain scan.
const CLIMB_FROM: usize = 24;

/// A convex hull's vertices and their neighbours on the hull's faces: the support point in
/// a direction is found by walking to better neighbours, which on a convex polytope ends
/// at the best vertex (a vertex no neighbour improves on is a global maximum).
#[derive(Debug, Clone)]
pub struct HullSupport {
    points: Vec<Point3<Real>>,
    /// Neighbours of vertex `i`: `adj[start[i]..start[i + 1]]`.
    start: Vec<u32>,
    adj: Vec<u32>,
    /// Where each walk begins: the best vertex for the centre direction of each cell of a
    /// cube map (`SEED_GRID`² cells on each of the six faces), so that a walk takes a step
    /// or two instead of crossing the hull.
    seeds: Vec<u32>,
}

impl HullSupport {
    /// The vertex graph of a parry hull; `None` when the hull is small enough for a scan, or
    /// not convex to rounding (a walk could stop short of the best vertex).
    pub fn new(hull: &ConvexPolyhedron) -> Option<HullSupport> {
        let points = hull.points().to_vec();
        if points.len() < CLIMB_FROM {
            return None;
        }
        let mut nb: Vec<Vec<u32>> = vec![Vec::new(); points.len()];
        let fv = hull.vertices_adj_to_face();
        // The hull's edges (those left on the boundary of its merged, planar faces): on a
        // convex polytope a vertex that no edge-neighbour improves on is the best one.
        let fe = hull.edges_adj_to_face();
        let edges = hull.edges();
        for f in hull.faces() {
            let (first, n) = (
                f.first_vertex_or_edge as usize,
                f.num_vertices_or_edges as usize,
            );
            for &e in fe.get(first..first + n)? {
                let v = edges.get(e as usize)?.vertices;
                let (a, b) = (v[0], v[1]);
                if a != b && (a as usize) < points.len() && (b as usize) < points.len() {
                    nb[a as usize].push(b);
                    nb[b as usize].push(a);
                }
            }
        }
        let (mut start, mut adj) = (Vec::with_capacity(points.len() + 1), Vec::new());
        for v in &mut nb {
            v.sort_unstable();
            v.dedup();
            start.push(adj.len() as u32);
            adj.extend_from_slice(v);
        }
        start.push(adj.len() as u32);
        // The walk is only right on a convex polytope: every point on the inner side of
        // every face's plane. A hull built from degenerate (coplanar, rounded) input can
        // fail that by a little; it then keeps the scan.
        let scale = points.iter().map(|p| p.coords.amax()).fold(0.0, Real::max);
        let tol = 1e-9 * (1.0 + scale);
        for f in hull.faces() {
            let first = f.first_vertex_or_edge as usize;
            let vs = &fv[first..first + f.num_vertices_or_edges as usize];
            let n = f.normal.into_inner();
            let plane = vs
                .iter()
                .map(|&v| points[v as usize].coords.dot(&n))
                .fold(Real::MIN, Real::max);
            if points.iter().any(|p| p.coords.dot(&n) > plane + tol) {
                return None;
            }
        }
        // Each cell's centre direction, its best vertex: by a scan for the first cell, then
        // by a climb from the previous cell's (exact on a convex polytope, and a few steps
        // each instead of a scan of them all). The scan looks at vertices with edges only:
        // a point inside a merged face has none, and a walk from it would go nowhere.
        let g = SEED_GRID as Real;
        let mut hull = HullSupport {
            points,
            start,
            adj,
            seeds: vec![0; 6 * SEED_GRID * SEED_GRID],
        };
        let mut from = usize::MAX;
        for cell in 0..hull.seeds.len() {
            let (face, u, v) = (
                cell / (SEED_GRID * SEED_GRID),
                cell / SEED_GRID % SEED_GRID,
                cell % SEED_GRID,
            );
            let k = face / 2;
            let mut d = Vector3::zeros();
            d[k] = if face % 2 == 1 { 1.0 } else { -1.0 };
            d[(k + 1) % 3] = (u as Real + 0.5) / g * 2.0 - 1.0;
            d[(k + 2) % 3] = (v as Real + 0.5) / g * 2.0 - 1.0;
            debug_assert_eq!(seed_cell(&d), cell);
            from = if from == usize::MAX {
                let (p, st) = (&hull.points, &hull.start);
                (0..p.len())
                    .filter(|&i| st[i] < st[i + 1])
                    .max_by(|&i, &j| p[i].coords.dot(&d).total_cmp(&p[j].coords.dot(&d)))
                    .unwrap_or(0)
            } else {
                hull.climb(from, &d)
            };
            hull.seeds[cell] = from as u32;
        }
        Some(hull)
    }

    /// The vertex farthest along `dir`, walking from vertex `at`.
    #[inline]
    fn climb(&self, mut at: usize, dir: &Vector3<Real>) -> usize {
        let mut best = self.points[at].coords.dot(dir);
        loop {
            let mut moved = false;
            for &n in &self.adj[self.start[at] as usize..self.start[at + 1] as usize] {
                let v = self.points[n as usize].coords.dot(dir);
                if v > best {
                    (best, at, moved) = (v, n as usize, true);
                }
            }
            if !moved {
                return at;
            }
        }
    }

    /// The vertex farthest along `dir`.
    #[inline]
    pub fn support(&self, dir: &Vector3<Real>) -> Point3<Real> {
        self.points[self.climb(self.seeds[seed_cell(dir)] as usize, dir)]
    }
}

/// A primitive's parry shape held by value, so that its support point is a direct call
/// (not two dynamic ones: the shape's, then its support map's).
#[derive(Debug, Clone, Copy)]
pub enum Primitive {
    Cuboid(Cuboid),
    Cylinder(Cylinder),
    Capsule(Capsule),
    Ball(Ball),
    Cone(Cone),
}

impl Primitive {
    /// The primitive a parry shape is, if it is one.
    pub fn of(shape: &dyn Shape) -> Option<Primitive> {
        Some(match shape.as_typed_shape() {
            TypedShape::Cuboid(c) => Primitive::Cuboid(*c),
            TypedShape::Cylinder(c) => Primitive::Cylinder(*c),
            TypedShape::Capsule(c) => Primitive::Capsule(*c),
            TypedShape::Ball(b) => Primitive::Ball(*b),
            TypedShape::Cone(c) => Primitive::Cone(*c),
            _ => return None,
        })
    }
}

/// A shape's support function for GJK: a primitive's, a hull's climb, or parry's own.
pub enum Support<'a> {
    Primitive(&'a Primitive),
    Hull(&'a HullSupport),
    Parry(&'a dyn SupportMap),
}

impl SupportMap for Support<'_> {
    #[inline]
    fn local_support_point(&self, dir: &Vector3<Real>) -> Point3<Real> {
        match self {
            Support::Primitive(p) => match p {
                Primitive::Cuboid(c) => c.local_support_point(dir),
                Primitive::Cylinder(c) => c.local_support_point(dir),
                Primitive::Capsule(c) => c.local_support_point(dir),
                Primitive::Ball(b) => b.local_support_point(dir),
                Primitive::Cone(c) => c.local_support_point(dir),
            },
            Support::Hull(h) => h.support(dir),
            Support::Parry(s) => s.local_support_point(dir),
        }
    }
}

/// Whether a box (half extents `h`, at `pb`) and a support-mapped shape (at `po`) are more
/// than `margin` apart along one of the box's three face normals: six support points,
/// against GJK's iterations. Near contact a finger's face is usually such an axis. Returns
/// the separating normal (box frame), if any.
#[inline]
pub fn box_axes_separate(
    pb: &Pose,
    h: &Vector3<Real>,
    po: &Pose,
    other: &(impl SupportMap + ?Sized),
    margin: Real,
) -> Option<Vector3<Real>> {
    let rel = pb.inv_mul(po);
    (0..3).find_map(|i| {
        let n = Vector3::ith(i, 1.0);
        let hi = other.support_point(&rel, &n)[i];
        let lo = other.support_point(&rel, &-n)[i];
        if lo > h[i] + margin {
            Some(n)
        } else if hi < -h[i] - margin {
            Some(-n)
        } else {
            None
        }
    })
}

/// Whether two support-mapped shapes at `pa` and `pb` intersect, and when they do not, a
/// separating direction (in `a`'s frame): [`crate::gjk::overlap`] where it decides, else
/// parry's GJK.
#[inline]
pub fn intersects(
    pa: &Pose,
    a: &(impl SupportMap + ?Sized),
    pb: &Pose,
    b: &(impl SupportMap + ?Sized),
) -> (bool, Unit<Vector3<Real>>) {
    let pos12 = pa.inv_mul(pb);
    // The boolean GJK where its answer is clear; parry's GJK near contact.
    crate::gjk::overlap(&pos12, a, b, &pos12.translation.vector).unwrap_or_else(|| {
        intersection_test_support_map_support_map_with_params(
            &pos12,
            a,
            b,
            &mut VoronoiSimplex::new(),
            None,
        )
    })
}

/// Whether two boxes (the second at `pos12` in the first's frame) are apart: parry's
/// box–box test (face normals of each, then edge pairs), returning the separating axis (in
/// the first box's frame) it found.
#[inline]
pub fn cuboids_apart(pos12: &Pose, c1: &Cuboid, c2: &Cuboid) -> Option<Vector3<Real>> {
    let (sep1, n1) = sat::cuboid_cuboid_find_local_separating_normal_oneway(c1, c2, pos12);
    if sep1 > 0.0 {
        return Some(n1);
    }
    let pos21 = pos12.inverse();
    let (sep2, n2) = sat::cuboid_cuboid_find_local_separating_normal_oneway(c2, c1, &pos21);
    if sep2 > 0.0 {
        return Some(pos12.rotation * n2);
    }
    let (sep3, n3) = sat::cuboid_cuboid_find_local_separating_edge_twoway(c1, c2, pos12);
    (sep3 > 0.0).then_some(n3)
}

/// How far apart `a` and `b` (placed at `pos12` in `a`'s frame) are along the direction
/// `d` of `a`'s frame: the least `d·y` over `b` minus the greatest `d·x` over `a`, in units
/// of |d| (for a unit `d`, a distance). Positive: they are at least that far apart.
#[inline]
pub fn gap_along(
    d: &Vector3<Real>,
    a: &(impl SupportMap + ?Sized),
    b: &(impl SupportMap + ?Sized),
    pos12: &Pose,
) -> Real {
    let hi_a = a.local_support_point(d).coords.dot(d);
    // b's lowest point along d, in b's frame (one rotation, not two): d·(R s + t) =
    // (Rᵀd)·s + d·t.
    let db = pos12.rotation.inverse_transform_vector(d);
    let lo_b = b.local_support_point(&-db).coords.dot(&db) + pos12.translation.vector.dot(d);
    lo_b - hi_a
}

/// The gap an axis must show before it counts (m): far above GJK's own tolerance, so that a
/// pair the axis calls apart is one every other test calls apart too, and a verdict never
/// depends on which queries came before.
const AXIS_SLACK: Real = 1e-9;

/// One separating axis per pair of shapes (in the first shape's frame, from it towards the
/// second), remembered between queries of one thread: consecutive queries of a planner are
/// at nearby configurations, so the axis that separated a pair last time usually still
/// does, and two support points replace the narrow phase. An axis is only a proof: a pair
/// whose axis fails goes through the full test, which finds a new one. Slots are indexed by
/// the two shapes' global numbers (a square table of every shape in the world).
#[derive(Debug, Clone, Default)]
pub struct AxisCache {
    n: usize,
    axes: Vec<Cell<[f32; 3]>>,
}

impl AxisCache {
    /// A cache for `n` shapes, every slot empty.
    pub fn new(n: usize) -> AxisCache {
        AxisCache {
            n,
            axes: vec![Cell::new([0.0; 3]); n * n],
        }
    }

    /// The slot of the pair (shape `i`, shape `j`).
    #[inline]
    pub fn slot(&self, i: usize, j: usize) -> Option<&Cell<[f32; 3]>> {
        (i < self.n && j < self.n).then(|| &self.axes[i * self.n + j])
    }

    /// Whether the axis in `slot` shows `a` and `b` (at `pos12`) more than `margin` apart.
    #[inline]
    pub fn apart(
        slot: &Cell<[f32; 3]>,
        a: &(impl SupportMap + ?Sized),
        b: &(impl SupportMap + ?Sized),
        pos12: &Pose,
        margin: Real,
    ) -> bool {
        let [x, y, z] = slot.get();
        if x == 0.0 && y == 0.0 && z == 0.0 {
            return false;
        }
        // Support points do not change when the direction is scaled, so the gap along the
        // stored (nearly unit) axis is its length times the gap along the unit axis:
        // compared in squares, without a square root and a division.
        let d = Vector3::new(x as Real, y as Real, z as Real);
        let gap = gap_along(&d, a, b, pos12);
        let want = margin + AXIS_SLACK;
        gap > 0.0 && gap * gap > want * want * d.norm_squared()
    }

    /// Keeps `d` (or `-d`, in `a`'s frame) in `slot` if it shows the pair more than
    /// `margin` apart; otherwise leaves the slot as it is.
    #[inline]
    pub fn remember(
        slot: &Cell<[f32; 3]>,
        d: &Vector3<Real>,
        a: &(impl SupportMap + ?Sized),
        b: &(impl SupportMap + ?Sized),
        pos12: &Pose,
        margin: Real,
    ) {
        let Some(d) = d.try_normalize(1e-12) else {
            return;
        };
        for d in [d, -d] {
            let f = [d.x as f32, d.y as f32, d.z as f32];
            // The stored (rounded) axis is the one that must separate.
            let r = Vector3::new(f[0] as Real, f[1] as Real, f[2] as Real).normalize();
            if gap_along(&r, a, b, pos12) > margin + AXIS_SLACK {
                slot.set(f);
                return;
            }
        }
    }
}

/// The distance between two support-mapped shapes at `pa` and `pb` (GJK; 0 when they
/// intersect).
#[inline]
pub fn distance(
    pa: &Pose,
    a: &(impl SupportMap + ?Sized),
    pb: &Pose,
    b: &(impl SupportMap + ?Sized),
) -> Real {
    distance_support_map_support_map(&pa.inv_mul(pb), a, b)
}

/// Every point of the enclosed shape lies within `radius` of the segment `a`–`b`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoundingCapsule {
    pub a: Point3<Real>,
    pub b: Point3<Real>,
    pub radius: Real,
}

impl BoundingCapsule {
    /// A capsule enclosing `points`, along their principal axis, with the smallest radius
    /// for that axis and the shortest segment for that radius; `None` for no points or a
    /// non-finite one.
    pub fn of_points(points: &[Point3<Real>]) -> Option<BoundingCapsule> {
        if points.is_empty()
            || points
                .iter()
                .any(|p| !p.coords.iter().all(|v| v.is_finite()))
        {
            return None;
        }
        let n = points.len() as Real;
        let c = points
            .iter()
            .fold(Point3::origin(), |s, p| s + p.coords / n);
        let cov = points.iter().fold(Matrix3::zeros(), |m, p| {
            let d = p - c;
            m + d * d.transpose()
        });
        let eig = SymmetricEigen::new(cov);
        let k = eig.eigenvalues.imax();
        let axis = eig.eigenvectors.column(k).normalize();
        if !axis.iter().all(|v| v.is_finite()) {
            return None;
        }
        let (t, d): (Vec<Real>, Vec<Real>) = points
            .iter()
            .map(|p| {
                let v = p - c;
                let t = v.dot(&axis);
                (t, (v - axis * t).norm())
            })
            .unzip();
        let radius = d.iter().copied().fold(0.0, Real::max);
        // A point at (t, d) is inside when it projects onto the segment, or lies within
        // `radius` of the nearer end: the ends may move in by sqrt(r² − d²) past it.
        let reach = |i: usize| (radius * radius - d[i] * d[i]).max(0.0).sqrt();
        let lo = (0..t.len())
            .map(|i| t[i] + reach(i))
            .fold(Real::MAX, Real::min);
        let hi = (0..t.len())
            .map(|i| t[i] - reach(i))
            .fold(Real::MIN, Real::max);
        // No segment left: a sphere at the middle (still within each point's reach).
        let (lo, hi) = if lo > hi {
            let m = 0.5 * (lo + hi);
            (m, m)
        } else {
            (lo, hi)
        };
        // A hair of slack for the rounding of the projections.
        let slack = 1e-9 * (1.0 + radius + lo.abs().max(hi.abs()));
        Some(BoundingCapsule {
            a: c + axis * lo,
            b: c + axis * hi,
            radius: radius + slack,
        })
    }

    /// The capsule around a collider's parry shape placed at `local` (the link frame):
    /// exact for spheres, capsules and cylinders (parry's axis is y), around the vertices
    /// for boxes, convex hulls and triangle meshes; `None` for any other shape.
    pub fn of_collider_shape(
        shape: &dyn parry3d_f64::shape::Shape,
        local: &Pose,
    ) -> Option<BoundingCapsule> {
        use parry3d_f64::shape::TypedShape;
        let seg = |h: Real, r: Real| BoundingCapsule {
            a: local * Point3::new(0.0, -h, 0.0),
            b: local * Point3::new(0.0, h, 0.0),
            radius: r,
        };
        let around = |pts: &[Point3<Real>]| {
            let placed: Vec<Point3<Real>> = pts.iter().map(|p| local * p).collect();
            BoundingCapsule::of_points(&placed)
        };
        match shape.as_typed_shape() {
            TypedShape::Ball(b) => Some(seg(0.0, b.radius)),
            TypedShape::Capsule(c) => Some(BoundingCapsule {
                a: local * c.segment.a,
                b: local * c.segment.b,
                radius: c.radius,
            }),
            TypedShape::Cylinder(c) => Some(seg(c.half_height, c.radius)),
            TypedShape::Cuboid(c) => {
                let h = c.half_extents;
                let corners: Vec<Point3<Real>> = (0..8)
                    .map(|i| {
                        let s = |bit: usize| if i >> bit & 1 == 1 { 1.0 } else { -1.0 };
                        Point3::new(s(0) * h.x, s(1) * h.y, s(2) * h.z)
                    })
                    .collect();
                around(&corners)
            }
            TypedShape::ConvexPolyhedron(p) => around(p.points()),
            TypedShape::TriMesh(m) => around(m.vertices()),
            _ => None,
        }
    }

    /// The same capsule in another frame (`t` maps this one's frame into the new one).
    pub fn moved(&self, t: &Pose) -> BoundingCapsule {
        BoundingCapsule {
            a: t * self.a,
            b: t * self.b,
            radius: self.radius,
        }
    }

    /// Whether this capsule at `pa` and `other` at `pb` are more than `margin` apart.
    #[inline]
    pub fn apart(&self, pa: &Pose, other: &BoundingCapsule, pb: &Pose, margin: Real) -> bool {
        let (a0, a1) = (pa * self.a, pa * self.b);
        let (b0, b1) = (pb * other.a, pb * other.b);
        let (la, lb) = closest_points_segment_segment_with_locations_nD((&a0, &a1), (&b0, &b1));
        let p = Segment::new(a0, a1).point_at(&la);
        let q = Segment::new(b0, b1).point_at(&lb);
        let reach = self.radius + other.radius + margin;
        nalgebra::distance_squared(&p, &q) > reach * reach
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use parry3d_f64::shape::SharedShape;
    use proptest::prelude::*;

    fn dist_to_segment(p: &Point3<Real>, c: &BoundingCapsule) -> Real {
        let ab = c.b - c.a;
        let t = if ab.norm_squared() > 0.0 {
            ((p - c.a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (p - (c.a + ab * t)).norm()
    }

    fn pose(v: &[Real; 6]) -> Pose {
        Pose::new(
            nalgebra::Vector3::new(v[0], v[1], v[2]),
            nalgebra::Vector3::new(v[3], v[4], v[5]),
        )
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(300))]

        /// Every point lies inside the capsule made for it.
        #[test]
        fn encloses_its_points(
            pts in prop::collection::vec(prop::array::uniform3(-2.0..2.0f64), 1..60),
            stretch in prop::array::uniform3(0.05..3.0f64),
        ) {
            let pts: Vec<Point3<Real>> = pts
                .iter()
                .map(|p| Point3::new(p[0] * stretch[0], p[1] * stretch[1], p[2] * stretch[2]))
                .collect();
            let c = BoundingCapsule::of_points(&pts).unwrap();
            for p in &pts {
                prop_assert!(dist_to_segment(p, &c) <= c.radius, "{p} outside {c:?}");
            }
        }

        /// When the capsules are apart, parry's exact distance between the shapes is larger
        /// than the margin: the prefilter never hides a collision.
        #[test]
        fn apart_capsules_mean_apart_shapes(
            kind_a in 0usize..5, kind_b in 0usize..5,
            pa in prop::array::uniform6(-0.6..0.6f64),
            pb in prop::array::uniform6(-0.6..0.6f64),
            size in prop::array::uniform3(0.02..0.4f64),
            margin in 0.0..0.05f64,
            hull in prop::collection::vec(prop::array::uniform3(-0.3..0.3f64), 8..30),
        ) {
            let shape = |k: usize| -> SharedShape {
                match k {
                    0 => SharedShape::cuboid(size[0], size[1], size[2]),
                    1 => SharedShape::cylinder(size[0], size[1]),
                    2 => SharedShape::capsule_y(size[0], size[1]),
                    3 => SharedShape::ball(size[2]),
                    _ => SharedShape::convex_hull(
                        &hull.iter().map(|p| Point3::new(p[0] * 2.0, p[1], p[2] * 0.5)).collect::<Vec<_>>(),
                    ).unwrap_or_else(|| SharedShape::ball(0.1)),
                }
            };
            let (sa, sb) = (shape(kind_a), shape(kind_b));
            let (la, lb) = (pose(&[0.1, 0.0, 0.0, 0.3, 0.0, 0.0]), Pose::identity());
            let ca = BoundingCapsule::of_collider_shape(sa.as_ref(), &la).unwrap();
            let cb = BoundingCapsule::of_collider_shape(sb.as_ref(), &lb).unwrap();
            let (pa, pb) = (pose(&pa), pose(&pb));
            if ca.apart(&pa, &cb, &pb, margin) {
                let d = parry3d_f64::query::distance(&(pa * la), sa.as_ref(), &(pb * lb), sb.as_ref()).unwrap();
                prop_assert!(d > margin, "capsules apart but shapes at {d} (margin {margin})");
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]

        /// The climb reaches the best vertex: the same support value as a scan of them all.
        #[test]
        fn the_climb_finds_what_a_scan_finds(
            pts in prop::collection::vec(prop::array::uniform3(-1.0..1.0f64), 30..200),
            dirs in prop::collection::vec(prop::array::uniform3(-1.0..1.0f64), 20),
            round in prop::bool::ANY,
        ) {
            // Points on a flattened sphere, so that most are hull vertices; rounded
            // coordinates make coplanar faces and ties, the hard case for a walk.
            let pts: Vec<Point3<Real>> = pts
                .iter()
                .filter_map(|p| {
                    let v = Vector3::new(p[0], p[1], p[2]);
                    (v.norm() > 0.1).then(|| v.normalize())
                })
                .map(|v| {
                    let q = |v: f64| if round { (v * 8.0).round() / 8.0 } else { v };
                    Point3::new(q(v.x), q(v.y) * 0.3, q(v.z))
                })
                .collect();
            let Some(hull) = ConvexPolyhedron::from_convex_hull(&pts) else { return Ok(()) };
            prop_assume!(hull.points().len() >= CLIMB_FROM);
            let Some(h) = HullSupport::new(&hull) else { return Ok(()) };
            for d in &dirs {
                let d = Vector3::new(d[0], d[1], d[2]);
                let best = hull.points().iter().map(|p| p.coords.dot(&d)).fold(Real::MIN, Real::max);
                let got = h.support(&d).coords.dot(&d);
                prop_assert!((best - got).abs() <= 1e-12, "climb {got}, scan {best}");
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(400))]

        /// A box's face normals separate only shapes that are apart by more than the margin.
        #[test]
        fn box_axes_never_hide_a_contact(
            kind in 0usize..4,
            pb in prop::array::uniform6(-0.3..0.3f64),
            po in prop::array::uniform6(-0.3..0.3f64),
            h in prop::array::uniform3(0.01..0.2f64),
            size in prop::array::uniform2(0.02..0.2f64),
            margin in 0.0..0.03f64,
        ) {
            let other = match kind {
                0 => SharedShape::cylinder(size[0], size[1]),
                1 => SharedShape::capsule_y(size[0], size[1]),
                2 => SharedShape::ball(size[1]),
                _ => SharedShape::convex_hull(&[
                    Point3::new(0.0, 0.0, 0.0), Point3::new(size[0], 0.0, 0.0),
                    Point3::new(0.0, size[1], 0.0), Point3::new(0.0, 0.0, size[0]),
                    Point3::new(size[1], size[1], size[0]),
                ]).unwrap(),
            };
            let boxed = SharedShape::cuboid(h[0], h[1], h[2]);
            let (pb, po) = (pose(&pb), pose(&po));
            let os = other.as_support_map().unwrap();
            if box_axes_separate(&pb, &nalgebra::Vector3::new(h[0], h[1], h[2]), &po, os, margin).is_some() {
                let d = parry3d_f64::query::distance(&pb, boxed.as_ref(), &po, other.as_ref()).unwrap();
                prop_assert!(d > margin, "separated by a face normal but at {d} (margin {margin})");
            }
        }
    }

    #[test]
    fn a_long_thin_hull_gets_a_tight_capsule() {
        // A 1 m rod of 4 cm square section: the capsule's radius is the section's
        // half-diagonal, not half the rod's length (what a sphere or a box would give).
        let pts: Vec<Point3<Real>> = (0..8)
            .map(|i| {
                let s = |b: usize| if i >> b & 1 == 1 { 1.0 } else { -1.0 };
                Point3::new(0.02 * s(0), 0.02 * s(1), 0.5 * s(2))
            })
            .collect();
        let c = BoundingCapsule::of_points(&pts).unwrap();
        assert!((c.radius - 0.02 * 2f64.sqrt()).abs() < 1e-6, "{c:?}");
        assert!(
            (c.a - c.b).norm() <= 1.0 + 1e-9,
            "no longer than the rod: {c:?}"
        );
        // A point on the axis beyond the rod's end moves that end out only as far as it
        // must: a tip 0.1 m past it, on the axis, is within the radius of the segment.
        let mut tipped = pts.clone();
        tipped.push(Point3::new(0.0, 0.0, 0.6));
        let t = BoundingCapsule::of_points(&tipped).unwrap();
        let far = t.a.z.max(t.b.z);
        assert!(far < 0.6 && far > 0.6 - t.radius - 1e-9, "{t:?}");
    }
}
