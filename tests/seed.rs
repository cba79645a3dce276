//! Seed grasps proposed from geometry (`cage seed`): for every bundled scene, the proposal
//! cages along the task (checked again here), is reachable, and grows a grasp set with
//! which both relaxed planners solve at the nominal base.

mod common;

use cage::caging::cage_test;
use cage::grasp::NoProgress;
use cage::planning::{PlanRequest, PlannerKind, Termination, plan};
use cage::scene::{Scene, SceneOptions};
use cage::seed::{SeedOptions, propose, robustness};
use common::{SCENES, scene_path};
use rand::SeedableRng;

/// The scene's file with its `[seed_grasp]` table removed (and its model paths made
/// absolute), in a folder of its own.
fn without_seed(name: &str, dir: &std::path::Path) -> std::path::PathBuf {
    let assets = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets");
    let text = std::fs::read_to_string(scene_path(name)).unwrap();
    let mut out = String::new();
    let mut skipping = false;
    for line in text.lines() {
        if line.trim_start().starts_with('[') {
            skipping = line.trim() == "[seed_grasp]";
        }
        if !skipping {
            out.push_str(line);
            out.push('\n');
        }
    }
    assert!(!out.contains("seed_grasp"), "{name}: [seed_grasp] left in");
    let out = out.replace("\"../", &format!("\"{}/", assets.display()));
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, out).unwrap();
    path
}

