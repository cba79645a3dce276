//! Physics execution: every bundled scene's discrete and randomized plans, played from their
//! pre-grasp pose on a torque-limited arm against a damped door, really open it; the same
//! plan from a base 10 cm farther from the handle does not; outcomes are deterministic (the
//! base-error study on 1 and 2 threads too); bad input is refused before anything moves.
mod common;

use cage::experiment::{ExperimentOptions, SimulateOptions, Summary};
use cage::grasp::{GraspSet, NoProgress};
use cage::planning::{
    Plan, PlanRequest, PlannerKind, TaskSettings, Termination, Trajectory, plan, smooth,
};
use cage::scene::Scene;
use cage::sim::study::{StudySettings, Subject, base_error};
use cage::sim::{SimOutcome, SimSettings, plan_trajectory, simulate};
use cage::{Pose, Real};
use common::{SCENES, scene_and_grasps};

fn planned(s: &Scene, g: &GraspSet, kind: PlannerKind) -> Plan {
    let req = PlanRequest::new(kind, &s.planner);
    let p = plan(s, g, &req, &Termination::new(None, None)).unwrap();
    assert!(p.status.is_solved(), "{}: {}", s.name, p.status.reason());
    smooth(s, g, &p, &req).unwrap().0
}

fn trajectory(s: &Scene, g: &GraspSet, p: &Plan) -> Trajectory {
    plan_trajectory(s, g, p, &s.planner, &TaskSettings::default(), &s.limits).unwrap()
}

/// The outcome without its wall-clock time.
fn comparable(mut o: SimOutcome) -> SimOutcome {
    o.seconds = 0.0;
    o
}

