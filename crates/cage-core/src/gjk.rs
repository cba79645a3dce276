//! A boolean GJK for the narrow phase: whether two convex shapes overlap, answered only
//! where the answer is clear by a margin. Entry point: [`overlap`].
//!
//! The pair loop needs a yes or a no, not a distance. parry's intersection test runs its
//! distance GJK (a Voronoi-region projection of the simplex at every step) until the
//! simplex encloses the origin; that is most of a hull–hull test's cost when the shapes do
//! overlap, which is what a self contact is. Here each step is a few sign tests on the
//! simplex of Minkowski-difference points (the simplex is reduced to the feature nearest
//! the origin by those signs alone), and the search ends:
//! - *apart*, as soon as a support point `p` in the search direction `d` has `p·d` below
//!   `−TOL·|d|`: all of A − B lies on the far side of a plane at least `TOL` from the origin;
//! - *overlapping*, when a tetrahedron of Minkowski-difference points holds the origin at
//!   least `TOL` inside each of its faces: the origin is in A − B, at a depth of at least
//!   `TOL`;
//! - *undecided* otherwise (within `TOL` of contact, a flat simplex, or no progress within
//!   the step limit): the caller asks parry, so that every verdict near contact is parry's,
//!   as before.
//!
//! `TOL` (1 µm) is far above both solvers' rounding, so where this test decides, parry's
//! distance GJK (whose tolerance is relative, about 1.5·10⁻⁷ of the shapes' size) decides
//! the same way.

use nalgebra::{Unit, Vector3};
use parry3d_f64::shape::SupportMap;

use crate::math::{Pose, Real};

/// How clear a verdict must be (m).
const TOL: Real = 1e-6;
/// Steps before the test gives up (a hull pair decides in a handful).
const MAX_STEPS: usize = 48;

/// One point of the Minkowski difference A − B (B placed at `pos12` in A's frame) that is
/// farthest along `d`.
#[inline]
fn support(
    pos12: &Pose,
    a: &(impl SupportMap + ?Sized),
    b: &(impl SupportMap + ?Sized),
    d: &Vector3<Real>,
) -> Vector3<Real> {
    a.local_support_point(d).coords - b.support_point(pos12, &-d).coords
}

/// Whether `a` and `b` (placed at `pos12` in `a`'s frame) overlap: `Some(true)`, at a depth
/// of at least `TOL`; `Some(false)` with a separating direction (in `a`'s frame: `b` lies
/// beyond `a` along it), at least `TOL` apart; `None` when the answer is not that clear.
/// `init` is the first search direction (any nonzero vector; the line between the shapes'
/// centres is a good one).
pub fn overlap(
    pos12: &Pose,
    a: &(impl SupportMap + ?Sized),
    b: &(impl SupportMap + ?Sized),
    init: &Vector3<Real>,
) -> Option<(bool, Unit<Vector3<Real>>)> {
    let mut d = if init.norm_squared() > 1e-24 {
        *init
    } else {
        Vector3::x()
    };
    // The simplex, newest point last.
    let mut s = [Vector3::zeros(); 4];
    s[0] = support(pos12, a, b, &d);
    let mut n = 1;
    d = -s[0];
    for _ in 0..MAX_STEPS {
        let len = d.norm();
        if len < 1e-12 {
            return None;
        }
        let p = support(pos12, a, b, &d);
        let reach = p.dot(&d);
        if reach < -TOL * len {
            // All of A − B has x·d ≤ p·d < 0: every point of B lies beyond every point
            // of A along d.
            return Some((false, Unit::new_unchecked(d / len)));
        }
        // No progress beyond the simplex along d: the origin is within reach of its
        // boundary, too close to call.
        let best = s[..n].iter().map(|v| v.dot(&d)).fold(Real::MIN, Real::max);
        if reach - best <= TOL * len * 1e-3 {
            return None;
        }
        s[n] = p;
        n += 1;
        match reduce(&mut s, &mut n, &mut d) {
            Step::Go => {}
            Step::Enclosed => return Some((true, Unit::new_unchecked(Vector3::x()))),
            Step::Unclear => return None,
        }
    }
    None
}

enum Step {
    /// Go on, along the new `d`.
    Go,
    /// The tetrahedron holds the origin, at least `TOL` inside every face.
    Enclosed,
    /// Degenerate, or the origin within `TOL` of a face.
    Unclear,
}

/// Reduces the simplex `s[..n]` (newest last) to its feature nearest the origin and sets
/// `d` towards the origin from it.
#[inline]
fn reduce(s: &mut [Vector3<Real>; 4], n: &mut usize, d: &mut Vector3<Real>) -> Step {
    match *n {
        2 => line(s, n, d),
        3 => triangle(s, n, d),
        _ => tetrahedron(s, n, d),
    }
}

