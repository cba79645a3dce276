//! The caging tests on hand-built truths, and generated grasp sets: every kept grasp re-passes
//! its tests, every scene gets a non-empty set and contact set, the same seed gives the same
//! bytes on 1 and 2 threads, stale files are refused.

mod common;

use cage::Pose;
use cage::caging::{
    CageOptions, ContactOptions, RobustOptions, cage_test, contact_test, robust_test,
};
use cage::grasp::{GraspOptions, GraspSet, NoProgress, robust_stream};
use cage::scene::{Scene, SceneOptions};
use common::{SCENES, scene_path};
use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;

fn scene(name: &str) -> Scene {
    Scene::load(scene_path(name), &SceneOptions::default()).unwrap()
}

fn rng() -> Pcg64Mcg {
    Pcg64Mcg::seed_from_u64(1)
}

#[test]
fn the_closed_hand_cages_every_handle() {
    for name in SCENES {
        let s = scene(name);
        let mut d = s.world.data();
        for rho in [s.start.clone(), s.goal.clone()] {
            let v = cage_test(
                &s.world,
                &s.seed_grasp,
                &rho,
                &CageOptions::default(),
                &mut rng(),
                &mut d,
            );
            assert!(
                v.caged && !v.starts_in_collision,
                "{name} at {rho:?}: {v:?}"
            );
            // Both sides blocked within the bound: R_g is an interval around rho.
            let (lo, hi) = v.extent[0];
            assert!(
                lo < rho[0] && hi > rho[0] && hi - lo < 0.2,
                "{name}: extent {lo}..{hi}"
            );
            assert!(
                robust_test(
                    &s.world,
                    &s.seed_grasp,
                    &rho,
                    &CageOptions::default(),
                    &RobustOptions::default(),
                    &mut rng(),
                    &mut d
                ),
                "{name}"
            );
        }
    }
}

#[test]
fn the_hand_moved_away_does_not_cage() {
    for name in SCENES {
        let s = scene(name);
        let mut d = s.world.data();
        // 10 cm back along the approach axis (the tip's -z).
        let away = s.seed_grasp * Pose::translation(0.0, 0.0, -0.10);
        let v = cage_test(
            &s.world,
            &away,
            &s.start,
            &CageOptions::default(),
            &mut rng(),
            &mut d,
        );
        assert!(!v.caged && !v.starts_in_collision, "{name}: {v:?}");
        assert!(v.escaped.is_some(), "{name}: the escape direction is named");
    }
}

#[test]
fn a_hand_on_one_side_of_the_door_leaves_one_direction_free() {
    // The Puma's claw above the bar's end, fingertips 5 mm from the door face: opening the
    // door pushes it into the fingertips, closing it moves it away.
    let s = scene("puma-cupboard");
    let mut d = s.world.data();
    let g = Pose::translation(-0.017, 0.0, 0.15) * s.seed_grasp;
    let v = cage_test(
        &s.world,
        &g,
        &s.start,
        &CageOptions::default(),
        &mut rng(),
        &mut d,
    );
    assert!(!v.starts_in_collision && !v.caged, "{v:?}");
    let opening = v
        .directions
        .iter()
        .find(|x| x.direction == vec![1.0])
        .expect("+ tested");
    let b = opening
        .blocked_at
        .expect("opening is blocked by the fingertips");
    assert!(b < 0.03, "blocked at {b}");
    assert_eq!(v.escaped, Some(vec![-1.0]), "closing escapes");
}

