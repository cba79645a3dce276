//! The whole task: from the robot's configuration to the handle, the caging plan, back off,
//! to the end configuration — validated on every bundled scene.
mod common;

use cage::grasp::GraspSet;
use cage::planning::{
    End, PlanRequest, PlannerKind, SegmentKind, TaskRequest, TaskSettings, Termination,
    ValidationOptions, plan_task, validate_task,
};
use cage::scene::{Scene, SceneOptions};
use common::{SCENES, random_q, scene_path};
use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;

fn scene(name: &str) -> (Scene, GraspSet) {
    let s = Scene::load(scene_path(name), &SceneOptions::default()).unwrap();
    let g = GraspSet::load(&s, &s.grasp_cache_path().unwrap()).unwrap();
    (s, g)
}

fn request(s: &Scene, q_start: Vec<f64>, end: End) -> TaskRequest {
    let mut plan = PlanRequest::new(PlannerKind::Discrete, &s.planner);
    plan.settings.time_limit = 30.0;
    TaskRequest {
        plan,
        q_start: Some(q_start),
        stages: Vec::new(),
        end,
        settings: TaskSettings::default(),
    }
}

/// Collision-free random configurations of the arm at its nominal base, object at start.
fn free_starts(s: &Scene, n: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    let mut cd = s.world.data();
    let mut out = Vec::new();
    while out.len() < n {
        let q = random_q(&s.robot, &mut rng);
        if !s.world.in_collision(&s.base_pose, &q, &s.start, &mut cd) {
            out.push(q);
        }
    }
    out
}

#[test]
fn every_scene_from_home_and_from_random_starts_plans_the_whole_task() {
    let mut lines = Vec::new();
    for name in SCENES {
        let (s, g) = scene(name);
        let starts: Vec<Vec<f64>> = std::iter::once(s.home.clone())
            .chain(free_starts(&s, 3, 7))
            .collect();
        // Home, unless the open object blocks it (the Manus's folded home is inside the
        // door's swing at 45°): then a configuration free with the object at its goal.
        let mut cd = s.world.data();
        let end_q = if !s
            .world
            .in_collision(&s.base_pose, &s.home, &s.goal, &mut cd)
        {
            s.home.clone()
        } else {
            let mut rng = Pcg64Mcg::seed_from_u64(11);
            loop {
                let q = random_q(&s.robot, &mut rng);
                if !s.world.in_collision(&s.base_pose, &q, &s.goal, &mut cd) {
                    break q;
                }
            }
        };
        let end = if end_q == s.home {
            End::Home
        } else {
            End::At(end_q.clone())
        };
        for (k, q0) in starts.into_iter().enumerate() {
            let req = request(&s, q0.clone(), end.clone());
            let t = plan_task(&s, &g, &req, &Termination::new(None, None)).unwrap();
            assert!(t.status.is_solved(), "{name} start {k}: {:?}", t.status);
            let kinds: Vec<SegmentKind> = t.segments.iter().map(|s| s.kind).collect();
            use SegmentKind::*;
            // The open hand approaches (closed part of the way at the pre-grasp pose where
            // the open hand does not fit), closes onto the grasp, opens off the last one and
            // retreats; a hand that approaches at its preshape (the WAM's hook) does not move.
            let arm: Vec<SegmentKind> = kinds.iter().copied().filter(|k| !k.moves_hand()).collect();
            assert_eq!(
                arm,
                [Free, Approach, Caging, Retreat, Free],
                "{name} start {k}"
            );
            let caging = kinds.iter().position(|k| *k == Caging).unwrap();
            if s.hand.opens() {
                assert_eq!(kinds[caging - 1], CloseHand, "{name} start {k}: {kinds:?}");
                assert_eq!(kinds[caging + 1], OpenHand, "{name} start {k}: {kinds:?}");
            } else {
                assert!(
                    !kinds.iter().any(|k| k.moves_hand()),
                    "{name} start {k}: {kinds:?}"
                );
            }
            let r = validate_task(
                &s,
                &g,
                &t,
                Some(&q0),
                Some(&end_q),
                &ValidationOptions::from(&s.planner),
            );
            assert!(r.is_valid(), "{name} start {k}: {r}");
            let len = t.segment_lengths();
            let of = |kind: SegmentKind| -> f64 {
                kinds
                    .iter()
                    .zip(&len)
                    .filter(|(k, _)| **k == kind)
                    .map(|(_, l)| l)
                    .sum()
            };
            lines.push(format!(
                "{name} start {k}: {:.1} ms; lengths free {:.2}, approach {:.2}, caging {:.2}, retreat {:.2} rad",
                t.seconds * 1e3,
                of(Free),
                of(Approach),
                of(Caging),
                of(Retreat)
            ));
        }
    }
    println!("{}", lines.join("\n"));
}

