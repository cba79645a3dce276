//! Inverse kinematics: round trips on every asset robot, every branch of the Puma, closed
//! form against numeric, FK∘IK as a property, collision-aware solutions, bad input.

mod common;

use std::sync::Arc;

use cage::ik::{
    Ik, IkOptions, IkSolver, IkWorkspace, SeedTable, Solutions, SolverKind, SphericalWristIk,
    check_inputs, collision_free,
};
use cage::model::{LoadOptions, RobotModel, RobotOptions};
use cage::scene::{Scene, SceneOptions};
use cage::{Pose, Real};
use common::{SCENES, random_q, scene_path};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

fn scene(name: &str) -> Scene {
    Scene::load(scene_path(name), &SceneOptions::default()).unwrap()
}

fn solver(m: &Arc<RobotModel>, kind: SolverKind) -> Ik {
    Ik::new(
        m.clone(),
        &IkOptions {
            solver: kind,
            ..Default::default()
        },
    )
    .unwrap()
}

fn verify(m: &RobotModel, q: &[Real], target: &Pose) -> (Real, Real) {
    let mut d = m.data();
    let tip = m.forward_kinematics(q, &Pose::identity(), &mut d);
    cage::math::pose_distance(&tip, target)
}

/// Solves FK(q) for `n` random in-limit q from a fixed mid-range seed; returns the success
/// rate and the worst verified error of the solutions.
fn round_trip(m: &Arc<RobotModel>, ik: &Ik, n: usize, seed: u64) -> (f64, Real) {
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    let mut ws = IkWorkspace::new(m);
    let mut kd = m.data();
    let mid: Vec<Real> = m.tree.limits().iter().map(|(l, h)| (l + h) / 2.0).collect();
    let mut out = vec![0.0; m.dof()];
    let (mut ok, mut worst) = (0, 0.0f64);
    for _ in 0..n {
        let q = random_q(m, &mut rng);
        let t = m.forward_kinematics(&q, &Pose::identity(), &mut kd);
        let r = ik.solve_near(&t, &mid, &mut ws, &mut |_| true, &mut out);
        if r.solved {
            ok += 1;
            assert!(m.tree.within_limits(&out), "solution outside the limits");
            let (dt, da) = verify(m, &out, &t);
            worst = worst.max(dt).max(da);
        }
    }
    (ok as f64 / n as f64, worst)
}

#[test]
fn solver_choice_follows_the_kinematics() {
    let kinds: Vec<(&str, &str, Vec<String>)> = SCENES
        .iter()
        .map(|n| {
            let s = scene(n);
            (
                *n,
                s.ik().unwrap().kind(),
                s.ik()
                    .unwrap()
                    .free_joints()
                    .iter()
                    .map(|&i| s.robot.tree.active[i].name.clone())
                    .collect(),
            )
        })
        .collect();
    for (name, kind, free) in &kinds {
        match *name {
            "wam-easy" | "wam-harder" => assert_eq!(
                (*kind, free.as_slice()),
                ("analytic", &["wam_joint3".to_string()][..]),
                "{name}"
            ),
            "puma-cupboard" | "manus-door" => {
                assert_eq!((*kind, free.len()), ("analytic", 0), "{name}")
            }
            "panda-drawer" | "panda-lever-door" => {
                assert_eq!(*kind, "numeric", "{name}: no spherical wrist")
            }
            _ => unreachable!(),
        }
    }
}

#[test]
fn round_trips_on_every_asset_robot() {
    for name in SCENES {
        let s = scene(name);
        for kind in [SolverKind::Auto, SolverKind::Numeric] {
            let ik = solver(&s.robot, kind);
            let n = 10_000;
            let (rate, worst) = round_trip(&s.robot, &ik, n, 11);
            println!(
                "{name} {}: {:.2}% of {n}, worst error {worst:.1e}",
                ik.kind(),
                100.0 * rate
            );
            let bar = if ik.kind() == "analytic" {
                1.0
            } else if s.robot.dof() > 6 {
                0.997
            } else {
                0.999
            };
            assert!(
                rate >= bar,
                "{name} {}: success {rate} below {bar}",
                ik.kind()
            );
            assert!(worst < 2e-6, "{name}: error {worst}");
        }
    }
}

