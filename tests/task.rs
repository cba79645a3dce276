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
