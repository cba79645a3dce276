//! The cage test on the WAM cabinet handle, full grasp-set generation per scene, and seed
//! grasps proposed per scene (`cage seed`, 2 cores). Run: `cargo bench --bench caging`.

use std::hint::black_box;

use cage::caging::{CageOptions, RobustOptions, cage_test, cages, robust_test};
use cage::grasp::{GraspSet, NoProgress};
use cage::scene::{Scene, SceneOptions};
use cage::seed::{SeedOptions, propose};
use criterion::{Criterion, criterion_group, criterion_main};
use rand::SeedableRng;

#[path = "../tests/common.rs"]
mod common;
use common::{SCENES, scene_path};

fn scene(name: &str) -> Scene {
    Scene::load(scene_path(name), &SceneOptions::default()).unwrap()
}

fn caging(c: &mut Criterion) {
    let s = scene("wam-easy");
    let mut d = s.world.data();
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(1);
    let rho = vec![0.785];
    let o = CageOptions::default();
    c.bench_function("cage_test/wam-easy/seed", |b| {
        b.iter(|| black_box(cages(&s.world, &s.seed_grasp, &rho, &o, &mut rng, &mut d)))
    });
    c.bench_function("cage_verdict/wam-easy/seed", |b| {
        b.iter(|| black_box(cage_test(&s.world, &s.seed_grasp, &rho, &o, &mut rng, &mut d).caged))
    });
    c.bench_function("robust_test/wam-easy/seed", |b| {
        b.iter(|| {
            black_box(robust_test(
                &s.world,
                &s.seed_grasp,
                &rho,
                &o,
                &RobustOptions::default(),
                &mut rng,
                &mut d,
            ))
        })
    });
    let mut g = c.benchmark_group("grasp_set");
    g.sample_size(10);
    for name in SCENES {
        let s = scene(name);
        g.bench_function(name, |b| {
            b.iter(|| {
                black_box(
                    GraspSet::generate(&s, &s.seed_grasp, &s.grasps, 7, &NoProgress)
                        .unwrap()
                        .grasps
                        .len(),
                )
            })
        });
    }
    g.finish();
    let mut g = c.benchmark_group("seed");
    g.sample_size(10);
    for name in SCENES {
        let s = scene(name);
        let o = SeedOptions::default();
        g.bench_function(name, |b| {
            b.iter(|| black_box(propose(&s, &s.grasps, &o).unwrap().candidates.len()))
        });
    }
    g.finish();
}

criterion_group!(benches, caging);
criterion_main!(benches);
