//! Scalar and pose types, and the conversions between conventions.
//!
//! Entry points: [`Pose`], [`pose_from_xyz_rpy`], [`pose_from_xyz_quat_wxyz`],
//! [`pose_to_matrix`], [`pose_from_matrix`], [`pose_distance`], [`joint_distance`].
//!
//! cage uses nalgebra's `Isometry3<f64>` everywhere; parry 0.25 uses the same types, so no
//! conversion is needed at the collision boundary. Quaternions cross the API boundary in
//! **w, x, y, z** order (as mplib, Drake and viser); ROS and pybullet use x, y, z, w.

use nalgebra::{
    Isometry3, Matrix3, Matrix4, Quaternion, Rotation3, Translation3, UnitQuaternion, Vector3,
};

use crate::error::{Error, Result};

/// The scalar type.
pub type Real = f64;
/// A rigid transform (rotation + translation).
pub type Pose = Isometry3<Real>;
/// A 3-vector.
pub type Vec3 = Vector3<Real>;

/// URDF convention: `rpy` is roll about x, then pitch about y, then yaw about z, in fixed
/// axes, i.e. R = Rz(yaw) Ry(pitch) Rx(roll).
pub fn pose_from_xyz_rpy(xyz: [Real; 3], rpy: [Real; 3]) -> Pose {
    Pose::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    )
}

/// A pose cage wrote itself (a grasp file): as [`pose_from_xyz_quat_wxyz`], except that a
/// quaternion of unit norm to rounding is kept bit for bit, so that a pose written and read
/// back is the same pose (normalizing again can move it by an ulp).
pub fn pose_from_stored_xyz_quat_wxyz(xyz: [Real; 3], wxyz: [Real; 4]) -> Result<Pose> {
    let q = Quaternion::new(wxyz[0], wxyz[1], wxyz[2], wxyz[3]);
    if (q.norm() - 1.0).abs() <= 4.0 * Real::EPSILON {
        return Ok(Pose::from_parts(
            Translation3::new(xyz[0], xyz[1], xyz[2]),
            UnitQuaternion::new_unchecked(q),
        ));
    }
    pose_from_xyz_quat_wxyz(xyz, wxyz)
}

/// A pose from a translation and a quaternion in **w, x, y, z** order (normalized here).
pub fn pose_from_xyz_quat_wxyz(xyz: [Real; 3], wxyz: [Real; 4]) -> Result<Pose> {
    let q = Quaternion::new(wxyz[0], wxyz[1], wxyz[2], wxyz[3]);
    let n = q.norm();
    if !(n.is_finite() && n > 1e-9) {
        return Err(Error::Invalid {
            what: "quaternion (w, x, y, z)".into(),
            message: format!("{wxyz:?} has norm {n}; it cannot be normalized"),
        });
    }
    Ok(Pose::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuaternion::from_quaternion(q),
    ))
}

/// The quaternion of a pose in **w, x, y, z** order, with w ≥ 0.
pub fn quat_wxyz(pose: &Pose) -> [Real; 4] {
    let q = pose.rotation.quaternion();
    let s = if q.w < 0.0 { -1.0 } else { 1.0 };
    [s * q.w, s * q.i, s * q.j, s * q.k]
}

/// The homogeneous 4×4 matrix of a pose, row-major.
pub fn pose_to_matrix(pose: &Pose) -> [[Real; 4]; 4] {
    let m: Matrix4<Real> = pose.to_homogeneous();
    let mut out = [[0.0; 4]; 4];
    for (r, row) in out.iter_mut().enumerate() {
        for (c, v) in row.iter_mut().enumerate() {
            *v = m[(r, c)];
        }
    }
    out
}

/// A pose from a row-major homogeneous 4×4 matrix. The rotation block must be orthonormal
/// with determinant +1 (within 1e-6) and the last row must be (0, 0, 0, 1).
pub fn pose_from_matrix(m: &[[Real; 4]; 4]) -> Result<Pose> {
    let flat: Vec<Real> = m.iter().flatten().copied().collect();
    crate::error::check_finite("<argument>", "4x4 pose", &flat)?;
    let r = Matrix3::new(
        m[0][0], m[0][1], m[0][2], m[1][0], m[1][1], m[1][2], m[2][0], m[2][1], m[2][2],
    );
    let err = (r.transpose() * r - Matrix3::identity()).abs().max();
    let det = r.determinant();
    let last = [m[3][0], m[3][1], m[3][2], m[3][3]];
    if err > 1e-6 || (det - 1.0).abs() > 1e-6 || last != [0.0, 0.0, 0.0, 1.0] {
        return Err(Error::Invalid {
            what: "4x4 pose".into(),
            message: format!(
                "not a rigid transform (orthonormality error {err:.2e}, det {det:.6}, last row {last:?})"
            ),
        });
    }
    let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
    Ok(Pose::from_parts(
        Translation3::new(m[0][3], m[1][3], m[2][3]),
        rot,
    ))
}

