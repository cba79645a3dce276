//! Seed grasps proposed from geometry (`cage seed`): for every bundled scene, the proposal
//! cages along the task (checked again here), is reachable, and grows a grasp set with
//! which both relaxed planners solve at the nominal base.

mod common;

use cage::caging::cage_test;
use cage::grasp::{GraspSet, NoProgress};
use cage::planning::{PlanRequest, PlannerKind, Termination, plan};
use cage::scene::{Scene, SceneOptions};
use cage::seed::{SeedOptions, propose, robustness};
use common::{SCENES, scene_path};
use rand::SeedableRng;

#[test]
fn proposed_seeds_cage_and_let_the_relaxed_planners_solve() {
    for name in SCENES {
        let s = Scene::load(scene_path(name), &SceneOptions::default()).unwrap();
        let t0 = std::time::Instant::now();
        let p = propose(&s, &s.grasps, &SeedOptions::default()).unwrap();
        let secs = t0.elapsed().as_secs_f64();
        eprintln!(
            "{name}: {secs:.2} s; tried {}, backed off {}, caged {}, robust {}, reachable {}",
            p.tried, p.backed_off, p.caged, p.robust, p.reachable
        );
        let best = p
            .candidates
            .first()
            .unwrap_or_else(|| panic!("{name}: no seed proposed"));
        let hand = robustness(&s, &s.seed_grasp, &s.grasps, 24, 0);
        eprintln!(
            "  best: coverage {:.2}, robust {} (hand-written seed {hand}), {:.3} m from the handle's centre",
            best.coverage, best.robust, best.offset
        );
        let mut cd = s.world.data();
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(1);
        for rho in [s.start.clone(), s.goal.clone()] {
            let v = cage_test(
                &s.world,
                &best.grasp,
                &rho,
                &s.grasps.cage,
                &mut rng,
                &mut cd,
            );
            assert!(
                v.caged,
                "{name}: the proposed seed does not cage at {rho:?}: {v:?}"
            );
        }
        let set = GraspSet::generate(&s, &best.grasp, &s.grasps, 0, &NoProgress).unwrap();
        for kind in [PlannerKind::Discrete, PlannerKind::Randomized] {
            let req = PlanRequest {
                planner: kind,
                base: None,
                seed: 0,
                settings: s.planner.clone(),
            };
            let r = plan(&s, &set, &req, &Termination::new(None, None)).unwrap();
            assert!(
                r.status.is_solved(),
                "{name}: {kind} with the grasp set grown from the proposed seed: {}",
                r.status.reason()
            );
        }
        // The measure that ranks the proposals, for the hand-written seed too.
        assert!(
            best.robust >= hand,
            "{name}: proposed {} < hand-written {hand}",
            best.robust
        );
        assert!(best.coverage > 0.5, "{name}: coverage {}", best.coverage);
    }
}

#[test]
fn a_handle_without_collision_geometry_is_named() {
    let assets = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets");
    let dir = std::env::temp_dir().join(format!("cage-seed-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let urdf = std::fs::read_to_string(assets.join("objects/drawer.urdf")).unwrap();
    let (head, rest) = urdf.split_once("<link name=\"drawer_handle\">").unwrap();
    let (_, tail) = rest.split_once("</link>").unwrap();
    let bare = format!("{head}<link name=\"drawer_handle\"/>{tail}");
    std::fs::write(dir.join("drawer.urdf"), bare).unwrap();
    let scene = std::fs::read_to_string(scene_path("panda-drawer"))
        .unwrap()
        .replace(
            "../robots/panda/panda.urdf",
            &assets.join("robots/panda/panda.urdf").display().to_string(),
        )
        .replace("../objects/drawer.urdf", "drawer.urdf");
    std::fs::write(dir.join("scene.toml"), scene).unwrap();
    let s = Scene::load(dir.join("scene.toml"), &SceneOptions::default()).unwrap();
    let e = propose(&s, &s.grasps, &SeedOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("drawer_handle") && e.contains("no collision geometry"),
        "{e}"
    );
    let bad = SeedOptions {
        step: 0.0,
        ..SeedOptions::default()
    };
    let e = propose(&s, &s.grasps, &bad).unwrap_err().to_string();
    assert!(e.contains("seed step"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}