#[test]
fn every_bundled_plan_opens_its_object_in_physics() {
    let mut failures = Vec::new();
    for name in SCENES {
        let (s, g) = scene_and_grasps(name);
        for kind in [PlannerKind::Discrete, PlannerKind::Randomized] {
            let p = planned(&s, &g, kind);
            let t = trajectory(&s, &g, &p);
            let o = simulate(&s, &t, &p.base, &s.sim).unwrap();
            // The object really moved with the hand: it ends at the goal and followed the
            // plan on the way (not only at the end).
            let lag_ok = o.peaks.max_lag.iter().all(|&l| l < 0.25);
            if !o.success || !lag_ok {
                failures.push(format!(
                    "{name} {kind}: {} (lag {:?})",
                    o.reason, o.peaks.max_lag
                ));
            }
            assert!(o.steps > 100 && o.duration > t.duration());
            assert_eq!(o.trace.t.len(), o.trace.rho.len());
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

/// The true base moved 10 cm horizontally away from the handle (at the task's start).
fn farther(s: &Scene, base: &Pose, by: Real) -> Pose {
    let mut data = s.object.data();
    let handle = s.object.task_frame(&s.start, &mut data).translation.vector;
    let b = base.translation.vector;
    let mut away = b - handle;
    away.z = 0.0;
    let away = away.normalize() * by;
    nalgebra::Translation3::from(away) * base
}

#[test]
fn a_base_ten_cm_farther_from_the_handle_does_not_open_it() {
    for name in SCENES {
        let (s, g) = scene_and_grasps(name);
        let p = planned(&s, &g, PlannerKind::Discrete);
        let t = trajectory(&s, &g, &p);
        let o = simulate(&s, &t, &farther(&s, &p.base, 0.10), &s.sim).unwrap();
        assert!(!o.success, "{name}: succeeded 10 cm off: {}", o.reason);
        // ... while 0 cm succeeds (the control is the displacement, not the plan).
        let ok = simulate(&s, &t, &farther(&s, &p.base, 0.0), &s.sim).unwrap();
        assert!(ok.success, "{name}: {}", ok.reason);
    }
}

#[test]
fn outcomes_are_deterministic_on_one_and_two_threads() {
    let (s, g) = scene_and_grasps("panda-drawer");
    let p = planned(&s, &g, PlannerKind::Discrete);
    let t = trajectory(&s, &g, &p);
    let a = comparable(simulate(&s, &t, &p.base, &s.sim).unwrap());
    let b = comparable(simulate(&s, &t, &p.base, &s.sim).unwrap());
    assert_eq!(a, b);
    let subject = Subject {
        problem: &s,
        grasps: &g,
        plan: &p,
        trajectory: &t,
        planner: &s.planner,
        task: &TaskSettings::default(),
        limits: &s.limits,
        sim: &s.sim,
    };
    let st = StudySettings {
        draws: 10,
        closed_loop: true,
        noise: [0.003, 0.003],
        ladder_xy: vec![0.02, 0.1],
        ladder_yaw: vec![0.05],
        ..StudySettings::default()
    };
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let mut study = pool.install(|| base_error(&subject, &st)).unwrap();
        study.seconds = 0.0;
        study.replan_median = None;
        for tr in study.draws.iter_mut().chain(study.ladder.iter_mut()) {
            tr.replan_seconds = None;
        }
        study.nominal.replan_seconds = None;
        study
    };
    let one = run(1);
    assert_eq!(one, run(2));
    assert!(one.nominal.success);
    assert_eq!(one.bands.iter().map(|b| b.draws).sum::<usize>(), 10);
    assert_eq!(one.ladder.len(), 4 * 2 + 2);
}

#[test]
fn bad_input_is_refused_before_anything_moves() {
    let (s, g) = scene_and_grasps("panda-drawer");
    let p = planned(&s, &g, PlannerKind::Discrete);
    let t = trajectory(&s, &g, &p);
    // A trajectory with a NaN.
    let mut nan = t.clone();
    nan.samples[3].q[2] = Real::NAN;
    let e = simulate(&s, &nan, &p.base, &s.sim).unwrap_err().to_string();
    assert!(e.contains("sample 3") && e.contains("non-finite"), "{e}");
    // Negative damping, a torque limit for a joint the robot does not have, a negative one.
    let bad = SimSettings {
        damping: -1.0,
        ..s.sim.clone()
    };
    let e = simulate(&s, &t, &p.base, &bad).unwrap_err().to_string();
    assert!(e.contains("damping") && e.contains("-1"), "{e}");
    let mut bad = s.sim.clone();
    bad.effort.insert("elbow".into(), 10.0);
    let e = simulate(&s, &t, &p.base, &bad).unwrap_err().to_string();
    assert!(
        e.contains("effort.elbow") && e.contains("no planned joint"),
        "{e}"
    );
    let mut bad = s.sim.clone();
    bad.effort.insert("panda_joint1".into(), -5.0);
    let e = simulate(&s, &t, &p.base, &bad).unwrap_err().to_string();
    assert!(e.contains("effort.panda_joint1"), "{e}");
    // Another robot's plan and trajectory.
    let (wam, wg) = scene_and_grasps("wam-harder");
    let e = plan_trajectory(
        &wam,
        &wg,
        &p,
        &wam.planner,
        &TaskSettings::default(),
        &wam.limits,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("another robot"), "{e}");
    let e = simulate(&wam, &t, &wam.base_pose, &wam.sim)
        .unwrap_err()
        .to_string();
    assert!(e.contains("another robot"), "{e}");
    // The same robot, another scene's geometry: the validator refuses the plan.
    let (easy, eg) = scene_and_grasps("wam-easy");
    let hp = planned(&wam, &wg, PlannerKind::Discrete);
    let e = plan_trajectory(
        &easy,
        &eg,
        &hp,
        &easy.planner,
        &TaskSettings::default(),
        &easy.limits,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("not a valid plan for this scene"), "{e}");
}

#[test]
fn experiments_record_whether_each_solved_plan_executes() {
    let (s, g) = scene_and_grasps("panda-drawer");
    let opts = ExperimentOptions {
        trials: 8,
        planners: vec![PlannerKind::Discrete, PlannerKind::Fixed],
        simulate: Some(SimulateOptions {
            sim: s.sim.clone(),
            limits: s.limits.clone(),
        }),
        ..s.experiment_options(ExperimentOptions::default())
    };
    let recs = cage::experiment::run(
        &s,
        &g,
        &opts,
        &s.planner,
        &Default::default(),
        &|_| Ok(()),
        &NoProgress,
    )
    .unwrap();
    assert!(recs.iter().any(|r| r.solved()));
    for r in &recs {
        assert_eq!(r.executes.is_some(), r.solved(), "{r:?}");
    }
    let summary = Summary::new(&s, &g, &recs);
    let md = summary.to_markdown();
    assert!(md.contains("executes in physics"), "{md}");
    for p in &summary.planners {
        let e = p.executes.expect("simulated");
        assert!(e <= p.successes);
    }
    // Without `simulate` the records carry nothing, and the identity is as before.
    let plain = ExperimentOptions {
        simulate: None,
        ..opts.clone()
    };
    let v = serde_json::to_value(&plain).unwrap();
    assert!(v.get("simulate").is_none());
}

#[test]
fn with_gravity_the_arm_is_compensated_and_still_opens_the_door() {
    let (s, g) = scene_and_grasps("wam-easy");
    let p = planned(&s, &g, PlannerKind::Discrete);
    let t = trajectory(&s, &g, &p);
    let set = SimSettings {
        gravity: true,
        ..s.sim.clone()
    };
    let o = simulate(&s, &t, &p.base, &set).unwrap();
    assert!(o.success, "{}", o.reason);
    assert!(o.peaks.tracking_error < 0.05, "{:?}", o.peaks);
}

/// A staged task written as a user would — open, home, close, home — on WAM easy and the
/// Panda drawer, timed and played with every contact on and the fingers moving: the object
/// ends within 1° (5 mm) of closed, and it opened on the way.
#[test]
fn open_home_close_home_leaves_the_object_closed_in_physics() {
    use cage::planning::{
        End, Stage, Target, TaskRequest, plan_task, time_task, validate_trajectory,
    };
    for name in ["wam-easy", "panda-drawer"] {
        let (s, g) = scene_and_grasps(name);
        let stages = vec![
            Stage::open(s.goal.clone()),
            Stage::move_to(Target::Home),
            Stage::close(s.start.clone()),
            Stage::move_to(Target::Home),
        ];
        let req = TaskRequest {
            plan: PlanRequest::new(PlannerKind::Discrete, &s.planner),
            q_start: Some(s.home.clone()),
            stages,
            end: End::Stay,
            settings: TaskSettings::default(),
        };
        let t = plan_task(&s, &g, &req, &Termination::new(None, None)).unwrap();
        assert!(t.status.is_solved(), "{name}: {:?}", t.status);
        let traj = time_task(&s, &t, &s.limits).unwrap();
        let r = validate_trajectory(&s, &traj, &t.base, Some(&s.home));
        assert!(r.is_valid(), "{name}: {r}");
        let o = simulate(&s, &traj, &t.base, &s.sim).unwrap();
        let tol = if s.object.tree.active[0].kind == cage::model::JointKind::Prismatic {
            0.005
        } else {
            1f64.to_radians()
        };
        assert!(
            (o.final_rho[0] - s.start[0]).abs() < tol,
            "{name}: ends at {:?} ({})",
            o.final_rho,
            o.reason
        );
        let opened = o.trace.rho.iter().map(|r| r[0]).fold(f64::MIN, f64::max);
        assert!(
            (opened - s.goal[0]).abs() < 5f64.to_radians(),
            "{name}: opened only to {opened}"
        );
    }
}