/// Segment [b, a] (a newest).
#[inline]
fn line(s: &mut [Vector3<Real>; 4], n: &mut usize, d: &mut Vector3<Real>) -> Step {
    let (b, a) = (s[0], s[1]);
    let (ab, ao) = (b - a, -a);
    if ab.dot(&ao) > 0.0 {
        *d = ab.cross(&ao).cross(&ab);
        if d.norm_squared() <= 1e-24 * ab.norm_squared().max(1e-24) {
            // The origin on the segment's line.
            return Step::Unclear;
        }
    } else {
        s[0] = a;
        *n = 1;
        *d = ao;
    }
    Step::Go
}

/// Triangle [c, b, a] (a newest).
#[inline]
fn triangle(s: &mut [Vector3<Real>; 4], n: &mut usize, d: &mut Vector3<Real>) -> Step {
    let (c, b, a) = (s[0], s[1], s[2]);
    let (ab, ac, ao) = (b - a, c - a, -a);
    let abc = ab.cross(&ac);
    if abc.norm_squared() <= 1e-24 * (ab.norm_squared() * ac.norm_squared()).max(1e-30) {
        return Step::Unclear;
    }
    if abc.cross(&ac).dot(&ao) > 0.0 {
        if ac.dot(&ao) > 0.0 {
            // Edge ac.
            s[0] = c;
            s[1] = a;
            *n = 2;
            *d = ac.cross(&ao).cross(&ac);
            return Step::Go;
        }
        return edge_ab(s, n, d, a, b);
    }
    if ab.cross(&abc).dot(&ao) > 0.0 {
        return edge_ab(s, n, d, a, b);
    }
    // Inside the triangle's prism: the face, on the origin's side.
    *d = if abc.dot(&ao) > 0.0 { abc } else { -abc };
    Step::Go
}

#[inline]
fn edge_ab(
    s: &mut [Vector3<Real>; 4],
    n: &mut usize,
    d: &mut Vector3<Real>,
    a: Vector3<Real>,
    b: Vector3<Real>,
) -> Step {
    s[0] = b;
    s[1] = a;
    *n = 2;
    line(s, n, d)
}

/// The signed distance of the origin beyond the face through `p`, `u`, `v` (positive:
/// on the side away from `opposite`); `None` when the face is degenerate.
#[inline]
fn beyond_face(
    p: Vector3<Real>,
    u: Vector3<Real>,
    v: Vector3<Real>,
    opposite: Vector3<Real>,
) -> Option<Real> {
    let mut nrm = (u - p).cross(&(v - p));
    let scale = nrm.norm();
    if scale <= 1e-15 {
        return None;
    }
    if nrm.dot(&(opposite - p)) > 0.0 {
        nrm = -nrm;
    }
    Some(nrm.dot(&-p) / scale)
}