/// The numeric solver's restart table: the same for every load of a model, and an entry's own tip pose
/// finds that entry first among the nearest.
#[test]
fn the_seed_table_finds_an_entry_from_its_own_tip() {
    for name in ["puma-cupboard", "panda-drawer"] {
        let (a, b) = (scene(name), scene(name));
        let (ta, tb) = (SeedTable::new(&a.robot), SeedTable::new(&b.robot));
        assert_eq!(ta.len(), tb.len());
        let mut kd = a.robot.data();
        let mut near = [0u32; 4];
        for i in (0..ta.len()).step_by(997) {
            assert_eq!(
                ta.get(i),
                tb.get(i),
                "{name}: entry {i} differs between loads"
            );
            assert!(a.robot.tree.within_limits(ta.get(i)), "{name}: entry {i}");
            let tip = a
                .robot
                .forward_kinematics(ta.get(i), &Pose::identity(), &mut kd);
            let n = ta.nearest(&tip, &mut near);
            assert_eq!(n, 4, "{name}: entry {i}");
            assert_eq!(
                near[0] as usize, i,
                "{name}: entry {i} is not its own nearest"
            );
        }
    }
}

/// The Puma with its limits opened to ±π has 8 branches for a generic pose.
#[test]
fn puma_has_eight_branches_and_numeric_agrees() {
    let text = std::fs::read_to_string(
        scene_path("puma-cupboard")
            .parent()
            .unwrap()
            .join("../robots/puma560/puma560.urdf"),
    )
    .unwrap();
    let wide = regex_free_limits(&text);
    let opts = RobotOptions {
        base_link: "puma_base".into(),
        tip_link: "claw_grasp".into(),
        hand_links: None,
        load: LoadOptions::default(),
    };
    let m = Arc::new(RobotModel::from_urdf_str(&wide, &opts).unwrap());
    let analytic = solver(&m, SolverKind::Analytic);
    // A larger budget than the default, so that branches near the ±π limits are found too.
    let numeric = Ik::new(
        m.clone(),
        &IkOptions {
            solver: SolverKind::Numeric,
            all_attempts: 64,
            ..Default::default()
        },
    )
    .unwrap();
    let mut rng = Pcg64Mcg::seed_from_u64(2);
    let mut ws = IkWorkspace::new(&m);
    let mut kd = m.data();
    let (mut a, mut b) = (Solutions::new(6), Solutions::new(6));
    for trial in 0..40 {
        let q = random_q(&m, &mut rng);
        let t = m.forward_kinematics(&q, &Pose::identity(), &mut kd);
        analytic.solve_all(&t, &mut ws, &mut |_| true, &mut a);
        assert_eq!(a.len(), 8, "trial {trial}: {} branches", a.len());
        for s in a.iter() {
            let (dt, da) = verify(&m, s, &t);
            assert!(dt < 1e-9 && da < 1e-9);
        }
        assert!(
            a.iter()
                .any(|s| s.iter().zip(&q).all(|(x, y)| (x - y).abs() < 1e-6)),
            "the generating q is among them"
        );
        if trial < 10 {
            numeric.solve_all(&t, &mut ws, &mut |_| true, &mut b);
            // The same set: every numeric solution is a closed-form one (to 1e-3 rad: near
            // singular poses the joints are less well pinned than the pose), and vice versa.
            for s in b.iter() {
                assert!(
                    a.iter()
                        .any(|x| x.iter().zip(s).all(|(p, q)| (p - q).abs() < 1e-3)),
                    "numeric solution {s:?} not in the closed form's set"
                );
            }
            for s in a.iter() {
                assert!(
                    b.iter()
                        .any(|x| x.iter().zip(s).all(|(p, q)| (p - q).abs() < 1e-3)),
                    "trial {trial}: closed-form solution {s:?} not found numerically ({} found)",
                    b.len()
                );
            }
        }
    }
}

