//! Planning time per planner per scene at the nominal base, seed 0, one thread (the
//! regression benches of planning). Run: `cargo bench --bench planners`; one scene:
//! `cargo bench --bench planners -- manus-door`.
//!
//! `plan/SCENE/PLANNER` plans again and again on one scene, whose self-collision maps
//! (shared by the world's clones) keep what earlier plans taught them: a warm plan.
//! `plan/SCENE/PLANNER/cold` forgets them before each plan: a first plan.

use std::hint::black_box;
use std::time::Duration;

use cage::planning::{PlanRequest, PlannerKind, Termination, plan};
use criterion::{BatchSize, Criterion, criterion_group, criterion_main};

#[path = "../tests/common.rs"]
mod common;
use common::{SCENES, scene_and_grasps};

fn planners(c: &mut Criterion) {
    let mut group = c.benchmark_group("plan");
    group
        .sample_size(20)
        .measurement_time(Duration::from_secs(4))
        .warm_up_time(Duration::from_millis(500));
    for name in SCENES {
        let (s, g) = scene_and_grasps(name);
        for kind in PlannerKind::ALL {
            let req = PlanRequest::new(kind, &s.planner);
            // What the bench measures: print it once, so a regression in outcome shows too.
            let first = plan(&s, &g, &req, &Termination::new(None, None)).unwrap();
            eprintln!(
                "{name}/{kind}: {:?}, {} steps, {} expansions, {} IK calls, {} collision checks",
                first.status.is_solved(),
                first.steps.len(),
                first.stats.expansions,
                first.stats.ik_calls,
                first.stats.collision_checks
            );
            group.bench_function(format!("{name}/{kind}"), |b| {
                b.iter(|| black_box(plan(&s, &g, &req, &Termination::new(None, None)).unwrap()))
            });
            // The same plan on a world that has learned nothing (its self-collision maps
            // forgotten before each plan, untimed): what a first plan costs.
            group.bench_function(format!("{name}/{kind}/cold"), |b| {
                b.iter_batched(
                    || s.world.forget_learned(),
                    |()| black_box(plan(&s, &g, &req, &Termination::new(None, None)).unwrap()),
                    BatchSize::PerIteration,
                )
            });
        }
    }
    group.finish();
}

criterion_group!(benches, planners);
criterion_main!(benches);