#[test]
fn a_dainty_fingertip_grasp_cages_but_is_not_robust() {
    // The claw at the very end of the bar: the tips overlap the bar by 1.5 mm. It cages, but
    // most ±5 mm jitters slide it off (the paper's Fig. 2).
    let s = scene("puma-cupboard");
    let mut d = s.world.data();
    let g = Pose::translation(0.0, 0.0, 0.1035) * s.seed_grasp;
    let v = cage_test(
        &s.world,
        &g,
        &s.start,
        &CageOptions::default(),
        &mut rng(),
        &mut d,
    );
    assert!(v.caged, "{v:?}");
    let passes = (0..20)
        .filter(|k| {
            robust_test(
                &s.world,
                &g,
                &s.start,
                &CageOptions::default(),
                &RobustOptions::default(),
                &mut Pcg64Mcg::seed_from_u64(*k),
                &mut d,
            )
        })
        .count();
    assert!(
        passes <= 2,
        "the dainty grasp passed {passes} of 20 robustness tests"
    );
}

#[test]
fn a_tight_grasp_is_a_contact_grasp_and_a_loose_cage_is_not() {
    let tight = scene("panda-drawer");
    let mut d = tight.world.data();
    assert!(contact_test(
        &tight.world,
        &tight.seed_grasp,
        &tight.start,
        &ContactOptions::default(),
        &mut d
    ));
    let loose = scene("puma-cupboard");
    let mut d = loose.world.data();
    assert!(
        cage_test(
            &loose.world,
            &loose.seed_grasp,
            &loose.start,
            &CageOptions::default(),
            &mut rng(),
            &mut d
        )
        .caged
    );
    assert!(!contact_test(
        &loose.world,
        &loose.seed_grasp,
        &loose.start,
        &ContactOptions::default(),
        &mut d
    ));
}

fn small() -> GraspOptions {
    GraspOptions {
        nodes: 600,
        size: 80,
        contact_size: 30,
        ..Default::default()
    }
}

#[test]
fn generated_sets_are_non_empty_and_every_grasp_repasses_its_tests() {
    for name in SCENES {
        let s = scene(name);
        let opts = small();
        let set = GraspSet::generate(&s, &s.seed_grasp, &opts, 5, &NoProgress).unwrap();
        println!("{name}: {:?}", set.stats);
        assert!(
            set.grasps.len() >= 40 && !set.contact.is_empty(),
            "{name}: {} grasps, {} contact",
            set.grasps.len(),
            set.contact.len()
        );
        let mut d = s.world.data();
        let mut fresh = 0;
        for (k, g) in set.grasps.iter().enumerate() {
            let (c, n) = set.origins[k];
            let rho = &set.configurations[c];
            assert!(
                cage_test(&s.world, g, rho, &opts.cage, &mut rng(), &mut d).caged,
                "{name} grasp {k}"
            );
            assert!(
                robust_test(
                    &s.world,
                    g,
                    rho,
                    &opts.cage,
                    &opts.robust,
                    &mut robust_stream(5, c, n),
                    &mut d
                ),
                "{name} grasp {k}"
            );
            fresh += robust_test(
                &s.world,
                g,
                rho,
                &opts.cage,
                &opts.robust,
                &mut Pcg64Mcg::seed_from_u64(1000 + k as u64),
                &mut d,
            ) as usize;
        }
        // With fresh jitter draws the robustness test is a random test; kept grasps pass it
        // nearly always.
        assert!(
            fresh as f64 >= 0.9 * set.grasps.len() as f64,
            "{name}: {fresh} of {} re-pass with fresh draws",
            set.grasps.len()
        );
        for &k in &set.contact {
            let rho = &set.configurations[set.origins[k].0];
            assert!(
                contact_test(&s.world, &set.grasps[k], rho, &opts.contact, &mut d),
                "{name} contact {k}"
            );
        }
    }
}

#[test]
fn same_seed_same_bytes_on_one_and_two_threads() {
    let s = scene("manus-door");
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| GraspSet::generate(&s, &s.seed_grasp, &small(), 11, &NoProgress).unwrap())
            .to_json(&s)
    };
    let (one, two) = (run(1), run(2));
    assert_eq!(one, two);
    assert_ne!(one, pool_free(&s, 12), "another seed gives another set");
}

fn pool_free(s: &Scene, seed: u64) -> String {
    GraspSet::generate(s, &s.seed_grasp, &small(), seed, &NoProgress)
        .unwrap()
        .to_json(s)
}

