//! The collision world on analytic cases: spheres at known distances, the margin, the
//! allowed-collision matrix, the diagnostic report and the hand-only query; and on the
//! bundled scenes, that what a thread's scratch space remembers changes no verdict.

mod common;

use std::sync::Arc;

use cage::collision::{AllowReason, CollisionOptions, CollisionWorld, Group, Obstacle};
use cage::geometry::{Collider, ShapeKind, ShapeSpec};
use cage::math::Pose;
use cage::model::{LoadOptions, RobotModel, RobotOptions};
use cage::object::ArticulatedObject;

const ARM: &str = r#"<robot name="arm">
  <link name="base"><collision><geometry><sphere radius="0.1"/></geometry></collision></link>
  <link name="l1"><collision><origin xyz="0 0 0.25"/><geometry><cylinder radius="0.03" length="0.3"/></geometry></collision></link>
  <link name="l2"><collision><origin xyz="0.2 0 0"/><geometry><box size="0.4 0.04 0.04"/></geometry></collision></link>
  <link name="hand"><collision><geometry><sphere radius="0.05"/></geometry></collision></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0 0 0.4"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="jh" type="fixed"><parent link="l2"/><child link="hand"/><origin xyz="0.45 0 0"/></joint>
</robot>"#;

const BALL: &str = r#"<robot name="ball">
  <link name="root"/>
  <link name="ball"><collision><geometry><sphere radius="0.05"/></geometry></collision></link>
  <joint name="slide" type="prismatic"><parent link="root"/><child link="ball"/><axis xyz="1 0 0"/><limit lower="0" upper="1" effort="1" velocity="1"/></joint>
</robot>"#;

/// The two-joint test arm.
fn arm() -> RobotModel {
    RobotModel::from_urdf_str(
        ARM,
        &RobotOptions {
            base_link: "base".into(),
            tip_link: "hand".into(),
            hand_links: None,
            load: LoadOptions::default(),
        },
    )
    .unwrap()
}

fn world(margin: f64, obstacle_at: [f64; 3]) -> CollisionWorld {
    let robot = arm();
    // Ball object at x = 1 + rho, on the hand's height.
    let object = ArticulatedObject::from_urdf_str(
        BALL,
        &["slide".into()],
        "ball",
        Pose::translation(1.0, 0.0, 0.4),
        &LoadOptions::default(),
    )
    .unwrap();
    let sphere = Collider::new(
        ShapeSpec {
            kind: ShapeKind::Sphere { radius: 0.1 },
            origin: Pose::identity(),
        },
        "test",
    )
    .unwrap();
    let obstacles = vec![Obstacle {
        name: "rock".into(),
        pose: Pose::translation(obstacle_at[0], obstacle_at[1], obstacle_at[2]),
        colliders: vec![sphere],
    }];
    CollisionWorld::new(
        Arc::new(robot),
        Arc::new(object),
        obstacles,
        &CollisionOptions {
            margin,
            ..Default::default()
        },
    )
    .unwrap()
}

#[test]
fn hand_sphere_against_object_sphere_at_known_distances() {
    // Hand centre at (0.45, 0, 0.4) at q = 0; ball centre at (1 + rho, 0, 0.4); radii 0.05 + 0.05.
    let w = world(0.0, [0.0, 3.0, 0.0]);
    let mut d = w.data();
    let base = Pose::identity();
    for (rho, hit) in [(-0.0, false), (0.0, false)] {
        assert_eq!(w.in_collision(&base, &[0.0, 0.0], &[rho], &mut d), hit);
    }
    // Move the hand towards the ball: rotate nothing, the ball is fixed; instead put the ball
    // at rho = 0 and move the base: gap = 1 - 0.45 - dx - 0.1.
    for (dx, hit) in [(0.44, false), (0.449, false), (0.451, true), (0.5, true)] {
        let b = Pose::translation(dx, 0.0, 0.0);
        assert_eq!(
            w.in_collision(&b, &[0.0, 0.0], &[0.0], &mut d),
            hit,
            "dx = {dx}"
        );
    }
    let r = w.report(
        &Pose::translation(0.5, 0.0, 0.0),
        &[0.0, 0.0],
        &[0.0],
        &mut d,
    );
    let c = r
        .contacts
        .iter()
        .find(|c| c.b == "ball")
        .expect("hand-ball contact named");
    assert_eq!(
        (c.a.as_str(), c.a_group, c.b_group),
        ("hand", Group::Robot, Group::Object)
    );
    assert!(
        (c.distance - (-0.05)).abs() < 1e-9,
        "penetration depth {}",
        c.distance
    );
}

