//! Physics execution at each scene's nominal base, one thread: the discrete plan (smoothed,
//! with its approach) simulated to the end, and one physics step. Run:
//! `cargo bench --bench sim`.

use std::hint::black_box;
use std::time::Duration;

use cage::planning::{PlanRequest, PlannerKind, TaskSettings, Termination, plan, smooth};
use cage::sim::{Engine, plan_trajectory, simulate};
use criterion::{Criterion, criterion_group, criterion_main};

#[path = "../tests/common.rs"]
mod common;
use common::{SCENES, scene_and_grasps};

fn sim(c: &mut Criterion) {
    let mut group = c.benchmark_group("sim");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(4))
        .warm_up_time(Duration::from_millis(500));
    for name in SCENES {
        let (s, g) = scene_and_grasps(name);
        let req = PlanRequest::new(PlannerKind::Discrete, &s.planner);
        let raw = plan(&s, &g, &req, &Termination::new(None, None)).unwrap();
        let p = smooth(&s, &g, &raw, &req).unwrap().0;
        let t =
            plan_trajectory(&s, &g, &p, &s.planner, &TaskSettings::default(), &s.limits).unwrap();
        group.bench_function(
            format!("plan/{name}/discrete/{}steps", p.steps.len()),
            |b| b.iter(|| black_box(simulate(&s, &t, &p.base, &s.sim).unwrap())),
        );
        let first = &t.samples[0];
        let mut e = Engine::new(&s, &p.base, &first.q, &first.rho, &s.sim).unwrap();
        let zero = vec![0.0; first.q.len()];
        group.bench_function(format!("step/{name}"), |b| {
            b.iter(|| black_box(e.step(&first.q, &zero)))
        });
    }
    group.finish();
}

criterion_group!(benches, sim);
criterion_main!(benches);