#[test]
fn a_tampered_task_fails_validation_naming_the_segment() {
    let (s, g) = scene("puma-cupboard");
    let req = request(&s, s.home.clone(), End::Home);
    let t = plan_task(&s, &g, &req, &Termination::new(None, None)).unwrap();
    assert!(t.status.is_solved(), "{:?}", t.status);
    let o = ValidationOptions::from(&s.planner);
    // A gap between segments.
    let mut bad = t.clone();
    bad.segments[1].q[0][0] += 0.3;
    let r = validate_task(&s, &g, &bad, Some(&s.home), Some(&s.home), &o);
    assert!(!r.is_valid());
    assert!(r.to_string().contains("does not start where"), "{r}");
    // A free-motion waypoint inside the counter: the base link's pose pushes the arm there.
    let mut bad = t.clone();
    let far: Vec<f64> = s.robot.tree.limits().iter().map(|(_, hi)| *hi).collect();
    let last = bad.segments.len() - 1;
    bad.segments[last].q.insert(1, far);
    bad.segments[last].rho.insert(1, s.goal.clone());
    bad.segments[last].grasp.insert(1, None);
    let r = validate_task(&s, &g, &bad, Some(&s.home), Some(&s.home), &o);
    assert!(
        !r.is_valid(),
        "a detour through the joint limits' corner should collide or break limits"
    );
    // Not ending at the end configuration.
    let r = validate_task(
        &s,
        &g,
        &t,
        Some(&s.home),
        Some(
            &s.start
                .iter()
                .map(|_| 0.1)
                .chain(std::iter::repeat(0.1))
                .take(s.robot.dof())
                .collect::<Vec<_>>(),
        ),
        &o,
    );
    assert!(r.to_string().contains("end configuration"), "{r}");
}

#[test]
fn bad_start_and_end_configurations_are_errors_or_reasons() {
    let (s, g) = scene("manus-door");
    let term = Termination::new(None, None);
    // Wrong length: an error naming it.
    let e = plan_task(&s, &g, &request(&s, vec![0.0; 3], End::Home), &term).unwrap_err();
    assert!(e.to_string().contains("start configuration"), "{e}");
    let mut req = request(&s, s.home.clone(), End::At(vec![0.0; 2]));
    let e = plan_task(&s, &g, &req, &term).unwrap_err();
    assert!(e.to_string().contains("end configuration"), "{e}");
    // A start in collision: a status naming the pair.
    let mut rng = Pcg64Mcg::seed_from_u64(3);
    let mut cd = s.world.data();
    let hit = loop {
        let q = random_q(&s.robot, &mut rng);
        if s.world.in_collision(&s.base_pose, &q, &s.start, &mut cd) {
            break q;
        }
    };
    req = request(&s, hit, End::Stay);
    let t = plan_task(&s, &g, &req, &term).unwrap();
    assert!(!t.status.is_solved());
    assert!(
        t.status.reason().contains("collides"),
        "{}",
        t.status.reason()
    );
    // Settings out of range.
    let mut req = request(&s, s.home.clone(), End::Stay);
    req.settings.approach_step = 0.0;
    let e = plan_task(&s, &g, &req, &term).unwrap_err();
    assert!(e.to_string().contains("approach_step"), "{e}");
}

