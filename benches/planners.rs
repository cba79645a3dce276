//! Planning time per planner per scene at the nominal base, seed 0, one thread (the
//! regression benches of planning). Run: `cargo bench --bench planners`; one scene:
//! `cargo bench --bench planners -- manus-door`.

use std::hint::black_box;
use std::path::PathBuf;
use std::time::Duration;

use cage::grasp::GraspSet;
use cage::planning::{PlanRequest, PlannerKind, Termination, plan};
use cage::scene::{Scene, SceneOptions};
use criterion::{Criterion, criterion_group, criterion_main};

const SCENES: [&str; 5] = [
    "wam-easy",
    "wam-harder",
    "puma-cupboard",
    "manus-door",
    "panda-drawer",
];

fn planners(c: &mut Criterion) {
    let mut group = c.benchmark_group("plan");
    group
        .sample_size(20)
        .measurement_time(Duration::from_secs(4))
        .warm_up_time(Duration::from_millis(500));
    for name in SCENES {
        let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("assets/scenes")
            .join(format!("{name}.toml"));
        let s = Scene::load(p, &SceneOptions::default()).unwrap();
        let g = GraspSet::load(&s, &s.grasp_cache_path().unwrap()).unwrap();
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
        }
    }
    group.finish();
}

criterion_group!(benches, planners);
criterion_main!(benches);
