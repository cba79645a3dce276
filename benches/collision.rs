//! Full boolean collision checks (arm + hand vs environment + object + self), FK included,
//! on WAM-easy: far from everything (home), at the seed grasp on the handle (collision-free,
//! many near pairs: the worst case for culling; also with no remembered separating axes, and
//! along one edge's samples as a planner checks them) and with the hand pushed into the door.
//! And the shortcut before an IK solve, whether the shapes the tip's pose alone places lie
//! deep in an obstacle (`tip_blocked`): at WAM-easy's seed grasp (free: what nearly every
//! solve pays) and over WAM-harder's contact grasps at the goal (the wall blocks many).
//! Run: `cargo bench --bench collision`.

use std::hint::black_box;
use std::path::PathBuf;

use cage::collision::Contacts;
use cage::grasp::GraspSet;
use cage::ik::{IkSolver, IkWorkspace, Solutions};
use cage::math::Pose;
use cage::scene::{Scene, SceneOptions};
use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Translation3;

/// A collision-free configuration with the tip at the seed grasp (rho = 0), the nearest to
/// home; and one with the hand pushed 3 cm on along its approach axis (into the door),
/// the nearest to the first. Solved here, from the scene as it is, so that the bench
/// follows the models.
fn configurations(s: &Scene, rho: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let ik = s.ik().unwrap();
    let w = &s.world;
    let mut ws = IkWorkspace::new(&s.robot);
    let mut d = w.data();
    let target = s.grasp_in_world(&s.seed_grasp, rho, &mut s.object.data());
    let solve = |t: &Pose, near: &[f64], free: bool, ws: &mut IkWorkspace, d: &mut _| {
        let mut sols = Solutions::new(s.robot.dof());
        ik.solve_all(
            &(s.base_pose.inverse() * t),
            ws,
            &mut |q| w.in_collision(&s.base_pose, q, rho, d) != free,
            &mut sols,
        );
        sols.iter()
            .min_by(|a, b| {
                cage::planning::joint_distance(a, near)
                    .total_cmp(&cage::planning::joint_distance(b, near))
            })
            .map(<[f64]>::to_vec)
    };
    let at = solve(&target, &s.home, true, &mut ws, &mut d).expect("seed grasp reachable");
    let deeper = target * Translation3::new(0.0, 0.0, 0.03);
    let into = solve(&deeper, &at, false, &mut ws, &mut d).expect("hand into the door");
    (at, into)
}

fn collision(c: &mut Criterion) {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/scenes/wam-easy.toml");
    let s = Scene::load(p, &SceneOptions::default()).unwrap();
    let w = s.world.clone();
    let mut d = w.data();
    let rho = [0.0];
    let (at_handle, into_door) = configurations(&s, &rho);
    assert!(!w.in_collision(&s.base_pose, &s.home, &rho, &mut d));
    assert!(!w.in_collision(&s.base_pose, &at_handle, &rho, &mut d));
    assert!(w.in_collision(&s.base_pose, &into_door, &rho, &mut d));
    for (label, q) in [
        ("free_home", s.home.clone()),
        ("free_at_handle", at_handle.clone()),
        ("colliding", into_door.clone()),
    ] {
        c.bench_function(&format!("collision_bool/wam-easy/{label}"), |b| {
            b.iter(|| black_box(w.in_collision(&s.base_pose, black_box(&q), &rho, &mut d)))
        });
    }
    // The same check with no remembered separating axes (every query runs the whole narrow
    // phase): what a first query costs. The repeated query above is the best case.
    let mut cold = w.data().without_axis_cache();
    c.bench_function("collision_bool/wam-easy/free_at_handle_cold", |b| {
        b.iter(|| black_box(w.in_collision(&s.base_pose, black_box(&at_handle), &rho, &mut cold)))
    });
    // What a planner checks: the samples of one edge at the handle, in turn (the arm moving
    // from the seed grasp at rho = 0 to the same grasp at rho = 0.05, the object with it).
    let next = [0.05];
    let target = s.grasp_in_world(&s.seed_grasp, &next, &mut s.object.data());
    let ik = s.ik().unwrap();
    let mut ws = IkWorkspace::new(&s.robot);
    let mut q_next = vec![0.0; s.robot.dof()];
    let mut d2 = w.data();
    assert!(
        ik.solve_near(
            &(s.base_pose.inverse() * target),
            &at_handle,
            &mut ws,
            &mut |q| !w.in_collision(&s.base_pose, q, &next, &mut d2),
            &mut q_next,
        )
        .solved
    );
    let samples: Vec<(Vec<f64>, [f64; 1])> = (0..16)
        .map(|k| {
            let t = k as f64 / 15.0;
            let q: Vec<f64> = at_handle
                .iter()
                .zip(&q_next)
                .map(|(a, b)| a + t * (b - a))
                .collect();
            (q, [rho[0] + t * (next[0] - rho[0])])
        })
        .collect();
    for (label, data) in [
        ("edge_at_handle", w.data()),
        ("edge_at_handle_cold", w.data().without_axis_cache()),
    ] {
        let mut data = data;
        let mut k = 0;
        c.bench_function(&format!("collision_bool/wam-easy/{label}"), |b| {
            b.iter(|| {
                k = (k + 1) % samples.len();
                let (q, r) = &samples[k];
                black_box(w.in_collision(&s.base_pose, black_box(q), r, &mut data))
            })
        });
    }
    c.bench_function("collision_report/wam-easy/colliding", |b| {
        b.iter(|| {
            black_box(
                w.report(&s.base_pose, black_box(&into_door), &rho, &mut d)
                    .contacts
                    .len(),
            )
        })
    });
    let tip = s.grasp_in_world(&s.seed_grasp, &rho, &mut s.object.data());
    c.bench_function("hand_vs_object/wam-easy/seed", |b| {
        b.iter(|| black_box(w.hand_in_collision(black_box(&tip), &rho, false, &mut d)))
    });
    let err = (1e-6, 1e-6);
    assert!(!w.tip_blocked(&tip, Contacts::All, err));
    c.bench_function("tip_blocked/wam-easy/seed", |b| {
        b.iter(|| black_box(w.tip_blocked(black_box(&tip), Contacts::All, err)))
    });
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/scenes/wam-harder.toml");
    let h = Scene::load(p, &SceneOptions::default()).unwrap();
    let g = GraspSet::load(&h, &h.grasp_cache_path().unwrap()).unwrap();
    let mut kin = h.object.data();
    let targets: Vec<Pose> = g
        .contact
        .iter()
        .map(|&k| h.grasp_in_world(&g.grasps[k], &h.goal, &mut kin))
        .collect();
    let blocked = targets
        .iter()
        .filter(|t| h.world.tip_blocked(t, Contacts::All, err))
        .count();
    eprintln!(
        "wam-harder: {blocked} of {} contact grasps at the goal blocked",
        targets.len()
    );
    let mut k = 0;
    c.bench_function("tip_blocked/wam-harder/goal_contact_grasps", |b| {
        b.iter(|| {
            k = (k + 1) % targets.len();
            black_box(
                h.world
                    .tip_blocked(black_box(&targets[k]), Contacts::All, err),
            )
        })
    });
}

criterion_group!(benches, collision);
criterion_main!(benches);