fn regex_free_limits(urdf: &str) -> String {
    // Replace every puma joint limit by [-π, π] (a plain text edit; no regex crate needed).
    urdf.lines()
        .map(|l| if l.contains("<limit") && !l.contains("claw") { r#"    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="100" velocity="2"/>"#.to_string() } else { l.to_string() })
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn wam_closed_form_matches_numeric_with_the_free_joint_held() {
    let s = scene("wam-easy");
    let m = &s.robot;
    let analytic = solver(m, SolverKind::Analytic);
    let numeric = solver(m, SolverKind::Numeric);
    let mut rng = Pcg64Mcg::seed_from_u64(4);
    let mut ws = IkWorkspace::new(m);
    let mut kd = m.data();
    let mut a = Solutions::new(7);
    for _ in 0..20 {
        let q = random_q(m, &mut rng);
        let t = m.forward_kinematics(&q, &Pose::identity(), &mut kd);
        analytic.solve_all(&t, &mut ws, &mut |_| true, &mut a);
        assert!(!a.is_empty());
        // Each numeric sample (free joint moved, the rest solved) lies on the closed form's
        // self-motion manifold: the closed form at that free value contains it.
        let mut out = vec![0.0; 7];
        let r = numeric.sample(&t, &q, &mut rng, &mut ws, &mut |_| true, &mut out);
        assert!(r.solved);
        let (dt, da) = verify(m, &out, &t);
        assert!(dt < 1e-6 && da < 1e-6);
        let mut near = vec![0.0; 7];
        assert!(
            analytic
                .solve_near(&t, &out, &mut ws, &mut |_| true, &mut near)
                .solved
        );
        let gap = near
            .iter()
            .zip(&out)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, Real::max);
        assert!(
            gap < 0.04 + 1e-6,
            "closed form near a numeric solution differs by {gap}"
        );
    }
}

/// The WAM's wrist bend test (before any sweep) never refuses a target some configuration
/// reaches, even with the middle wrist joint on the edge of its limits; and what it refuses,
/// neither a fine sweep of the free joint nor an independent solver with random restarts
/// reaches. It has to refuse a good share of such targets, or it would prove nothing.
#[test]
fn the_wrist_bend_test_refuses_only_what_no_configuration_reaches() {
    let s = scene("wam-easy");
    let m = &s.robot;
    let Ik::Analytic(closed) = solver(m, SolverKind::Analytic) else {
        panic!("the WAM has a closed form");
    };
    let mut rng = Pcg64Mcg::seed_from_u64(31);
    let mut kd = m.data();
    let limits = m.tree.limits();
    // The middle wrist joint (the WAM's joint 6) on or next to its limits.
    let bend = 5;
    for i in 0..20_000 {
        let mut q = random_q(m, &mut rng);
        let (lo, hi) = limits[bend];
        q[bend] = match i % 4 {
            0 => lo,
            1 => hi,
            2 => lo + rng.random_range(0.0..0.02),
            _ => hi - rng.random_range(0.0..0.02),
        };
        let t = m.forward_kinematics(&q, &Pose::identity(), &mut kd);
        assert!(!closed.proves_unreachable(&t), "refused the tip of {q:?}");
    }
    // Reachable tips turned by up to 90° about a random axis: some turns ask the wrist to
    // bend beyond its limits at every free value.
    let fine = SphericalWristIk::new(
        m.clone(),
        IkOptions {
            free_step: 0.01,
            numeric_fallback: false,
            ..Default::default()
        },
        closed.free().to_vec(),
    )
    .unwrap();
    let mut ws = IkWorkspace::new(m);
    let mut sols = Solutions::new(m.dof());
    let (mut refused, n) = (0, 300);
    for k in 0..n {
        let q = random_q(m, &mut rng);
        let mut t = m.forward_kinematics(&q, &Pose::identity(), &mut kd);
        let axis = nalgebra::Unit::new_normalize(nalgebra::Vector3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        ));
        let turn = nalgebra::UnitQuaternion::from_axis_angle(&axis, rng.random_range(0.0..1.6));
        t.rotation *= turn;
        if !closed.proves_unreachable(&t) {
            continue;
        }
        refused += 1;
        fine.solve_all(&t, &mut ws, &mut |_| true, &mut sols);
        assert!(
            sols.is_empty(),
            "refused, but the fine sweep solves it: {:?}",
            sols.get(0)
        );
        if refused <= 40 {
            let found = common::reach(m, &Pose::identity(), &t, k, |_| true);
            assert!(found.is_none(), "refused, but {found:?} reaches it");
        }
    }
    assert!(
        refused >= n / 10,
        "refused only {refused} of {n} turned tips"
    );
}

#[test]
fn sample_stays_near_and_varies() {
    for name in ["wam-easy", "panda-drawer"] {
        let s = scene(name);
        let m = &s.robot;
        let mut rng = Pcg64Mcg::seed_from_u64(8);
        let mut ws = IkWorkspace::new(m);
        let mut kd = m.data();
        let q = random_q(m, &mut rng);
        let t = m.forward_kinematics(&q, &Pose::identity(), &mut kd);
        let mut seen = Solutions::new(m.dof());
        for _ in 0..10 {
            let mut out = vec![0.0; m.dof()];
            assert!(
                s.ik()
                    .unwrap()
                    .sample(&t, &q, &mut rng, &mut ws, &mut |_| true, &mut out)
                    .solved,
                "{name}"
            );
            let f = s.ik().unwrap().free_joints()[0];
            assert!(
                (out[f] - q[f]).abs() <= 0.25 + 1e-9,
                "{name}: free joint moved {}",
                out[f] - q[f]
            );
            seen.push_distinct(&out, 1e-6);
        }
        assert!(seen.len() > 3, "{name}: samples do not vary");
    }
}

#[test]
fn collision_aware_solutions_are_collision_free() {
    // The Puma straight in front of the cupboard (at the world origin): some branches of the
    // seed grasp's IK put the arm into the pedestal or the door, some do not.
    let s = scene("puma-cupboard");
    let base = Pose::identity();
    let mut d = s.object.data();
    let target = base.inverse() * s.grasp_in_world(&s.seed_grasp, &s.start, &mut d);
    let mut ws = IkWorkspace::new(&s.robot);
    let (mut all, mut free) = (Solutions::new(6), Solutions::new(6));
    s.ik()
        .unwrap()
        .solve_all(&target, &mut ws, &mut |_| true, &mut all);
    let mut cd = s.world.data();
    s.ik().unwrap().solve_all(
        &target,
        &mut ws,
        &mut collision_free(&s.world, &base, &s.start, &mut cd),
        &mut free,
    );
    assert!(
        !free.is_empty() && free.len() < all.len(),
        "{} free of {}",
        free.len(),
        all.len()
    );
    let mut cd = s.world.data();
    for q in free.iter() {
        assert!(!s.world.in_collision(&base, q, &s.start, &mut cd));
    }
    for q in all.iter().filter(|q| !free.iter().any(|f| f == *q)) {
        assert!(s.world.in_collision(&base, q, &s.start, &mut cd));
    }
}

/// The reach ball (`cage::ik::Reach`) holds the tip at random configurations of every asset
/// arm, is not much larger than the farthest of them, and both solvers refuse a target just
/// beyond it, reporting by how much. Its second ball holds the last joint's origin, placed
/// from the tip pose alone, at the same configurations, is as tight, and refuses a tip
/// turned so that the last joint lies 1 cm beyond it though the tip is inside the first.
#[test]
fn the_reach_ball_holds_every_tip_and_refuses_beyond_it() {
    let mut rng = Pcg64Mcg::seed_from_u64(21);
    let mut seen = std::collections::HashSet::new();
    let mut turned_arms = vec![];
    for name in SCENES {
        let s = scene(name);
        if !seen.insert(s.robot.tree.name.clone()) {
            continue;
        }
        let m = &s.robot;
        let ball = cage::ik::Reach::of(m);
        let mut kd = m.data();
        let mut far: (Real, Pose) = (0.0, Pose::identity());
        let (local, radius) = ball
            .last_joint
            .expect("every asset arm ends in a revolute joint");
        let last = m.tree.active.last().unwrap().link;
        let mut far_last: Real = 0.0;
        for _ in 0..4000 {
            let q = random_q(m, &mut rng);
            let tip = m.forward_kinematics(&q, &Pose::identity(), &mut kd);
            let d = (tip.translation.vector - ball.centre).norm();
            assert!(
                d <= ball.radius + 1e-12,
                "{name}: tip at {d} beyond {}",
                ball.radius
            );
            if d > far.0 {
                far = (d, tip);
            }
            // The last joint's origin, from the model's own link pose and from the tip.
            let o = kd.poses[last].translation.vector;
            let placed = tip.translation.vector + tip.rotation * local;
            assert!((o - placed).norm() < 1e-9, "{name}: {o} against {placed}");
            let d = (o - ball.centre).norm();
            assert!(
                d <= radius + 1e-12,
                "{name}: last joint at {d} beyond {radius}"
            );
            far_last = far_last.max(d);
            assert!(ball.excess(&tip) <= 1e-12, "{name}: {}", ball.excess(&tip));
        }
        assert!(
            radius < ball.radius && far_last > 0.75 * radius,
            "{name}: the farthest last joint {far_last}, its ball {radius}, the tip's {}",
            ball.radius
        );
        assert!(
            far.0 > 0.75 * ball.radius,
            "{name}: the farthest tip {} is far inside the ball {}",
            far.0,
            ball.radius
        );
        // The farthest pose pushed 1 cm beyond the ball along its own direction.
        let dir = (far.1.translation.vector - ball.centre).normalize();
        let mut beyond = far.1;
        beyond.translation.vector = ball.centre + dir * (ball.radius + 0.01);
        // Both solvers' `solve_near` on `target`, refused with the position error `excess`.
        let refused = |target: &Pose, excess: Real| {
            for kind in [SolverKind::Auto, SolverKind::Numeric] {
                let ik = solver(m, kind);
                let mut ws = IkWorkspace::new(m);
                let mut out = vec![0.0; m.dof()];
                let r = ik.solve_near(target, &s.home, &mut ws, &mut |_| true, &mut out);
                assert!(!r.solved, "{name} ({}): solved beyond the ball", ik.kind());
                assert!((r.position_error - excess).abs() < 1e-9, "{name}: {r:?}");
                let mut all = Solutions::new(m.dof());
                assert!(
                    !ik.solve_all(target, &mut ws, &mut |_| true, &mut all)
                        .solved
                );
                assert!(all.is_empty());
            }
        };
        // The larger of the two balls' excesses: at least the 1 cm beyond the first.
        let e = ball.excess(&beyond);
        assert!(e >= 0.01 - 1e-12, "{name}: {e}");
        refused(&beyond, e);
        // A tip 1 cm inside the first ball, turned so that the last joint points outward
        // from it: beyond the second ball by the last joint's distance to the tip less 2 cm.
        let reach = local.norm();
        if reach > 0.05 {
            let mut turned = Pose::identity();
            turned.translation.vector = ball.centre + dir * (ball.radius - 0.01);
            // The rotation that takes the tip-frame vector to the last joint onto `dir`.
            turned.rotation = nalgebra::UnitQuaternion::rotation_between(&local, &dir).unwrap();
            let o = turned.translation.vector + turned.rotation * local;
            let expect = (o - ball.centre).norm() - radius;
            assert!(expect > 0.0, "{name}: {expect}");
            assert!((ball.excess(&turned) - expect).abs() < 1e-9);
            refused(&turned, expect);
            turned_arms.push((name, reach));
        }
    }
    // Every asset arm's hand is long enough for the second ball to matter.
    assert_eq!(turned_arms.len(), seen.len(), "{turned_arms:?}");
}

#[test]
fn unreachable_is_a_result_and_bad_input_an_error() {
    let s = scene("panda-drawer");
    let mut ws = IkWorkspace::new(&s.robot);
    let mut out = vec![0.0; 7];
    let far = Pose::translation(3.0, 0.0, 0.5);
    let r = s
        .ik()
        .unwrap()
        .solve_near(&far, &s.home, &mut ws, &mut |_| true, &mut out);
    assert!(!r.solved && r.position_error > 1.0, "{r:?}");
    let nan = Pose::translation(f64::NAN, 0.0, 0.0);
    assert!(check_inputs(&s.robot, &nan, None).is_err());
    assert!(check_inputs(&s.robot, &far, Some(&[0.0; 3])).is_err());
    // A seed outside the limits is clamped, not refused.
    let q = vec![10.0; 7];
    let mut kd = s.robot.data();
    let t = s
        .robot
        .forward_kinematics(&s.home, &Pose::identity(), &mut kd);
    assert!(
        s.ik()
            .unwrap()
            .solve_near(&t, &q, &mut ws, &mut |_| true, &mut out)
            .solved
    );
    // Too few joints for a full pose; free joints that do not leave six.
    let short = r#"<robot name="s"><link name="a"/><link name="b"/><joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>"#;
    let m = Arc::new(
        RobotModel::from_urdf_str(
            short,
            &RobotOptions {
                base_link: "a".into(),
                tip_link: "b".into(),
                hand_links: None,
                load: LoadOptions::default(),
            },
        )
        .unwrap(),
    );
    let e = Ik::new(m, &IkOptions::default()).unwrap_err().to_string();
    assert!(e.contains("1 planned joints") && e.contains("6"), "{e}");
    let e = Ik::new(
        s.robot.clone(),
        &IkOptions {
            free_joints: Some(vec!["panda_joint9".into()]),
            ..Default::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("panda_joint9"), "{e}");
    let e = Ik::new(
        s.robot.clone(),
        &IkOptions {
            solver: SolverKind::Analytic,
            ..Default::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("no closed-form solver"), "{e}");
    let e = Ik::new(
        s.robot.clone(),
        &IkOptions {
            free_step: 0.0,
            ..Default::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("free_step"), "{e}");
}

#[test]
fn solutions_are_deterministic() {
    let s = scene("panda-drawer");
    let mut kd = s.robot.data();
    let mut rng = Pcg64Mcg::seed_from_u64(9);
    let q = random_q(&s.robot, &mut rng);
    let t = s.robot.forward_kinematics(&q, &Pose::identity(), &mut kd);
    let run = || {
        let mut ws = IkWorkspace::new(&s.robot);
        let mut out = vec![0.0; 7];
        s.ik()
            .unwrap()
            .solve_near(&t, &s.home, &mut ws, &mut |_| true, &mut out);
        out
    };
    assert_eq!(run(), run());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn fk_of_ik_is_the_target(seed in 0u64..1_000_000) {
        for name in ["puma-cupboard", "wam-easy", "panda-drawer", "manus-door"] {
            let s = scene(name);
            let mut rng = Pcg64Mcg::seed_from_u64(seed);
            let q = random_q(&s.robot, &mut rng);
            let mut kd = s.robot.data();
            let t = s.robot.forward_kinematics(&q, &Pose::identity(), &mut kd);
            let mut ws = IkWorkspace::new(&s.robot);
            let mut out = vec![0.0; s.robot.dof()];
            // Seeded at the answer's neighbourhood, as a planner would.
            let near: Vec<Real> = q.iter().map(|v| v + 0.05).collect();
            let r = s.ik().unwrap().solve_near(&t, &near, &mut ws, &mut |_| true, &mut out);
            prop_assert!(r.solved, "{} {:?}", name, r);
            let (dt, da) = verify(&s.robot, &out, &t);
            prop_assert!(dt < 1e-6 && da < 1e-6);
        }
    }
}