#[test]
fn margin_pads_every_shape() {
    let w = world(0.02, [0.0, 3.0, 0.0]);
    let mut d = w.data();
    // Gap 0.011 < margin 0.02: counts as contact; gap 0.03 does not.
    assert!(w.in_collision(
        &Pose::translation(0.439, 0.0, 0.0),
        &[0.0, 0.0],
        &[0.0],
        &mut d
    ));
    assert!(!w.in_collision(
        &Pose::translation(0.42, 0.0, 0.0),
        &[0.0, 0.0],
        &[0.0],
        &mut d
    ));
}

#[test]
fn obstacles_and_self_collision() {
    // A rock where the hand passes when j2 pitches down.
    let w = world(0.0, [0.25, 0.0, 0.08]);
    let mut d = w.data();
    assert!(!w.in_collision(&Pose::identity(), &[0.0, 0.0], &[0.0], &mut d));
    let r = w.report(&Pose::identity(), &[0.0, 1.2], &[0.0], &mut d);
    assert!(
        r.contacts
            .iter()
            .any(|c| c.b == "rock" && c.b_group == Group::Environment),
        "{:?}",
        r.contacts
    );
    // Pointing the forearm straight down drives it and the hand into the base: a self
    // collision between links that are not adjacent.
    let r = w.report(
        &Pose::translation(0.0, 5.0, 0.0),
        &[0.0, std::f64::consts::FRAC_PI_2],
        &[0.0],
        &mut d,
    );
    let pairs: Vec<(&str, &str)> = r
        .contacts
        .iter()
        .filter(|c| c.b_group == Group::Robot)
        .map(|c| (c.a.as_str(), c.b.as_str()))
        .collect();
    assert!(
        pairs.contains(&("base", "hand")) && pairs.contains(&("base", "l2")),
        "{pairs:?}"
    );
    assert!(w.in_collision(
        &Pose::translation(0.0, 5.0, 0.0),
        &[0.0, std::f64::consts::FRAC_PI_2],
        &[0.0],
        &mut d
    ));
}

/// An object link of two shapes and an obstacle of three: the shape boxes the pair test
/// looks up (placed with the object, or once for the obstacle) give the report's verdict at
/// random arm configurations and object positions, the object moved between queries.
#[test]
fn bodies_of_several_shapes_agree_with_the_report() {
    use rand::{Rng, SeedableRng};
    const BARS: &str = r#"<robot name="bars">
  <link name="root"/>
  <link name="bars">
    <collision><origin xyz="0 0.12 0"/><geometry><box size="0.05 0.05 0.2"/></geometry></collision>
    <collision><origin xyz="0 -0.12 0"/><geometry><sphere radius="0.06"/></geometry></collision>
  </link>
  <joint name="slide" type="prismatic"><parent link="root"/><child link="bars"/><axis xyz="1 0 0"/><limit lower="-0.6" upper="0.2" effort="1" velocity="1"/></joint>
</robot>"#;
    let robot = arm();
    let object = ArticulatedObject::from_urdf_str(
        BARS,
        &["slide".into()],
        "bars",
        Pose::translation(0.5, 0.0, 0.4),
        &LoadOptions::default(),
    )
    .unwrap();
    let ball = |x: f64, y: f64, z: f64, r: f64| {
        Collider::new(
            ShapeSpec {
                kind: ShapeKind::Sphere { radius: r },
                origin: Pose::translation(x, y, z),
            },
            "test",
        )
        .unwrap()
    };
    // A first obstacle of one shape, so that the second's shapes do not start at 0.
    let obstacles = vec![
        Obstacle {
            name: "pebble".into(),
            pose: Pose::translation(-0.4, 0.0, 0.1),
            colliders: vec![ball(0.0, 0.0, 0.0, 0.05)],
        },
        Obstacle {
            name: "rocks".into(),
            pose: Pose::translation(0.0, 0.0, 0.4),
            colliders: vec![
                ball(0.35, 0.2, 0.0, 0.08),
                ball(-0.3, -0.25, 0.1, 0.1),
                ball(0.1, -0.4, -0.2, 0.07),
            ],
        },
    ];
    let w = CollisionWorld::new(
        Arc::new(robot),
        Arc::new(object),
        obstacles,
        &CollisionOptions {
            margin: 0.01,
            ..Default::default()
        },
    )
    .unwrap();
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(11);
    let mut d = w.data();
    let (mut hits, mut by) = (0, std::collections::BTreeSet::new());
    for i in 0..4000 {
        let q = [rng.random_range(-3.0..3.0), rng.random_range(-3.0..3.0)];
        // The object moves every few queries (its boxes are placed per rho).
        let rho = [-0.6 + 0.8 * ((i / 3) % 41) as f64 / 40.0];
        let report = w.report(&Pose::identity(), &q, &rho, &mut w.data());
        let boolean = w.in_collision(&Pose::identity(), &q, &rho, &mut d);
        assert_eq!(
            boolean,
            report.in_collision(),
            "{q:?} at {rho:?}: {report:?}"
        );
        if boolean {
            hits += 1;
            by.extend(report.contacts.iter().map(|c| c.b.clone()));
        }
    }
    assert!((400..3600).contains(&hits), "{hits} of 4000 collide");
    for name in ["bars", "rocks", "pebble"] {
        assert!(by.contains(name), "no contact with {name}: {by:?}");
    }
}

