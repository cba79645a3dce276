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
        // nearly always. The lever's band of caging grasps is only as long as the Panda's
        // 5 cm fingers (the palm stops at the lever's end), and its outer 5 mm, one jitter,
        // is dainty: there about one kept grasp in four fails a fresh draw.
        let share = if s.object.dof() == 1 { 0.9 } else { 0.7 };
        assert!(
            fresh as f64 >= share * set.grasps.len() as f64,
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
            set.grew_from(&s.seed_grasp),
            "{name}: grew from another seed"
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

/// A bar along y on two joints: `turn` swings it about a y axis 0.2 m away (the bar moves
/// along z, across the Panda's fingers), `slide` moves it along its own axis. `collars`
/// adds two discs on the bar just beside the fingers.
fn two_joint_bar(collars: bool) -> cage::Problem {
    let collar = |y: f64| {
        format!(
            r#"<collision><origin xyz="0 {y} 0" rpy="1.5707963267948966 0 0"/>
               <geometry><cylinder radius="0.03" length="0.01"/></geometry></collision>"#
        )
    };
    let extra = if collars {
        collar(0.03) + &collar(-0.03)
    } else {
        String::new()
    };
    let urdf = format!(
        r#"<robot name="bar2"><link name="base"/>
           <joint name="turn" type="revolute"><parent link="base"/><child link="arm"/>
             <axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
           <link name="arm"/>
           <joint name="slide" type="prismatic"><parent link="arm"/><child link="bar"/>
             <origin xyz="0.2 0 0"/><axis xyz="0 1 0"/><limit lower="-0.5" upper="0.5" effort="1" velocity="1"/></joint>
           <link name="bar"><collision><origin rpy="1.5707963267948966 0 0"/>
             <geometry><cylinder radius="0.01" length="0.6"/></geometry></collision>{extra}</link>
           </robot>"#
    );
    let object = cage::object::ArticulatedObject::from_urdf_str(
        &urdf,
        &["turn".into(), "slide".into()],
        "bar",
        Pose::translation(0.6, 0.0, 0.5),
        &Default::default(),
    )
    .unwrap();
    let panda = env!("CARGO_MANIFEST_DIR").to_string() + "/assets/robots/panda/panda.urdf";
    let mut load = cage::model::LoadOptions::default();
    load.frozen.insert("panda_finger_joint1".into(), 0.015);
    let robot = cage::RobotModel::from_urdf_file(
        panda,
        &cage::RobotOptions {
            base_link: "panda_link0".into(),
            tip_link: "panda_grasp".into(),
            hand_links: None,
            load,
        },
    )
    .unwrap();
    cage::Problem::builder("bar2")
        .robot(robot, Pose::identity())
        .object(object)
        .task(vec![0.0, 0.0], vec![0.2, 0.0], 0.05)
        .build()
        .unwrap()
}

/// The Panda's fingers above and below the bar (tip x along the bar frame's z), approaching
/// it from +x (tip z = -x), the bar 7 mm inside the fingertips.
fn fingers_across_the_bar() -> Pose {
    Pose::from_parts(
        nalgebra::Translation3::new(0.0, 0.0, 0.0),
        nalgebra::UnitQuaternion::from_axis_angle(
            &nalgebra::Vector3::y_axis(),
            -std::f64::consts::FRAC_PI_2,
        ),
    )
}

#[test]
fn a_two_joint_handle_blocked_in_one_joint_escapes_along_the_other() {
    let p = two_joint_bar(false);
    let g = fingers_across_the_bar();
    let mut d = p.world.data();
    for rho in [[0.0, 0.0], [0.1, 0.2]] {
        let v = cage_test(
            &p.world,
            &g,
            &rho,
            &CageOptions::default(),
            &mut rng(),
            &mut d,
        );
        assert!(!v.starts_in_collision, "{v:?}");
        // The swing is blocked both ways by the fingers (5 mm of clearance at 0.2 m).
        for s in [1.0, -1.0] {
            let b = v
                .directions
                .iter()
                .find(|x| x.direction == vec![s, 0.0])
                .and_then(|x| x.blocked_at)
                .unwrap_or_else(|| panic!("turn {s} is blocked: {v:?}"));
            assert!(b > 0.015 && b < 0.04, "turn {s} blocked at {b}");
        }
        // The bar slides through the hand: the escape is along the free joint.
        assert!(!v.caged, "{v:?}");
        assert_eq!(v.escaped, Some(vec![0.0, 1.0]), "{v:?}");
        // R_g: bounded in the turn, reaching the bound in the slide.
        let (lo, hi) = v.extent[0];
        assert!(
            lo < rho[0] && hi > rho[0] && hi - lo < 0.1,
            "{:?}",
            v.extent
        );
    }
}

#[test]
fn a_two_joint_handle_blocked_in_both_joints_is_caged_in_every_direction() {
    // Collars on the bar 15 mm beside the fingers stop the slide too: now ± each joint and
    // the 8 random directions of joint space are all blocked.
    let p = two_joint_bar(true);
    let g = fingers_across_the_bar();
    let mut d = p.world.data();
    let v = cage_test(
        &p.world,
        &g,
        &[0.0, 0.0],
        &CageOptions::default(),
        &mut rng(),
        &mut d,
    );
    assert!(v.caged, "{v:?}");
    assert_eq!(
        v.directions.len(),
        4 + CageOptions::default().random_directions
    );
    assert!(v.directions.iter().all(|x| x.blocked_at.is_some()));
    let (lo, hi) = v.extent[1];
    assert!(
        lo < 0.0 && hi > 0.0 && hi - lo < 0.05,
        "slide extent {lo}..{hi}"
    );
    // Take the collars' job away and the same grasp escapes along the slide again.
    let free = two_joint_bar(false);
    let mut d = free.world.data();
    let v = cage_test(
        &free.world,
        &g,
        &[0.0, 0.0],
        &CageOptions::default(),
        &mut rng(),
        &mut d,
    );
    assert_eq!(v.escaped, Some(vec![0.0, 1.0]));
}

/// A cache grown from another seed grasp does not fit: after `[seed_grasp]` changes, the
/// set is stale and says why; a set that does not record its seed is stale too.
#[test]
fn a_grasp_cache_knows_its_seed_grasp() {
    use cage::grasp::CacheState;
    let s = scene("manus-door");
    let path = s.grasp_cache_path().unwrap();
    assert!(matches!(
        GraspSet::cache_state(&s, &s.seed_grasp, &s.grasps, 0, &path),
        CacheState::Fits(_)
    ));
    let moved = s.seed_grasp * cage::math::pose_from_xyz_rpy([0.0, 0.0, 0.002], [0.0; 3]);
    match GraspSet::cache_state(&s, &moved, &s.grasps, 0, &path) {
        CacheState::Stale(why) => assert!(why.contains("another seed grasp"), "{why}"),
        _ => panic!("a cache grown from another seed fits"),
    }
    let text = std::fs::read_to_string(&path).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v.as_object_mut().unwrap().remove("seed_grasp");
    let dir = std::env::temp_dir().join(format!("cage-seed-cache-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let old = dir.join("old.grasps.json");
    std::fs::write(&old, serde_json::to_string_pretty(&v).unwrap()).unwrap();
    match GraspSet::cache_state(&s, &s.seed_grasp, &s.grasps, 0, &old) {
        CacheState::Stale(why) => assert!(why.contains("does not record"), "{why}"),
        _ => panic!("a cache without its seed fits"),
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