#[test]
fn every_scene_gives_a_timed_trajectory_that_keeps_every_limit() {
    use cage::planning::{TrajectorySettings, time_task, validate_trajectory};
    let mut lines = Vec::new();
    for name in SCENES {
        let (s, g) = scene(name);
        let req = request(&s, s.home.clone(), End::Stay);
        let t = plan_task(&s, &g, &req, &Termination::new(None, None)).unwrap();
        assert!(t.status.is_solved(), "{name}: {:?}", t.status);
        let settings = TrajectorySettings::default();
        let traj = time_task(&s, &t, &settings).unwrap();
        let r = validate_trajectory(&s, &traj, &t.base, Some(&s.home));
        assert!(r.is_valid(), "{name}: {r}");
        // Ends where the task ends, at rest.
        let last = traj.samples.last().unwrap();
        let end = t.segments.last().unwrap().q.last().unwrap();
        for (a, b) in last.q.iter().zip(end) {
            assert!((a - b).abs() < 1e-9, "{name}: {a} vs {b}");
        }
        assert!(
            last.qd.iter().all(|v| v.abs() < 1e-6),
            "{name}: not at rest"
        );
        // The object moves only while caging, within its speed limit.
        for w in traj.samples.windows(2) {
            if w[1].kind != cage::planning::SegmentKind::Caging {
                assert_eq!(
                    w[0].rho, w[1].rho,
                    "{name}: the object moves off the handle"
                );
            }
            let dt = w[1].t - w[0].t;
            for (a, b) in w[0].rho.iter().zip(&w[1].rho) {
                assert!(
                    (a - b).abs() <= settings.object_speed * dt * 1.001 + 1e-12,
                    "{name}"
                );
            }
        }
        // Round trip through the file.
        let back = cage::planning::Trajectory::from_json(&traj.to_json(), "x").unwrap();
        assert_eq!(back, traj);
        let scales: Vec<String> = traj
            .segments
            .iter()
            .map(|s| format!("{:.2}", s.2))
            .collect();
        lines.push(format!(
            "{name}: {:.2} s, {} samples; time scaling per segment {:?}",
            traj.duration(),
            traj.samples.len(),
            scales
        ));
    }
    println!("{}", lines.join("\n"));
    // A limit of zero: an error naming it.
    let (s, g) = scene("panda-drawer");
    let t = plan_task(
        &s,
        &g,
        &request(&s, s.home.clone(), End::Stay),
        &Termination::new(None, None),
    )
    .unwrap();
    let bad = TrajectorySettings {
        acceleration: 0.0,
        ..TrajectorySettings::default()
    };
    let e = time_task(&s, &t, &bad).unwrap_err().to_string();
    assert!(e.contains("acceleration"), "{e}");
}

/// A joint that turns back at a waypoint on its limit: the spline through the waypoints passes
/// the limit between them (by up to a milliradian at the default densification), and the
/// timed trajectory must still keep every position within the limits.
#[test]
fn a_joint_turning_back_at_its_limit_stays_within_it() {
    use cage::planning::{SegmentKind, TrajectorySettings, time_task, validate_trajectory};
    let (s, g) = scene("panda-drawer");
    let mut t = plan_task(
        &s,
        &g,
        &request(&s, s.home.clone(), End::Stay),
        &Termination::new(None, None),
    )
    .unwrap();
    // One free motion: the last joint up to its upper limit, then the joint before it on
    // while the last stays there. At the corner the spline swings past the limit.
    let j = s.robot.dof() - 1;
    let upper = s.robot.tree.active[j].upper;
    let mut out = s.home.clone();
    out[j] = upper;
    let mut on = out.clone();
    on[j - 1] += 0.5;
    let free = t
        .segments
        .iter()
        .position(|x| x.kind != SegmentKind::Caging)
        .unwrap();
    let mut seg = t.segments[free].clone();
    seg.q = vec![s.home.clone(), out, on];
    seg.rho = vec![seg.rho[0].clone(); 3];
    seg.grasp = vec![None; 3];
    t.segments = vec![seg];
    let traj = time_task(&s, &t, &TrajectorySettings::default()).unwrap();
    let top = traj.samples.iter().map(|x| x.q[j]).fold(f64::MIN, f64::max);
    assert!(
        (top - upper).abs() < 1e-6,
        "the joint turns at {top}, not at {upper}"
    );
    let r = validate_trajectory(&s, &traj, &t.base, Some(&s.home));
    assert!(r.is_valid(), "{r}");
}