/// Euclidean distance between two joint vectors (arm or object configurations).
pub fn joint_distance(a: &[Real], b: &[Real]) -> Real {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<Real>()
        .sqrt()
}

/// The reference implementation's hand-pose metric, squared-compared:
/// ‖Δt‖² + w·min(‖q1 − q2‖², ‖q1 + q2‖²) on unit quaternions (the double cover handled).
pub fn pose_distance_sq(a: &Pose, b: &Pose, rotation_weight: Real) -> Real {
    let dt = (a.translation.vector - b.translation.vector).norm_squared();
    let qa = a.rotation.coords;
    let qb = b.rotation.coords;
    let dq = (qa - qb).norm_squared().min((qa + qb).norm_squared());
    dt + rotation_weight * dq
}

/// Translation and rotation-angle distance between two poses (metres, radians).
pub fn pose_distance(a: &Pose, b: &Pose) -> (Real, Real) {
    let d = a.inverse() * b;
    (d.translation.vector.norm(), d.rotation.angle())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rpy_matches_urdf_convention() {
        // Yaw of 90° maps x to y.
        let p = pose_from_xyz_rpy([0.0; 3], [0.0, 0.0, std::f64::consts::FRAC_PI_2]);
        let v = p * nalgebra::Point3::new(1.0, 0.0, 0.0);
        assert!((v - nalgebra::Point3::new(0.0, 1.0, 0.0)).norm() < 1e-12);
        // Roll then pitch (fixed axes): R = Ry(p) Rx(r).
        let (r, pch) = (0.3, -0.7);
        let p = pose_from_xyz_rpy([0.0; 3], [r, pch, 0.0]);
        let expect = Rotation3::from_axis_angle(&Vec3::y_axis(), pch)
            * Rotation3::from_axis_angle(&Vec3::x_axis(), r);
        assert!(
            (p.rotation.to_rotation_matrix().matrix() - expect.matrix())
                .abs()
                .max()
                < 1e-12
        );
    }

    #[test]
    fn matrix_round_trip_and_rejects_non_rigid() {
        let p = pose_from_xyz_rpy([0.1, -0.2, 0.3], [0.4, 0.5, -0.6]);
        let m = pose_to_matrix(&p);
        let back = pose_from_matrix(&m).unwrap();
        let (dt, da) = pose_distance(&p, &back);
        assert!(dt < 1e-12 && da < 1e-9);
        let mut bad = m;
        bad[0][0] *= 2.0;
        assert!(pose_from_matrix(&bad).is_err());
        let mut nan = m;
        nan[1][3] = f64::NAN;
        assert!(pose_from_matrix(&nan).is_err());
    }

    #[test]
    fn quaternion_double_cover_is_one_point() {
        let p = pose_from_xyz_quat_wxyz([0.0; 3], [0.5, 0.5, 0.5, 0.5]).unwrap();
        let q = pose_from_xyz_quat_wxyz([0.0; 3], [-0.5, -0.5, -0.5, -0.5]).unwrap();
        assert!(pose_distance_sq(&p, &q, 0.4) < 1e-24);
        assert!(pose_from_xyz_quat_wxyz([0.0; 3], [0.0; 4]).is_err());
    }
}

/// Serde for a [`Pose`] as `[x, y, z, qw, qx, qy, qz]` (the plan files' convention):
/// `#[serde(with = "crate::math::pose_serde")]`.
pub mod pose_serde {
    use super::{Pose, Real, pose_from_xyz_quat_wxyz, quat_wxyz};
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    /// Seven numbers.
    pub fn to_array(p: &Pose) -> [Real; 7] {
        let t = p.translation.vector;
        let q = quat_wxyz(p);
        [t.x, t.y, t.z, q[0], q[1], q[2], q[3]]
    }

    pub fn serialize<S: Serializer>(p: &Pose, s: S) -> Result<S::Ok, S::Error> {
        to_array(p).serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Pose, D::Error> {
        let a = <[Real; 7]>::deserialize(d)?;
        pose_from_xyz_quat_wxyz([a[0], a[1], a[2]], [a[3], a[4], a[5], a[6]])
            .map_err(serde::de::Error::custom)
    }
}

/// An object configuration as messages print it: `[0.785, 0.100]` (three decimals).
pub(crate) fn fmt_rho(rho: &[Real]) -> String {
    let v: Vec<String> = rho.iter().map(|x| format!("{x:.3}")).collect();
    format!("[{}]", v.join(", "))
}