#[test]
fn allowed_matrix_reasons() {
    let w = world(0.0, [0.0, 3.0, 0.0]);
    let reason = |a: &str, b: &str| {
        w.allowed()
            .iter()
            .find(|p| (p.a == a && p.b == b) || (p.a == b && p.b == a))
            .map(|p| p.reason)
    };
    assert_eq!(reason("base", "l1"), Some(AllowReason::Adjacent));
    assert_eq!(reason("l1", "l2"), Some(AllowReason::Adjacent));
    assert_eq!(reason("l2", "hand"), Some(AllowReason::Rigid));
    assert_eq!(
        reason("base", "l2"),
        None,
        "base and forearm must be checked"
    );
    // Adjacency is between rigid bodies: the hand rides on l2, one joint from l1.
    assert_eq!(reason("l1", "hand"), Some(AllowReason::Adjacent));
    assert_eq!(
        reason("base", "hand"),
        None,
        "base and hand must be checked"
    );
}

#[test]
fn hand_only_queries() {
    let w = world(0.0, [0.0, 3.0, 0.0]);
    let mut d = w.data();
    // The hand alone, its frame 0.09 m from the ball's centre: overlapping (radii sum 0.1).
    assert!(w.hand_in_collision(&Pose::translation(1.09, 0.0, 0.4), &[0.0], false, &mut d));
    assert!(!w.hand_in_collision(&Pose::translation(1.12, 0.0, 0.4), &[0.0], false, &mut d));
    let (gap, h, o) = w.hand_clearance(&Pose::translation(1.2, 0.0, 0.4), &[0.0], &mut d);
    assert!(
        (gap - 0.1).abs() < 1e-9 && h == "hand" && o == "ball",
        "{gap} {h} {o}"
    );
    // The object moves with rho.
    assert!(w.hand_in_collision(&Pose::translation(1.2, 0.0, 0.4), &[0.15], false, &mut d));
    // Obstacles only when asked.
    assert!(w.hand_in_collision(&Pose::translation(0.0, 3.0, 0.0), &[0.0], true, &mut d));
    assert!(!w.hand_in_collision(&Pose::translation(0.0, 3.0, 0.0), &[0.0], false, &mut d));
}

/// A reused `CollisionData` remembers separating axes from earlier queries and tries them
/// first. On every bundled scene, 3,000 random arm and object
/// configurations (with and without the hand allowed on the handle) get the same verdict
/// from one reused scratch space as from a fresh one per query; both verdicts occur often
/// on every scene, and robot–obstacle, robot–object and self contacts each hundreds of
/// times over the scenes.
#[test]
fn remembered_axes_change_no_verdict() {
    use cage::collision::Contacts;
    use rand::{Rng, SeedableRng};
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(5);
    let mut kinds = [0usize; 3];
    for name in common::SCENES {
        let s = common::scene(name);
        let w = &s.world;
        let mut reused = w.data();
        let mut hits = 0;
        let limits = s.object.tree.limits();
        for i in 0..3000 {
            let q = common::random_q(&s.robot, &mut rng);
            let rho: Vec<f64> = limits
                .iter()
                .map(|(lo, hi)| rng.random_range(*lo..=*hi))
                .collect();
            let allow = if i % 2 == 0 {
                Contacts::All
            } else {
                Contacts::HandOnHandle
            };
            let fresh = w.in_collision_with(&s.base_pose, &q, &rho, &mut w.data(), allow);
            let again = w.in_collision_with(&s.base_pose, &q, &rho, &mut reused, allow);
            assert_eq!(fresh, again, "{name}: configuration {i} {q:?} at {rho:?}");
            if fresh {
                hits += 1;
                // Which kinds of contact this configuration has.
                let report = w.report(&s.base_pose, &q, &rho, &mut w.data());
                for c in &report.contacts {
                    let k = match (c.a_group, c.b_group) {
                        (Group::Robot, Group::Environment) => 0,
                        (Group::Robot, Group::Object) => 1,
                        _ => 2,
                    };
                    kinds[k] += 1;
                }
            }
        }
        assert!(
            (300..2700).contains(&hits),
            "{name}: {hits} of 3000 collide"
        );
    }
    assert!(
        kinds.iter().all(|&k| k >= 100),
        "contacts by kind {kinds:?}"
    );
}

