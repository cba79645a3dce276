//! FK against closed forms, the Jacobian against finite differences (proptest).

mod common;

use std::f64::consts::PI;

use cage::math::pose_from_xyz_rpy;
use cage::model::{LoadOptions, RobotModel, RobotOptions};
use cage::scene::{Scene, SceneOptions};
use common::{SCENES, scene_path};
use proptest::prelude::*;

const PLANAR: &str = r#"<robot name="planar">
  <link name="base"/><link name="a"/><link name="b"/><link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/><limit lower="-3.2" upper="3.2" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="a"/><child link="b"/><origin xyz="0.5 0 0"/><axis xyz="0 0 1"/><limit lower="-3.2" upper="3.2" effort="1" velocity="1"/></joint>
  <joint name="jt" type="fixed"><parent link="b"/><child link="tip"/><origin xyz="0.3 0 0"/></joint>
  <link name="slider"/>
  <joint name="j3" type="prismatic"><parent link="tip"/><child link="slider"/><axis xyz="1 0 0"/><limit lower="0" upper="1" effort="1" velocity="1"/></joint>
</robot>"#;

fn planar() -> RobotModel {
    RobotModel::from_urdf_str(
        PLANAR,
        &RobotOptions {
            base_link: "base".into(),
            tip_link: "slider".into(),
            hand_links: None,
            load: LoadOptions::default(),
        },
    )
    .unwrap()
}

proptest! {
    #[test]
    fn planar_arm_matches_closed_form(a in -3.0f64..3.0, b in -3.0f64..3.0, d in 0.0f64..1.0) {
        let m = planar();
        let mut data = m.data();
        let base = pose_from_xyz_rpy([0.1, -0.2, 0.3], [0.0, 0.0, 0.4]);
        let tip = m.forward_kinematics(&[a, b, d], &base, &mut data);
        let r = 0.3 + d;
        let local = nalgebra::Vector3::new(0.5 * a.cos() + r * (a + b).cos(), 0.5 * a.sin() + r * (a + b).sin(), 0.0);
        let expect = base * nalgebra::Point3::from(local);
        prop_assert!((tip.translation.vector - expect.coords).norm() < 1e-12);
        let yaw = (tip.rotation * nalgebra::Vector3::x()).y.atan2((tip.rotation * nalgebra::Vector3::x()).x);
        let want = (0.4 + a + b + PI).rem_euclid(2.0 * PI) - PI;
        prop_assert!((yaw - want).abs() < 1e-9 || ((yaw - want).abs() - 2.0 * PI).abs() < 1e-9);
    }
}

/// Geometric Jacobian against central differences of FK, on every asset robot.
#[test]
fn jacobian_matches_finite_differences() {
    use rand::SeedableRng;
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(3);
    for name in SCENES {
        let s = Scene::load(scene_path(name), &SceneOptions::default()).unwrap();
        let m = &s.robot;
        let mut data = m.data();
        for _ in 0..50 {
            let q = common::random_q(m, &mut rng);
            m.forward_kinematics(&q, &s.base_pose, &mut data);
            m.tip_jacobian(&mut data);
            let j = data.jacobian.clone();
            let h = 1e-6;
            for c in 0..m.dof() {
                let (mut qp, mut qm) = (q.clone(), q.clone());
                qp[c] += h;
                qm[c] -= h;
                let mut d2 = m.data();
                let tp = m.forward_kinematics(&qp, &s.base_pose, &mut d2);
                let tm = m.forward_kinematics(&qm, &s.base_pose, &mut d2);
                let v = (tp.translation.vector - tm.translation.vector) / (2.0 * h);
                let w = (tp.rotation * tm.rotation.inverse()).scaled_axis() / (2.0 * h);
                for k in 0..3 {
                    assert!(
                        (j[(k, c)] - v[k]).abs() < 1e-6,
                        "{name} col {c} lin {k}: {} vs {}",
                        j[(k, c)],
                        v[k]
                    );
                    assert!(
                        (j[(k + 3, c)] - w[k]).abs() < 1e-6,
                        "{name} col {c} ang {k}: {} vs {}",
                        j[(k + 3, c)],
                        w[k]
                    );
                }
            }
        }
    }
}

/// FK writes into the caller's data and gives the same answer from a fresh or reused buffer,
/// and from several threads at once.
#[test]
fn fk_is_reentrant_and_thread_safe() {
    let s = Scene::load(scene_path("wam-easy"), &SceneOptions::default()).unwrap();
    let m = s.robot.clone();
    let qs: Vec<Vec<f64>> = (0..64)
        .map(|i| (0..7).map(|k| ((i * 7 + k) as f64 * 0.37).sin()).collect())
        .collect();
    let mut d = m.data();
    let serial: Vec<_> = qs
        .iter()
        .map(|q| m.forward_kinematics(q, &s.base_pose, &mut d))
        .collect();
    let parallel: Vec<_> = std::thread::scope(|sc| {
        let hs: Vec<_> = qs
            .chunks(16)
            .map(|chunk| {
                let m = m.clone();
                let base = s.base_pose;
                sc.spawn(move || {
                    let mut d = m.data();
                    chunk
                        .iter()
                        .map(|q| m.forward_kinematics(q, &base, &mut d))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        hs.into_iter().flat_map(|h| h.join().unwrap()).collect()
    });
    assert_eq!(serial, parallel);
}