#[test]
fn files_round_trip_and_stale_ones_are_refused() {
    let s = scene("puma-cupboard");
    let set = GraspSet::generate(&s, &s.seed_grasp, &small(), 3, &NoProgress).unwrap();
    let dir = std::env::temp_dir().join(format!("cage-grasps-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("g.json");
    set.save(&s, &p).unwrap();
    let back = GraspSet::load(&s, &p).unwrap();
    assert_eq!(back.grasps.len(), set.grasps.len());
    for (a, b) in back.grasps.iter().zip(&set.grasps) {
        let (dt, da) = cage::math::pose_distance(a, b);
        assert!(dt < 1e-12 && da < 1e-9);
    }
    assert_eq!(back.contact, set.contact);
    // A set read from a file and written again reads back bit for bit (what a distributed
    // experiment ships to its workers).
    let again = GraspSet::from_json(&s, &back.to_json(&s), "again").unwrap();
    assert_eq!(again.grasps, back.grasps);
    assert!(back.made_with(&small(), 3) && !back.made_with(&small(), 4));
    let text = std::fs::read_to_string(&p).unwrap();
    assert!(text.contains("\"quaternion_order\": \"wxyz\""));
    // Another scene's geometry: refused with the reason.
    let other = scene("manus-door");
    let e = GraspSet::load(&other, &p).unwrap_err().to_string();
    assert!(
        e.contains("other hand or object geometry") && e.contains("generate a new set"),
        "{e}"
    );
    // A damaged file.
    std::fs::write(&p, text.replace("\"version\": 1", "\"version\": 9")).unwrap();
    assert!(
        GraspSet::load(&s, &p)
            .unwrap_err()
            .to_string()
            .contains("version 9")
    );
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn a_seed_grasp_that_collides_or_does_not_cage_is_refused() {
    let mut s = scene("puma-cupboard");
    s.seed_grasp = Pose::translation(0.0, 0.0, 0.0)
        * Pose::translation(0.012, 0.0, 0.0)
        * scene("puma-cupboard").seed_grasp;
    let e = GraspSet::generate(&s, &s.seed_grasp, &small(), 1, &NoProgress)
        .unwrap_err()
        .to_string();
    assert!(e.contains("collides") && e.contains("m into"), "{e}");
    s.seed_grasp = scene("puma-cupboard").seed_grasp * Pose::translation(0.0, 0.0, -0.10);
    let e = GraspSet::generate(&s, &s.seed_grasp, &small(), 1, &NoProgress)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("does not cage") && e.contains("escapes along"),
        "{e}"
    );
    let puma = scene("puma-cupboard");
    let e = GraspSet::generate(
        &puma,
        &puma.seed_grasp,
        &GraspOptions {
            step: 0.0,
            ..small()
        },
        1,
        &NoProgress,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("step") && e.contains("allowed range"), "{e}");
}

/// The grasp sets shipped beside the scenes were made from this geometry with the scene's
/// options and seed 0, and regenerating one gives the same bytes.
#[test]
fn bundled_grasp_files_are_up_to_date_and_reproducible() {
    for name in SCENES {
        let s = scene(name);
        let path = s.grasp_cache_path().unwrap();
        let set = GraspSet::load(&s, &path)
            .unwrap_or_else(|e| panic!("{name}: {e} (run `cage grasps --force` on the scene)"));
        assert!(
            set.made_with(&s.grasps, 0),
            "{name}: made with other options"
        );
        assert!(
            set.grasps.len() >= 300 && set.contact.len() >= 100,
            "{name}: {} grasps, {} contact",
            set.grasps.len(),
            set.contact.len()
        );
    }
    let s = scene("manus-door");
    let again = GraspSet::generate(&s, &s.seed_grasp, &s.grasps, 0, &NoProgress)
        .unwrap()
        .to_json(&s);
    assert_eq!(
        again,
        std::fs::read_to_string(s.grasp_cache_path().unwrap()).unwrap()
    );
}
