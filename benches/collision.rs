//! Full boolean collision checks (arm + hand vs environment + object + self), FK included,
//! on WAM-easy: far from everything (home), at the seed grasp on the handle (collision-free,
//! many near pairs: the worst case for culling) and with the hand pushed into the door.
//! Run: `cargo bench --bench collision`.

use std::hint::black_box;
use std::path::PathBuf;

use cage::scene::{Scene, SceneOptions};
use criterion::{Criterion, criterion_group, criterion_main};

/// Found by a pose solver for the seed grasp at rho = 0 (see tests/scenes.rs).
const AT_HANDLE: [f64; 7] = [
    0.05566718493760587,
    1.5768062640277496,
    -1.5518629617083164,
    1.5170093785853165,
    -0.16839199662341695,
    0.11102045345155495,
    -1.3963675929147694,
];
/// The same with the hand 3 cm deeper: fingers in the door.
const INTO_DOOR: [f64; 7] = [
    0.00041892166067869946,
    1.5764834052630265,
    -1.551342111685703,
    1.4562085892209695,
    -0.16793458602876254,
    0.11663296790412271,
    -1.398286327265771,
];

fn collision(c: &mut Criterion) {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/scenes/wam-easy.toml");
    let s = Scene::load(p, &SceneOptions::default()).unwrap();
    let w = s.world.clone();
    let mut d = w.data();
    let rho = [0.0];
    assert!(!w.in_collision(&s.base_pose, &s.home, &rho, &mut d));
    assert!(!w.in_collision(&s.base_pose, &AT_HANDLE, &rho, &mut d));
    assert!(w.in_collision(&s.base_pose, &INTO_DOOR, &rho, &mut d));
    for (label, q) in [
        ("free_home", s.home.clone()),
        ("free_at_handle", AT_HANDLE.to_vec()),
        ("colliding", INTO_DOOR.to_vec()),
    ] {
        c.bench_function(&format!("collision_bool/wam-easy/{label}"), |b| {
            b.iter(|| black_box(w.in_collision(&s.base_pose, black_box(&q), &rho, &mut d)))
        });
    }
    c.bench_function("collision_report/wam-easy/colliding", |b| {
        b.iter(|| {
            black_box(
                w.report(&s.base_pose, black_box(&INTO_DOOR), &rho, &mut d)
                    .contacts
                    .len(),
            )
        })
    });
    let tip = s.grasp_in_world(&s.seed_grasp, &rho, &mut s.object.data());
    c.bench_function("hand_vs_object/wam-easy/seed", |b| {
        b.iter(|| black_box(w.hand_in_collision(black_box(&tip), &rho, false, &mut d)))
    });
}

criterion_group!(benches, collision);
criterion_main!(benches);