#[test]
fn scenes_without_a_seed_grasp_get_one_that_cages_and_lets_the_relaxed_planners_solve() {
    let dir = std::env::temp_dir().join(format!("cage-noseed-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for name in SCENES {
        let written = Scene::load(scene_path(name), &SceneOptions::default()).unwrap();
        let t0 = std::time::Instant::now();
        let s = Scene::load(without_seed(name, &dir), &SceneOptions::default()).unwrap();
        let secs = t0.elapsed().as_secs_f64();
        assert!(s.seed_proposed && !written.seed_proposed, "{name}");
        let p = propose(&s, &s.grasps, &SeedOptions::default()).unwrap();
        eprintln!(
            "{name}: loaded with a proposed seed in {secs:.2} s; tried {}, backed off {}, caged {}, robust {}, reachable {}",
            p.tried, p.backed_off, p.caged, p.robust, p.reachable
        );
        let best = &p.candidates[0];
        assert_eq!(
            best.grasp, s.seed_grasp,
            "{name}: the scene's seed is the best proposal"
        );
        let hand = robustness(&written, &written.seed_grasp, &written.grasps, 24, 0);
        eprintln!(
            "  best: coverage {:.2}, robust {} (hand-written seed {hand}), {:.3} m from the handle's centre",
            best.coverage, best.robust, best.offset
        );
        let mut cd = s.world.data();
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(1);
        for rho in [s.start.clone(), s.goal.clone()] {
            let v = cage_test(
                &s.world,
                &s.seed_grasp,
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
        let (set, _) = s.grasp_set(0, false, &NoProgress).unwrap();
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
            let v = cage::planning::validate(&s, &set, &r, &(&req.settings).into());
            assert!(v.is_valid(), "{name}: {kind}: {v}");
        }
        // The measure that ranks the proposals, for the hand-written seed too.
        assert!(
            best.robust >= hand,
            "{name}: proposed {} < hand-written {hand}",
            best.robust
        );
        assert!(best.coverage > 0.5, "{name}: coverage {}", best.coverage);
    }
    std::fs::remove_dir_all(&dir).unwrap();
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

/// panda-lever-door with a `[robot] preshape_range` (`range`), its model paths made
/// absolute, in a temporary folder of its own; the file's text and path, and the folder
/// (removed when it drops).
fn lever_with_range(range: &str, tag: &str) -> (String, std::path::PathBuf, tempfile::TempDir) {
    let text = std::fs::read_to_string(scene_path("panda-lever-door")).unwrap();
    let pre = "preshape = { panda_finger_joint1 = 0.0175 }";
    assert!(text.contains(pre));
    let text = text.replace(pre, &format!("{pre}\npreshape_range = {range}"));
    let assets = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets");
    let text = text.replace("\"../", &format!("\"{}/", assets.display()));
    let dir = tempfile::Builder::new()
        .prefix(&format!("cage-preshape-{tag}-"))
        .tempdir()
        .unwrap();
    let path = dir.path().join("lever.toml");
    std::fs::write(&path, &text).unwrap();
    (text, path, dir)
}

#[test]
fn a_preshape_range_is_searched_and_each_proposal_cages_at_its_own_preshape() {
    let (_, path, _dir) = lever_with_range("{ panda_finger_joint1 = [0.012, 0.03] }", "search");
    let s = Scene::load(&path, &SceneOptions::default()).unwrap();
    let (lo, hi) = s.preshape_range["panda_finger_joint1"];
    assert!(lo < hi);
    // Seven openings across the range: 24 mm up to 60 mm between the fingers.
    let opts = SeedOptions {
        top: 20,
        preshapes: 7,
        ..SeedOptions::default()
    };
    let p = s.propose_seeds(&opts).unwrap();
    let alone = propose(&s, &s.grasps, &opts).unwrap();
    // More preshapes, more hand poses tried; candidates ranked across them.
    assert!(p.tried > alone.tried, "{} vs {}", p.tried, alone.tried);
    let openings: std::collections::BTreeSet<String> = p
        .candidates
        .iter()
        .map(|c| format!("{:.4}", c.preshape["panda_finger_joint1"]))
        .collect();
    assert!(openings.len() >= 2, "{openings:?}");
    for w in p.candidates.windows(2) {
        assert_ne!(
            cage::seed::rank(&w[0], &w[1]),
            std::cmp::Ordering::Greater,
            "ranked"
        );
    }
    for c in p.candidates.iter().take(4) {
        let v = c.preshape["panda_finger_joint1"];
        assert!((lo..=hi).contains(&v), "{v}");
        // The scene at that opening: the fingers really are that far apart, and the
        // grasp cages there with the robustness the ranking gave it.
        let at = s.with_preshape(&c.preshape).unwrap();
        let f = at
            .robot
            .tree
            .frozen
            .iter()
            .find(|(n, _)| n == "panda_finger_joint1")
            .unwrap();
        assert_eq!(f.1, v);
        let mut cd = at.world.data();
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(3);
        for rho in s.path().points() {
            let verdict = cage_test(&at.world, &c.grasp, rho, &at.grasps.cage, &mut rng, &mut cd);
            assert!(verdict.caged, "at {v}: {rho:?}: {verdict:?}");
        }
        assert_eq!(
            robustness(&at, &c.grasp, &at.grasps, opts.robust_copies, opts.seed),
            c.robust
        );
    }
    // The best across openings is no worse than the best at the scene's own opening.
    assert_ne!(
        cage::seed::rank(&p.candidates[0], &alone.candidates[0]),
        std::cmp::Ordering::Greater
    );
}

#[test]
fn a_bad_preshape_range_is_named() {
    let (text, path, _dir) = lever_with_range("{ panda_finger_joint1 = [0.012, 0.03] }", "bad");
    let dir = path.parent().unwrap().to_path_buf();
    for (range, want) in [
        ("{ panda_joint1 = [0.0, 0.1] }", "is not a hand joint"),
        ("{ panda_finger_joint1 = [0.03, 0.01] }", "is not a range"),
    ] {
        let bad = text.replace(
            "preshape_range = { panda_finger_joint1 = [0.012, 0.03] }",
            &format!("preshape_range = {range}"),
        );
        assert_ne!(bad, text);
        let e = Scene::from_toml(&bad, dir.join("bad.toml"), &SceneOptions::default())
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("bad.toml") && e.contains("[robot] preshape_range") && e.contains(want),
            "{e}"
        );
    }
}

#[test]
fn a_hand_without_links_or_geometry_is_named() {
    let (text, path, _dir) = lever_with_range("{ panda_finger_joint1 = [0.012, 0.03] }", "hand");
    let hands =
        "hand_links = [\"panda_grasp\", \"panda_hand\", \"panda_finger1\", \"panda_finger2\"]";
    assert!(text.contains(hands));
    // An empty list: refused at load, naming the field.
    let e = Scene::from_toml(
        &text.replace(hands, "hand_links = []"),
        &path,
        &SceneOptions::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("hand links") && e.contains("empty"), "{e}");
    // A hand whose only link has no shapes: seeds and grasp sets are refused, naming it.
    let s = Scene::from_toml(
        &text.replace(hands, "hand_links = [\"panda_grasp\"]"),
        &path,
        &SceneOptions::default(),
    )
    .unwrap();
    let e = propose(&s, &s.grasps, &SeedOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("panda_grasp") && e.contains("no collision geometry"),
        "{e}"
    );
    let e = cage::grasp::GraspSet::generate(&s, &s.seed_grasp, &s.grasps, 0, &NoProgress)
        .unwrap_err()
        .to_string();
    assert!(e.contains("no collision geometry"), "{e}");
}
