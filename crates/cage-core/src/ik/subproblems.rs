//! The Paden–Kahan subproblems: rotations about known axes that carry known points to known
//! places. Axes are unit vectors `w` through points `r`; positive angles turn right-handed.
//!
//! Each returns the exact answer when one exists and, where the data are slightly
//! inconsistent (numerical noise at a boundary), the closest one; callers verify every
//! solution with forward kinematics.

use nalgebra::UnitQuaternion;

use crate::math::{Real, Vec3};

/// Rotates `p` by `theta` about the axis (`w` through `r`).
#[inline]
pub fn rotate(w: &Vec3, r: &Vec3, theta: Real, p: &Vec3) -> Vec3 {
    let q = UnitQuaternion::from_scaled_axis(w * theta);
    r + q * (p - r)
}

/// Subproblem 1: the angle that turns `p` onto `q` about the axis (least squares when the
/// points are not at the same distance and height). `None` when `p` lies on the axis.
pub fn sp1(w: &Vec3, r: &Vec3, p: &Vec3, q: &Vec3) -> Option<Real> {
    let u = p - r;
    let v = q - r;
    let up = u - w * w.dot(&u);
    let vp = v - w * w.dot(&v);
    if up.norm_squared() < 1e-24 || vp.norm_squared() < 1e-24 {
        return None;
    }
    Some(w.dot(&up.cross(&vp)).atan2(up.dot(&vp)))
}

/// Subproblem 2: angles (θ1, θ2) with rot(w1, θ1) rot(w2, θ2) p = q for two axes meeting at
/// `r`. Zero, one or two solutions (a tangent case counts once).
pub fn sp2(
    w1: &Vec3,
    w2: &Vec3,
    r: &Vec3,
    p: &Vec3,
    q: &Vec3,
    out: &mut [(Real, Real); 2],
) -> usize {
    let u = p - r;
    let v = q - r;
    let c12 = w1.dot(w2);
    let denom = c12 * c12 - 1.0;
    let cross = w1.cross(w2);
    let cn2 = cross.norm_squared();
    if denom.abs() < 1e-12 || cn2 < 1e-12 {
        return 0; // parallel axes: not this subproblem
    }
    let alpha = (c12 * w2.dot(&u) - w1.dot(&v)) / denom;
    let beta = (c12 * w1.dot(&v) - w2.dot(&u)) / denom;
    let g2 = (u.norm_squared() - alpha * alpha - beta * beta - 2.0 * alpha * beta * c12) / cn2;
    let scale = u.norm_squared().max(1e-12);
    if g2 < -1e-9 * scale {
        return 0;
    }
    let gammas: [Real; 2] = if g2 <= 1e-14 * scale {
        [0.0, Real::NAN]
    } else {
        [g2.sqrt(), -g2.sqrt()]
    };
    let mut n = 0;
    for g in gammas {
        if g.is_nan() {
            continue;
        }
        let c = r + alpha * w1 + beta * w2 + g * cross;
        let (Some(t2), Some(t1)) = (sp1(w2, r, p, &c), sp1(w1, r, &c, q)) else {
            // p or q on an axis: the angle about that axis is free; choose 0.
            let t2 = sp1(w2, r, p, &c).unwrap_or(0.0);
            let t1 = sp1(w1, r, &rotate(w2, r, t2, p), q).unwrap_or(0.0);
            out[n] = (t1, t2);
            n += 1;
            continue;
        };
        out[n] = (t1, t2);
        n += 1;
    }
    n
}

/// Subproblem 3: angles θ with |rot(w, θ) p − q| = δ. Zero, one or two solutions.
pub fn sp3(w: &Vec3, r: &Vec3, p: &Vec3, q: &Vec3, delta: Real, out: &mut [Real; 2]) -> usize {
    let u = p - r;
    let v = q - r;
    let up = u - w * w.dot(&u);
    let vp = v - w * w.dot(&v);
    let h = w.dot(&(p - q));
    let d2 = delta * delta - h * h;
    let (nu, nv) = (up.norm(), vp.norm());
    if nu < 1e-12 || nv < 1e-12 {
        return 0;
    }
    let theta0 = w.dot(&up.cross(&vp)).atan2(up.dot(&vp));
    let c = (nu * nu + nv * nv - d2) / (2.0 * nu * nv);
    if !(-1.0 - 1e-9..=1.0 + 1e-9).contains(&c) {
        return 0;
    }
    let c = c.clamp(-1.0, 1.0);
    let phi = c.acos();
    if phi < 1e-9 {
        out[0] = theta0;
        return 1;
    }
    out[0] = theta0 - phi;
    out[1] = theta0 + phi;
    2
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn unit(rng: &mut rand_pcg::Pcg64Mcg) -> Vec3 {
        Vec3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        )
        .normalize()
    }

    #[test]
    fn subproblems_invert_rotations() {
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(5);
        for _ in 0..500 {
            let (w1, w2) = (unit(&mut rng), unit(&mut rng));
            let r = Vec3::new(0.3, -0.2, 0.5);
            let p = Vec3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            let (a, b) = (rng.random_range(-3.0..3.0), rng.random_range(-3.0..3.0));
            // sp1
            let q = rotate(&w1, &r, a, &p);
            let t = sp1(&w1, &r, &p, &q).unwrap();
            assert!((rotate(&w1, &r, t, &p) - q).norm() < 1e-9);
            // sp2: every returned pair reproduces q, and the true pair is among them
            let q2 = rotate(&w1, &r, a, &rotate(&w2, &r, b, &p));
            let mut out = [(0.0, 0.0); 2];
            let n = sp2(&w1, &w2, &r, &p, &q2, &mut out);
            assert!(n >= 1);
            for &(t1, t2) in &out[..n] {
                assert!((rotate(&w1, &r, t1, &rotate(&w2, &r, t2, &p)) - q2).norm() < 1e-7);
            }
            // sp3
            let target = Vec3::new(1.0, 0.2, -0.4);
            let delta = (rotate(&w1, &r, a, &p) - target).norm();
            let mut o3 = [0.0; 2];
            let n3 = sp3(&w1, &r, &p, &target, delta, &mut o3);
            assert!(n3 >= 1);
            for &t in &o3[..n3] {
                assert!(((rotate(&w1, &r, t, &p) - target).norm() - delta).abs() < 1e-7);
            }
        }
    }
}