/// The self maps' proofs hold: after queries that collide in clusters (each colliding random
/// configuration queried again with small changes), every cell a map calls hit collides
/// at random configurations inside it (the other joints anywhere), by the diagnostic
/// report, which never consults the maps; every verdict of the cluster queries matches
/// the report's; and the maps prove hundreds of cells over the scenes (so the shortcut is
/// exercised, not only sound).
#[test]
fn self_map_hit_cells_collide_everywhere_inside() {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(11);
    let mut proven = 0usize;
    let mut answered = 0usize;
    for name in common::SCENES {
        let s = common::scene(name);
        let w = &s.world;
        let mut cd = w.data();
        let rho = s.start.clone();
        let limits = s.robot.tree.limits();
        let verdict = |q: &[f64], cd: &mut cage::collision::CollisionData| {
            w.report(&s.base_pose, q, &rho, cd).in_collision()
        };
        for _ in 0..1500 {
            let q = common::random_q(&s.robot, &mut rng);
            if !w.in_collision(&s.base_pose, &q, &rho, &mut cd) {
                continue;
            }
            // Enough queries in a cluster for its cells to reach their classification.
            for _ in 0..12 {
                let near: Vec<f64> = q
                    .iter()
                    .zip(&limits)
                    .map(|(v, (lo, hi))| (v + rng.random_range(-0.01..0.01)).clamp(*lo, *hi))
                    .collect();
                let got = w.in_collision(&s.base_pose, &near, &rho, &mut cd);
                assert_eq!(got, verdict(&near, &mut w.data()), "{name}: {near:?}");
                answered += 1;
            }
        }
        for (a, b, cells) in w.self_map_hits() {
            for cell in cells.iter().take(200) {
                proven += 1;
                for _ in 0..10 {
                    let mut q = common::random_q(&s.robot, &mut rng);
                    for &(k, lo, hi) in cell {
                        q[k] = rng.random_range(lo..hi);
                    }
                    let report = w.report(&s.base_pose, &q, &rho, &mut w.data());
                    assert!(
                        report
                            .contacts
                            .iter()
                            .any(|c| (c.a == a && c.b == b) || (c.a == b && c.b == a)),
                        "{name}: {a}|{b} proven to collide in {cell:?}, free at {q:?}"
                    );
                }
            }
        }
    }
    assert!(answered > 3000, "{answered} cluster queries");
    assert!(proven >= 300, "{proven} cells proven over the scenes");
}

/// A world that forgets what its self maps learned has no proven cell left, in any clone,
/// and answers as before.
#[test]
fn forgotten_self_maps_hold_nothing() {
    use rand::SeedableRng;
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(5);
    let s = common::scene("wam-easy");
    let w = &s.world;
    let clone = (**w).clone();
    let mut cd = w.data();
    let rho = s.start.clone();
    let qs: Vec<Vec<f64>> = (0..400)
        .map(|_| common::random_q(&s.robot, &mut rng))
        .collect();
    let mut verdicts = Vec::new();
    for q in &qs {
        for _ in 0..10 {
            w.in_collision(&s.base_pose, q, &rho, &mut cd);
        }
        verdicts.push(w.in_collision(&s.base_pose, q, &rho, &mut cd));
    }
    let proven = |w: &cage::collision::CollisionWorld| {
        w.self_map_hits().iter().map(|h| h.2.len()).sum::<usize>()
    };
    assert!(proven(w) > 0, "no cell proven: nothing to forget");
    assert_eq!(proven(&clone), proven(w), "clones share the maps");
    w.forget_learned();
    assert_eq!(proven(w), 0);
    assert_eq!(proven(&clone), 0);
    for (q, v) in qs.iter().zip(&verdicts) {
        assert_eq!(w.in_collision(&s.base_pose, q, &rho, &mut cd), *v);
    }
}

