//! Inverse kinematics on random reachable poses (FK of random in-limit configurations),
//! seeded at the middle of the joint ranges, cycling through 1,000 fixed poses.
//! Run: `cargo bench --bench ik`. Success rates are printed before each bench.

use std::hint::black_box;
use std::path::PathBuf;
use std::sync::Arc;

use cage::Pose;
use cage::ik::{Ik, IkOptions, IkSolver, IkWorkspace, Solutions, SolverKind};
use cage::model::RobotModel;
use cage::scene::{Scene, SceneOptions};
use criterion::{Criterion, criterion_group, criterion_main};
use rand::{Rng, SeedableRng};

fn robot(name: &str) -> Arc<RobotModel> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("assets/scenes")
        .join(format!("{name}.toml"));
    Scene::load(p, &SceneOptions::default())
        .unwrap()
        .robot
        .clone()
}

fn targets(m: &RobotModel, n: usize) -> Vec<Pose> {
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(42);
    let mut d = m.data();
    (0..n)
        .map(|_| {
            let q: Vec<f64> = m
                .tree
                .limits()
                .iter()
                .map(|(l, h)| rng.random_range(*l..=*h))
                .collect();
            m.forward_kinematics(&q, &Pose::identity(), &mut d)
        })
        .collect()
}

fn ik(c: &mut Criterion) {
    for (scene, label, kind) in [
        ("panda-drawer", "panda7_numeric", SolverKind::Numeric),
        ("wam-easy", "wam7_numeric", SolverKind::Numeric),
        ("puma-cupboard", "puma6_numeric", SolverKind::Numeric),
        ("manus-door", "manus6_numeric", SolverKind::Numeric),
        ("puma-cupboard", "puma6_analytic", SolverKind::Analytic),
        ("manus-door", "manus6_analytic", SolverKind::Analytic),
        ("wam-easy", "wam7_analytic", SolverKind::Analytic),
    ] {
        let m = robot(scene);
        let solver = Ik::new(
            m.clone(),
            &IkOptions {
                solver: kind,
                ..Default::default()
            },
        )
        .unwrap();
        let ts = targets(&m, 1000);
        let mid: Vec<f64> = m.tree.limits().iter().map(|(l, h)| (l + h) / 2.0).collect();
        let mut ws = IkWorkspace::new(&m);
        let mut out = vec![0.0; m.dof()];
        let ok = ts
            .iter()
            .filter(|t| {
                solver
                    .solve_near(t, &mid, &mut ws, &mut |_| true, &mut out)
                    .solved
            })
            .count();
        eprintln!("ik_near/{label}: {ok}/1000 solved");
        let mut i = 0;
        c.bench_function(&format!("ik_near/{label}"), |b| {
            b.iter(|| {
                i = (i + 1) % ts.len();
                black_box(
                    solver
                        .solve_near(&ts[i], &mid, &mut ws, &mut |_| true, &mut out)
                        .solved,
                )
            })
        });
        if kind == SolverKind::Analytic && m.dof() == 6 {
            let mut sols = Solutions::new(6);
            let mut j = 0;
            c.bench_function(&format!("ik_all/{label}"), |b| {
                b.iter(|| {
                    j = (j + 1) % ts.len();
                    black_box(
                        solver
                            .solve_all(&ts[j], &mut ws, &mut |_| true, &mut sols)
                            .solutions,
                    )
                })
            });
        }
    }
}

criterion_group!(benches, ik);
criterion_main!(benches);