/// Tetrahedron [d, c, b, a] (a newest): the origin inside, or the face it lies beyond.
#[inline]
fn tetrahedron(s: &mut [Vector3<Real>; 4], n: &mut usize, d: &mut Vector3<Real>) -> Step {
    let (pd, pc, pb, pa) = (s[0], s[1], s[2], s[3]);
    // Each face holding the newest point, with its normal turned away from the opposite
    // vertex; the face opposite `a` was the last triangle, with the origin on a's side.
    let faces = [(pb, pc, pd), (pc, pd, pb), (pd, pb, pc)];
    let mut inside = true;
    for (u, v, opposite) in faces {
        let Some(out) = beyond_face(pa, u, v, opposite) else {
            return Step::Unclear;
        };
        if out > 0.0 {
            // Beyond this face: go on from the triangle [u, v, a].
            s[0] = u;
            s[1] = v;
            s[2] = pa;
            *n = 3;
            return triangle(s, n, d);
        }
        if out > -TOL {
            inside = false;
        }
    }
    // The last face, opposite a: outside it, or on it only by rounding (the last direction
    // pointed past it), is unclear.
    match beyond_face(pb, pc, pd, pa) {
        Some(out) if out <= -TOL && inside => Step::Enclosed,
        _ => Step::Unclear,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point3;
    use parry3d_f64::query::details::intersection_test_support_map_support_map_with_params;
    use parry3d_f64::query::gjk::VoronoiSimplex;
    use parry3d_f64::shape::{Ball, Capsule, ConvexPolyhedron, Cuboid, Cylinder};
    use proptest::prelude::*;

    fn pose(v: &[Real; 6]) -> Pose {
        Pose::new(
            Vector3::new(v[0], v[1], v[2]),
            Vector3::new(v[3], v[4], v[5]),
        )
    }

    fn hull(pts: &[[Real; 3]]) -> Option<ConvexPolyhedron> {
        let pts: Vec<Point3<Real>> = pts.iter().map(|p| Point3::new(p[0], p[1], p[2])).collect();
        ConvexPolyhedron::from_convex_hull(&pts)
    }

    fn parry_says(pos12: &Pose, a: &dyn SupportMap, b: &dyn SupportMap) -> bool {
        intersection_test_support_map_support_map_with_params(
            pos12,
            a,
            b,
            &mut VoronoiSimplex::new(),
            None,
        )
        .0
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(3000))]

        /// Wherever the boolean test decides, parry's GJK agrees, and a separating direction
        /// it gives really separates the shapes (by at least TOL); it decides most pairs.
        #[test]
        fn agrees_with_parry_where_it_decides(
            ka in 0usize..5, kb in 0usize..5,
            p in prop::array::uniform6(-0.5..0.5f64),
            size in prop::array::uniform3(0.02..0.3f64),
            ha in prop::collection::vec(prop::array::uniform3(-0.25..0.25f64), 6..40),
            hb in prop::collection::vec(prop::array::uniform3(-0.25..0.25f64), 6..40),
            init in prop::array::uniform3(-1.0..1.0f64),
        ) {
            let shape = |k: usize, h: &[[Real; 3]]| -> Option<Box<dyn SupportMap>> {
                Some(match k {
                    0 => Box::new(Cuboid::new(Vector3::new(size[0], size[1], size[2]))),
                    1 => Box::new(Cylinder::new(size[0], size[1])),
                    2 => Box::new(Capsule::new_z(size[2], size[1])),
                    3 => Box::new(Ball::new(size[0])),
                    _ => Box::new(hull(h)?),
                })
            };
            let (Some(a), Some(b)) = (shape(ka, &ha), shape(kb, &hb)) else {
                return Ok(());
            };
            let pos12 = pose(&p);
            let theirs = parry_says(&pos12, a.as_ref(), b.as_ref());
            let init = Vector3::new(init[0], init[1], init[2]);
            if let Some((ours, dir)) = overlap(&pos12, a.as_ref(), b.as_ref(), &init) {
                prop_assert_eq!(ours, theirs);
                if !ours {
                    let hi_a = a.local_support_point(&dir).coords.dot(&dir);
                    let lo_b = b.support_point(&pos12, &-dir.into_inner()).coords.dot(&dir);
                    prop_assert!(lo_b - hi_a >= TOL * 0.999, "gap {}", lo_b - hi_a);
                }
            }
        }
    }

    /// Over random hull pairs, overlapping and apart alike, almost every test decides.
    #[test]
    fn decides_almost_every_pair() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(3);
        let cloud = |rng: &mut rand_pcg::Pcg64Mcg| {
            let n = rng.random_range(8..60);
            let pts: Vec<[Real; 3]> = (0..n)
                .map(|_| std::array::from_fn(|_| rng.random_range(-0.2..0.2)))
                .collect();
            hull(&pts).unwrap()
        };
        let (mut decided, mut hits, mut total) = (0, 0, 0);
        for _ in 0..2000 {
            let (a, b) = (cloud(&mut rng), cloud(&mut rng));
            let v: [Real; 6] = std::array::from_fn(|i| {
                rng.random_range(if i < 3 { -0.4..0.4 } else { -3.0..3.0 })
            });
            let pos12 = pose(&v);
            let theirs = parry_says(&pos12, &a, &b);
            total += 1;
            hits += usize::from(theirs);
            if let Some((ours, _)) = overlap(&pos12, &a, &b, &pos12.translation.vector) {
                assert_eq!(ours, theirs, "{v:?}");
                decided += 1;
            }
        }
        assert!(hits > 400 && hits < 1600, "{hits} of {total} overlap");
        assert!(decided * 100 >= total * 98, "{decided} of {total} decided");
    }

    /// Deep overlaps and clear gaps are decided here, not passed on to parry.
    #[test]
    fn decides_clear_cases() {
        let a = Cuboid::new(Vector3::new(0.1, 0.2, 0.3));
        let b = hull(&[
            [0.0, 0.0, 0.0],
            [0.2, 0.0, 0.0],
            [0.0, 0.2, 0.0],
            [0.0, 0.0, 0.2],
            [0.2, 0.2, 0.2],
        ])
        .unwrap();
        let x = Vector3::x();
        for (t, want) in [(0.0, true), (0.05, true), (0.5, false), (-0.6, false)] {
            let pos12 = Pose::translation(t, 0.01, 0.02);
            let got = overlap(&pos12, &a, &b, &x).map(|r| r.0);
            assert_eq!(got, Some(want), "offset {t}");
        }
        // Touching within TOL: undecided.
        let pos12 = Pose::translation(0.1 + 0.2e-6, -0.05, -0.05);
        assert_eq!(overlap(&pos12, &a, &b, &x).map(|r| r.0), None);
    }
}