/// The shapes the tip's pose alone places: the test arm's hand sphere and the box of the
/// link it is fixed to (not the base ball, which is off the second joint's axis), and a
/// blocked tip pose is one where the hand
/// lies deeper in the rock than the margin plus 10 µm plus the pose error allowed.
#[test]
fn tip_blocked_needs_the_hand_deep_in_an_obstacle() {
    use cage::collision::Contacts;
    let links = |w: &CollisionWorld| -> Vec<String> {
        w.tip_pieces()
            .pieces
            .iter()
            .map(|p| w.robot.tree.links[p.link].name.clone())
            .collect()
    };
    // Within the arm's reach (a pair that can never touch is not checked at all), the hand
    // approaching from −x with the box of its link behind it.
    let rock = [0.0, 0.6, 0.4];
    let at = |d: f64| Pose::translation(rock[0] - d, rock[1], rock[2]);
    let exact = (0.0, 0.0);
    // Radii 0.05 + 0.1: the hand frame 0.15 m from the rock's centre touches it.
    let w = world(0.0, rock);
    assert_eq!(links(&w), ["l2", "hand"]);
    assert!(w.tip_blocked(&at(0.149), Contacts::All, exact));
    assert!(
        !w.tip_blocked(&at(0.15 - 5e-6), Contacts::All, exact),
        "within the slack"
    );
    assert!(!w.tip_blocked(&at(0.16), Contacts::All, exact));
    // The pose error allowed widens the slack: 1 mm of position error.
    assert!(!w.tip_blocked(&at(0.1495), Contacts::All, (1e-3, 0.0)));
    assert!(w.tip_blocked(&at(0.148), Contacts::All, (1e-3, 0.0)));
    // The hand allowed on the rock.
    assert!(!w.tip_blocked(&at(0.1), Contacts::HandOnObstacle(0), exact));
    // With a margin, closer than the margin counts.
    let w = world(0.02, rock);
    assert!(w.tip_blocked(&at(0.165), Contacts::All, exact));
    assert!(!w.tip_blocked(&at(0.171), Contacts::All, exact));
}

/// On every bundled scene the shapes placed by the tip's pose do follow the tip: at random
/// configurations each sits where forward kinematics puts its link's shape (a ball: its
/// centre). The WAM's wrist ball is one of them. And a tip pose called blocked, moved by up
/// to the pose error it was asked with, leaves the arm in collision at that configuration
/// (the full report, which uses no shortcut): blocked tip poses occur hundreds of times.
#[test]
fn tip_pieces_follow_the_tip_and_blocked_poses_collide() {
    use cage::collision::Contacts;
    use rand::{Rng, SeedableRng};
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(17);
    let mut blocked = 0;
    for name in common::SCENES {
        let s = common::scene(name);
        let w = &s.world;
        let tree = &s.robot.tree;
        let pieces = &w.tip_pieces().pieces;
        if name.starts_with("wam") {
            assert!(
                pieces
                    .iter()
                    .any(|p| tree.links[p.link].name == "wam_link6"),
                "{name}: the wrist ball is not a tip piece"
            );
        }
        let mut poses = vec![Pose::identity(); tree.links.len()];
        let mut cd = w.data();
        let rho = s.start.clone();
        let err = (1e-6, 1e-6);
        for _ in 0..4000 {
            let q = common::random_q(&s.robot, &mut rng);
            tree.forward(&q, &s.base_pose, &mut poses);
            let tip = poses[s.robot.tip];
            for p in pieces {
                let link = &tree.links[p.link];
                let want = link
                    .colliders
                    .iter()
                    .map(|c| poses[p.link] * c.local)
                    .map(|c| {
                        let got = tip * p.in_tip;
                        let dp = (c.translation.vector - got.translation.vector).norm();
                        let ball = p.shape.as_ball().is_some();
                        let dr = if ball {
                            0.0
                        } else {
                            c.rotation.angle_to(&got.rotation)
                        };
                        dp.max(dr)
                    })
                    .fold(f64::INFINITY, f64::min);
                assert!(
                    want < 1e-9,
                    "{name}: a shape of {} is {want} off",
                    link.name
                );
            }
            let axis = nalgebra::Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            let moved = Pose::from_parts(
                (tip.translation.vector + axis.normalize() * 0.9e-6).into(),
                nalgebra::UnitQuaternion::from_scaled_axis(axis.normalize() * 0.9e-6)
                    * tip.rotation,
            );
            if w.tip_blocked(&moved, Contacts::All, err) {
                blocked += 1;
                assert!(
                    w.report(&s.base_pose, &q, &rho, &mut cd).in_collision(),
                    "{name}: tip pose blocked, arm free at {q:?}"
                );
            }
        }
    }
    eprintln!("{blocked} blocked tip poses");
    assert!(blocked >= 200, "only {blocked} blocked tip poses");
}
