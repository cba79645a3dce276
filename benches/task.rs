//! The whole task's pieces at each scene's nominal base, one thread: smoothing a randomized
//! plan, one free motion (home to the approach's pre-grasp configuration), and the whole
//! task from home back to home (or to a configuration free at the goal); the time
//! parameterization of a 200-waypoint 7-joint path; the paper's Fig. 8 task (every stage)
//! and its timing. Run:
//! `cargo bench --bench task`.

use std::hint::black_box;
use std::time::Duration;

use cage::planning::{
    End, MotionSettings, PlanRequest, PlannerKind, SegmentKind, TaskRequest, TaskSettings,
    Termination, plan, plan_motion, plan_task, smooth,
};
use cage::rng::{Stream, stream};
use criterion::{Criterion, criterion_group, criterion_main};

#[path = "../tests/common.rs"]
mod common;
use common::{SCENES, scene_and_grasps};

fn task(c: &mut Criterion) {
    let mut group = c.benchmark_group("task");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(4))
        .warm_up_time(Duration::from_millis(500));
    for name in SCENES {
        let (s, g) = scene_and_grasps(name);
        let term = Termination::new(None, None);
        let req = PlanRequest::new(PlannerKind::Randomized, &s.planner);
        let raw = plan(&s, &g, &req, &term).unwrap();
        group.bench_function(format!("smooth/{name}/randomized"), |b| {
            b.iter(|| black_box(smooth(&s, &g, &raw, &req).unwrap()))
        });
        let mut cd = s.world.data();
        let end = if s
            .world
            .in_collision(&s.base_pose, &s.home, &s.goal, &mut cd)
        {
            End::Stay
        } else {
            End::Home
        };
        let treq = TaskRequest {
            plan: PlanRequest::new(PlannerKind::Discrete, &s.planner),
            q_start: Some(s.home.clone()),
            stages: Vec::new(),
            end,
            settings: TaskSettings::default(),
        };
        let t = plan_task(&s, &g, &treq, &term).unwrap();
        assert!(t.status.is_solved(), "{name}: {:?}", t.status);
        let pre = t
            .segments
            .iter()
            .find(|sg| sg.kind == SegmentKind::Approach)
            .map(|sg| sg.q[0].clone())
            .unwrap();
        group.bench_function(format!("motion/{name}/home-to-pregrasp"), |b| {
            b.iter(|| {
                black_box(
                    plan_motion(
                        &s,
                        &s.base_pose,
                        &s.start,
                        &s.home,
                        &pre,
                        &MotionSettings::default(),
                        &mut stream(0, Stream::Motion { segment: 0 }),
                        &term,
                    )
                    .unwrap(),
                )
            })
        });
        group.bench_function(format!("whole/{name}"), |b| {
            b.iter(|| black_box(plan_task(&s, &g, &treq, &term).unwrap()))
        });
    }
    group.finish();
}

/// The paper's Fig. 8 (`wam-cabinet-cup`): every stage planned (the whole task), and its
/// time parameterization.
fn stages(c: &mut Criterion) {
    use cage::planning::time_task;
    let s = cage::scene::Scene::load(common::scene_path("wam-cabinet-cup"), &Default::default())
        .unwrap();
    let g = cage::grasp::GraspSet::load(&s, &s.grasp_cache_path().unwrap()).unwrap();
    let term = Termination::new(None, None);
    let req = TaskRequest {
        plan: PlanRequest::new(s.planner.planner, &s.planner),
        q_start: Some(s.home.clone()),
        stages: s.stages.clone(),
        end: End::Stay,
        settings: TaskSettings::default(),
    };
    let t = plan_task(&s, &g, &req, &term).unwrap();
    assert!(t.status.is_solved(), "{:?}", t.status);
    let mut group = c.benchmark_group("stages");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(8))
        .warm_up_time(Duration::from_millis(500));
    group.bench_function("whole/wam-cabinet-cup", |b| {
        b.iter(|| black_box(plan_task(&s, &g, &req, &term).unwrap()))
    });
    // The stages without their caging plans' search: each caging stage's plan alone.
    for (k, to) in [(0usize, s.goal.clone()), (3, s.start.clone())] {
        let from = if k == 0 {
            s.start.clone()
        } else {
            s.goal.clone()
        };
        let p = s.with_task(from, to).unwrap();
        let preq = PlanRequest::new(s.planner.planner, &s.planner);
        group.bench_function(format!("caging/wam-cabinet-cup/stage-{k}"), |b| {
            b.iter(|| black_box(plan(&p, &g, &preq, &term).unwrap()))
        });
    }
    group.bench_function("timing/wam-cabinet-cup", |b| {
        b.iter(|| black_box(time_task(&s, &t, &s.limits).unwrap()))
    });
    group.finish();
}

fn timing(c: &mut Criterion) {
    use cage::planning::{Limits, Spline, parameterize};
    use rand::{Rng, SeedableRng};
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(2);
    let mut q = vec![vec![0.0; 7]];
    for _ in 1..200 {
        let last = q.last().unwrap().clone();
        q.push(
            last.iter()
                .map(|v| v + rng.random_range(-0.3..0.3))
                .collect(),
        );
    }
    let path = Spline::new(&q, None).unwrap();
    let limits = Limits {
        velocity: vec![1.5; 7],
        acceleration: vec![3.0; 7],
    };
    let mut group = c.benchmark_group("timing");
    group.sample_size(20);
    for intervals in [200, 400] {
        group.bench_function(
            format!("topp-ra/200-waypoints/{intervals}-intervals"),
            |b| b.iter(|| black_box(parameterize(&path, &limits, intervals).unwrap())),
        );
    }
    group.finish();
}

criterion_group!(benches, task, stages, timing);
criterion_main!(benches);