/// A task re-planned after the approach starts with the hand closed around the handle (where
/// a task from home first cages it): the hand opens and backs off first (`open_hand` and
/// `retreat` segments; only the retreat for a hand that approaches at its preshape), and the
/// whole task still validates.
#[test]
fn a_start_with_the_hand_on_the_handle_backs_off_first() {
    for name in SCENES {
        let (s, g) = scene(name);
        let first = plan_task(
            &s,
            &g,
            &request(&s, s.home.clone(), End::Stay),
            &Termination::new(None, None),
        )
        .unwrap();
        assert!(first.status.is_solved(), "{name}: {:?}", first.status);
        let caging = first
            .segments
            .iter()
            .find(|x| x.kind == SegmentKind::Caging)
            .expect("a caging segment");
        let q0 = caging.q[0].clone();
        let req = request(&s, q0.clone(), End::Stay);
        let t = plan_task(&s, &g, &req, &Termination::new(None, None)).unwrap();
        assert!(t.status.is_solved(), "{name}: {:?}", t.status);
        let expected = if s.hand.opens() {
            SegmentKind::OpenHand
        } else {
            SegmentKind::Retreat
        };
        assert_eq!(t.segments[0].kind, expected, "{name}");
        let r = validate_task(
            &s,
            &g,
            &t,
            Some(&q0),
            None,
            &ValidationOptions::from(&s.planner),
        );
        assert!(r.is_valid(), "{name}: {r}");
    }
}

