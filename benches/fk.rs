//! Forward kinematics: every link pose, and the tip Jacobian, on the asset robots.
//! Run: `cargo bench --bench fk`. Fixed configurations, no allocation in the loop.

use std::hint::black_box;
use std::path::PathBuf;

use cage::scene::{Scene, SceneOptions};
use criterion::{Criterion, criterion_group, criterion_main};

fn scene(name: &str) -> Scene {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("assets/scenes")
        .join(format!("{name}.toml"));
    Scene::load(p, &SceneOptions::default()).unwrap()
}

fn fk(c: &mut Criterion) {
    for (name, label) in [
        ("wam-easy", "wam7"),
        ("panda-drawer", "panda7"),
        ("puma-cupboard", "puma6"),
        ("manus-door", "manus6"),
    ] {
        let s = scene(name);
        let m = s.robot.clone();
        let mut data = m.data();
        let q: Vec<f64> = (0..m.dof()).map(|k| 0.3 + 0.1 * k as f64).collect();
        c.bench_function(&format!("fk_all_links/{label}"), |b| {
            b.iter(|| black_box(m.forward_kinematics(black_box(&q), &s.base_pose, &mut data)))
        });
        c.bench_function(&format!("fk_jacobian/{label}"), |b| {
            b.iter(|| {
                m.forward_kinematics(black_box(&q), &s.base_pose, &mut data);
                m.tip_jacobian(&mut data);
                black_box(data.jacobian[(0, 0)])
            })
        });
    }
}

criterion_group!(benches, fk);
criterion_main!(benches);