/// The open hand as each bundled hand's joint limits decide it (no `open_preshape` given):
/// the Panda's fingers at their upper limit, the Manus's and the Puma's claws at their
/// lower, the Barrett's fingers straight (lower) and its spread where the preshape has it.
#[test]
fn each_hand_opens_to_the_limit_that_moves_its_fingers_away_from_the_approach_axis() {
    use cage::hand::{Hand, OpenFrom};
    use std::collections::HashMap;
    type Want<'a> = &'a [(&'a str, f64, OpenFrom)];
    let cases: [(&str, Want); 4] = [
        (
            "panda-drawer",
            &[("panda_finger_joint1", 0.04, OpenFrom::Upper)],
        ),
        (
            "manus-door",
            &[(
                "manus_finger_left_joint",
                -std::f64::consts::FRAC_PI_4,
                OpenFrom::Lower,
            )],
        ),
        (
            "puma-cupboard",
            &[(
                "claw_finger_left_joint",
                -std::f64::consts::FRAC_PI_4,
                OpenFrom::Lower,
            )],
        ),
        (
            "wam-easy",
            &[
                ("bh_spread1", std::f64::consts::PI, OpenFrom::Kept),
                ("bh_finger1_joint", 0.0, OpenFrom::Lower),
                ("bh_finger3_joint", 0.0, OpenFrom::Lower),
            ],
        ),
    ];
    for (name, want) in cases {
        let (s, _) = scene(name);
        let hand = Hand::new(&s.robot, &HashMap::new(), "open_preshape").unwrap();
        for (joint, value, from) in want {
            let k = hand.joints.iter().position(|j| j == joint).unwrap();
            assert!(
                (hand.open[k] - value).abs() < 1e-9,
                "{name} {joint}: {}",
                hand.open[k]
            );
            assert_eq!(hand.open_from[k], *from, "{name} {joint}");
        }
    }
    // Mimic joints follow their leaders, and are not hand joints of their own.
    let (s, _) = scene("wam-easy");
    assert!(!s.hand.joints.iter().any(|j| j.contains("distal")));
}

#[test]
fn a_bad_open_hand_is_an_error_naming_the_field_and_the_value() {
    use cage::hand::Hand;
    use std::collections::HashMap;
    let (s, _) = scene("panda-drawer");
    let bad = |k: &str, v: f64| {
        let m: HashMap<String, f64> = [(k.to_string(), v)].into_iter().collect();
        Hand::new(&s.robot, &m, "[robot] open_preshape")
            .unwrap_err()
            .to_string()
    };
    let e = bad("panda_finger_joint1", 0.09);
    assert!(
        e.contains("open_preshape.panda_finger_joint1") && e.contains("0.09"),
        "{e}"
    );
    let e = bad("panda_joint2", 0.0);
    assert!(e.contains("planned"), "{e}");
    let e = bad("panda_finger_joint2", 0.01);
    assert!(e.contains("mimics"), "{e}");
    let e = bad("no_such_joint", 0.0);
    assert!(e.contains("no_such_joint"), "{e}");
    // The same through a scene file: the file, the section and the value are named.
    let text = std::fs::read_to_string(common::scene_path("panda-drawer"))
        .unwrap()
        .replace(
            "[robot]\n",
            "[robot]\nopen_preshape = { panda_finger_joint1 = 0.5 }\n",
        );
    let e = cage::scene::Scene::from_toml(
        &text,
        common::scene_path("panda-drawer"),
        &Default::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("panda-drawer") && e.contains("open_preshape") && e.contains("0.5"),
        "{e}"
    );
}

/// A trajectory tampered with is refused, naming the sample: a finger closed into the handle
/// on the approach, a repeated time stamp, an approach sample with the caging preshape.
#[test]
fn a_tampered_hand_or_clock_fails_the_trajectory_validator() {
    use cage::planning::{TrajectorySettings, time_task, validate_trajectory};
    let (s, g) = scene("panda-drawer");
    assert!(s.hand.opens());
    let req = request(&s, s.home.clone(), End::Home);
    let t = plan_task(&s, &g, &req, &Termination::new(None, None)).unwrap();
    assert!(t.status.is_solved(), "{:?}", t.status);
    let traj = time_task(&s, &t, &TrajectorySettings::default()).unwrap();
    assert!(validate_trajectory(&s, &traj, &t.base, Some(&s.home)).is_valid());
    // Time strictly increases.
    assert!(traj.samples.windows(2).all(|w| w[1].t > w[0].t));
    let at = |kind: SegmentKind| traj.samples.iter().position(|x| x.kind == kind).unwrap();
    // A repeated time stamp.
    let mut bad = traj.clone();
    let i = at(SegmentKind::Caging) + 3;
    bad.samples[i].t = bad.samples[i - 1].t;
    let r = validate_trajectory(&s, &bad, &t.base, Some(&s.home));
    assert!(
        r.failures
            .iter()
            .any(|f| f.step == i && f.detail.contains("strictly")),
        "{r}"
    );
    // An approach sample at the caging preshape.
    let mut bad = traj.clone();
    let i = at(SegmentKind::Approach) + 2;
    bad.samples[i].hand = 0.0;
    let r = validate_trajectory(&s, &bad, &t.base, Some(&s.home));
    assert!(
        r.failures
            .iter()
            .any(|f| f.step == i && f.detail.contains("preshape")),
        "{r}"
    );
    // The fingers closing too early: the hand at the preshape a few samples before the grasp
    // on the close_hand motion, moved at once (a jump) from where it was.
    let mut bad = traj.clone();
    let i = at(SegmentKind::CloseHand) + 1;
    bad.samples[i].hand = 0.0;
    let r = validate_trajectory(&s, &bad, &t.base, Some(&s.home));
    assert!(
        r.failures
            .iter()
            .any(|f| f.step == i && f.detail.contains("hand joint")),
        "{r}"
    );
    // The task validator likewise: an approach waypoint with the preshape, a hand segment
    // whose arm moves.
    let mut bad = t.clone();
    let k = bad
        .segments
        .iter()
        .position(|x| x.kind == SegmentKind::Approach)
        .unwrap();
    let n = bad.segments[k].hand.len();
    bad.segments[k].hand = vec![0.0; n];
    let o = ValidationOptions::from(&s.planner);
    let r = validate_task(&s, &g, &bad, Some(&s.home), Some(&s.home), &o);
    assert!(r.to_string().contains("preshape"), "{r}");
    let mut bad = t.clone();
    let k = bad
        .segments
        .iter()
        .position(|x| x.kind == SegmentKind::CloseHand)
        .unwrap();
    bad.segments[k].q[1][0] += 0.05;
    let r = validate_task(&s, &g, &bad, Some(&s.home), Some(&s.home), &o);
    assert!(r.to_string().contains("moves while the hand"), "{r}");
    // The gripper commands: open at the start, then one per hand motion.
    let cmds = traj.gripper();
    let motions = t.segments.iter().filter(|x| x.kind.moves_hand()).count();
    assert_eq!(cmds.len(), motions + 1, "{cmds:?}");
    assert!(cmds.windows(2).all(|w| w[1].t > w[0].t), "{cmds:?}");
}

/// A hand shape that passes through the handle is refused by the task validator: the
/// `close_hand` motion's shapes checked against the object.
#[test]
fn a_hand_that_closes_through_the_handle_fails_the_task_validator() {
    let (s, g) = scene("manus-door");
    assert!(s.hand.opens());
    let req = request(&s, s.home.clone(), End::Stay);
    let t = plan_task(&s, &g, &req, &Termination::new(None, None)).unwrap();
    assert!(t.status.is_solved(), "{:?}", t.status);
    let o = ValidationOptions::from(&s.planner);
    assert!(validate_task(&s, &g, &t, Some(&s.home), None, &o).is_valid());
    // Close the hand one approach step early, 1 cm before the grasp: the approach's
    // second-to-last waypoint with the closing motion there. The preshape hand at that
    // pose passes through the handle (the reason the hand opens at all).
    let mut bad = t.clone();
    let a = bad
        .segments
        .iter()
        .position(|x| x.kind == SegmentKind::Approach)
        .unwrap();
    let c = a + 1;
    assert_eq!(bad.segments[c].kind, SegmentKind::CloseHand);
    let n = bad.segments[a].q.len();
    let early = bad.segments[a].q[n - 3].clone();
    for q in bad.segments[c].q.iter_mut() {
        *q = early.clone();
    }
    bad.segments[a].q.truncate(n - 2);
    bad.segments[a].rho.truncate(n - 2);
    bad.segments[a].grasp.truncate(n - 2);
    bad.segments[a].hand.truncate(n - 2);
    let r = validate_task(&s, &g, &bad, Some(&s.home), None, &o);
    assert!(
        r.failures
            .iter()
            .any(|f| f.detail.contains("CloseHand") && f.detail.contains("touches")),
        "{r}"
    );
}

/// The ROS 2 export: a FollowJointTrajectory goal per controller (arm, hand) whose layout
/// is the message definition's (one position, velocity and acceleration per joint per
/// point, `time_from_start` strictly increasing), read back equal, the arm's points the
/// trajectory's samples.
#[test]
fn the_ros2_export_is_a_follow_joint_trajectory_goal_per_controller() {
    use cage::planning::{Ros2Goal, TrajectorySettings, save_ros2, time_task};
    let (s, g) = scene("puma-cupboard");
    let req = request(&s, s.home.clone(), End::Home);
    let t = plan_task(&s, &g, &req, &Termination::new(None, None)).unwrap();
    assert!(t.status.is_solved(), "{:?}", t.status);
    let traj = time_task(&s, &t, &TrajectorySettings::default()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("traj.yaml");
    let written = save_ros2(&traj, &path).unwrap();
    assert_eq!(written.len(), 2, "{written:?}");
    let arm = Ros2Goal::from_yaml(&std::fs::read_to_string(&written[0]).unwrap(), "arm").unwrap();
    assert_eq!(arm, Ros2Goal::arm(&traj));
    let tr = &arm.trajectory;
    assert_eq!(tr.joint_names, traj.joint_names);
    assert_eq!(tr.points.len(), traj.samples.len());
    for (p, x) in tr.points.iter().zip(&traj.samples) {
        assert_eq!(p.positions.len(), 6);
        assert_eq!(p.velocities.len(), 6);
        assert_eq!(p.accelerations.len(), 6);
        assert!((p.time_from_start.nanos() as f64 * 1e-9 - x.t).abs() < 1e-9);
    }
    assert!(
        tr.points
            .windows(2)
            .all(|w| w[1].time_from_start.nanos() > w[0].time_from_start.nanos())
    );
    let hand = Ros2Goal::from_yaml(&std::fs::read_to_string(&written[1]).unwrap(), "hand").unwrap();
    assert_eq!(hand.trajectory.joint_names, s.hand.joints);
    // Open at the start, the preshape while caging: both shapes appear.
    let first = hand.trajectory.points[0].positions[0];
    assert!((first - s.hand.open[0]).abs() < 1e-12);
    assert!(
        hand.trajectory
            .points
            .iter()
            .any(|p| (p.positions[0] - s.hand.preshape[0]).abs() < 1e-12)
    );
    // A tampered goal is refused: a repeated time, a point short of a joint.
    let mut bad = arm.clone();
    bad.trajectory.points[5].time_from_start = bad.trajectory.points[4].time_from_start;
    assert!(bad.check().unwrap_err().contains("point 5"));
    let mut bad = arm.clone();
    bad.trajectory.points[2].velocities.pop();
    assert!(bad.check().unwrap_err().contains("velocities"));
}
