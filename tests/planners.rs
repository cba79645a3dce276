//! The planners end to end on the bundled scenes: every plan checked by the independent
//! validator; the paper's point (placements where a rigid grasp fails and a caging grasp
//! succeeds); impossible tasks end with a reason; same seed, same plan; bad input.

mod common;

use std::path::PathBuf;

use cage::grasp::GraspSet;
use cage::planning::{
    FailureKind, Plan, PlanRequest, PlanStatus, PlannerKind, Termination, ValidationOptions, plan,
    validate,
};
use cage::scene::{Scene, SceneOptions};
use common::{SCENES, scene_path};
use rayon::prelude::*;

fn scene(name: &str) -> (Scene, GraspSet) {
    let s = Scene::load(scene_path(name), &SceneOptions::default()).unwrap();
    let g = GraspSet::load(&s, &s.grasp_cache_path().unwrap()).unwrap();
    (s, g)
}

/// A base placement: world x, y and yaw.
type Xyw = (f64, f64, f64);

fn run(s: &Scene, g: &GraspSet, kind: PlannerKind, base: Option<Xyw>) -> Plan {
    let mut req = PlanRequest::new(kind, &s.planner);
    req.base = base.map(|(x, y, w)| s.placed_base(x, y, w));
    req.settings.time_limit = 30.0;
    plan(s, g, &req, &Termination::new(None, None)).unwrap()
}

/// Solved, and the validator (with the planner's bounds) finds nothing wrong.
fn assert_valid(s: &Scene, g: &GraspSet, p: &Plan, what: &str) {
    assert!(p.status.is_solved(), "{what}: {:?}", p.status);
    let r = validate(s, g, p, &ValidationOptions::from(&s.planner));
    assert!(r.is_valid(), "{what}: {r}");
    assert_eq!(p.steps.first().unwrap().rho, s.start, "{what}");
    assert_eq!(p.steps.last().unwrap().rho, s.goal, "{what}");
    assert!(g.contact.contains(&p.steps.last().unwrap().grasp), "{what}");
}

#[test]
fn relaxed_planners_solve_every_scene_at_its_nominal_base() {
    for name in SCENES {
        let (s, g) = scene(name);
        for kind in [PlannerKind::Discrete, PlannerKind::Randomized] {
            let p = run(&s, &g, kind, None);
            assert_valid(&s, &g, &p, &format!("{name} {kind}"));
            assert!(p.stats.ik_calls > 0 && p.stats.collision_checks > 0);
        }
        // The baseline holds one grasp; when it solves, its plan is valid too.
        let p = run(&s, &g, PlannerKind::Fixed, None);
        if p.status.is_solved() {
            assert_valid(&s, &g, &p, &format!("{name} fixed"));
            assert_eq!(
                p.grasp_switches(),
                0,
                "{name}: a rigid grasp never switches"
            );
        }
    }
}

#[test]
fn caging_succeeds_where_a_rigid_grasp_fails() {
    // The Manus at its nominal base, and the Puma 0.1 m back from its own.
    let cases: Vec<(&str, Option<Xyw>)> = vec![
        ("manus-door", None),
        ("puma-cupboard", Some((0.0, 0.6, 0.0))),
    ];
    for (name, base) in cases {
        let (s, g) = scene(name);
        let fixed = run(&s, &g, PlannerKind::Fixed, base);
        match &fixed.status {
            PlanStatus::NoSolution { reason } => {
                assert!(reason.contains("no contact grasp held rigidly"), "{reason}")
            }
            other => panic!("{name}: the rigid baseline should fail here: {other:?}"),
        }
        for kind in [PlannerKind::Discrete, PlannerKind::Randomized] {
            let p = run(&s, &g, kind, base);
            assert_valid(&s, &g, &p, &format!("{name} {kind}"));
            assert!(p.grasp_switches() > 0, "{name} {kind}: the hand must slide");
        }
    }
}

#[test]
fn a_goal_out_of_reach_is_no_solution_with_the_step_named() {
    let (s, g) = scene("panda-drawer");
    // Base 3 m from the drawer: nothing is reachable.
    for kind in PlannerKind::ALL {
        let p = run(&s, &g, kind, Some((-3.0, 0.0, 0.0)));
        match &p.status {
            PlanStatus::NoSolution { reason } => {
                assert!(reason.contains("rho"), "{kind}: {reason}")
            }
            other => panic!("{kind}: {other:?}"),
        }
        assert!(p.steps.is_empty());
    }
}

/// A task with waypoints whose start no grasp reaches (the lever's handle at rest, from a base
/// where the arm reaches the open door but not the closed lever): every planner proves it at
/// that waypoint, with no search — the randomized planner, searching back from the goal,
/// used to time out there.
#[test]
fn a_waypoint_out_of_reach_is_no_solution_before_any_search() {
    let (s, g) = scene("panda-lever-door");
    for kind in PlannerKind::ALL {
        let p = run(&s, &g, kind, Some((-0.2466, -0.3298, 0.0463)));
        match &p.status {
            PlanStatus::NoSolution { reason } => assert!(
                reason
                    .contains("no grasp has a collision-free IK solution at rho = [0.000, 0.000]"),
                "{kind}: {reason}"
            ),
            other => panic!("{kind}: {other:?}"),
        }
        assert_eq!(p.stats.expansions, 0, "{kind}");
    }
}

/// The scene file with extra TOML appended, written beside the bundled scenes' folder
/// structure (absolute URDF paths) in a temporary folder.
fn scene_with(name: &str, extra: &str, tag: &str) -> Scene {
    let src = scene_path(name);
    let dir = std::env::temp_dir().join(format!("cage-planners-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let assets: PathBuf = src.parent().unwrap().parent().unwrap().to_path_buf();
    let text = std::fs::read_to_string(&src)
        .unwrap()
        .replace("\"../", &format!("\"{}/", assets.display()));
    // Obstacles must come before the tables that follow them: insert after [object].
    let text = text.replacen("[task]", &format!("{extra}\n[task]"), 1);
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, text).unwrap();
    let s = Scene::load(&path, &SceneOptions::default()).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    s
}

#[test]
fn a_post_in_the_doors_swing_is_an_invalid_task_naming_the_pair() {
    // A post where the Manus door's lever passes at about 25 degrees: the door itself runs
    // into it, so no robot placement can do the task.
    let (s0, g) = scene("manus-door");
    let mut obj = s0.object.data();
    let handle = s0.object.task_frame(&[0.45], &mut obj).translation.vector;
    let extra = format!(
        "[[obstacles]]\nname = \"post\"\nbox = [0.12, 0.12, 2.0]\npose = {{ xyz = [{}, {}, 1.0] }}\n",
        handle.x, handle.y
    );
    let s = scene_with("manus-door", &extra, "blocked");
    let g = GraspSet {
        geometry_hash: cage::grasp::geometry_hash(&s),
        ..g
    };
    // `cage check`'s report says so.
    let c = s
        .check()
        .task
        .collision
        .expect("the check sees the door hit the post");
    assert_eq!(c.obstacle, "post");
    assert!(c.rho[0] > 0.0 && c.rho[0] < 0.45, "{c:?}");
    for kind in PlannerKind::ALL {
        let p = run(&s, &g, kind, None);
        match &p.status {
            PlanStatus::InvalidTask { reason } => {
                assert!(
                    reason.contains("post") && reason.contains("door"),
                    "{reason}"
                )
            }
            other => panic!("{kind}: {other:?}"),
        }
        assert!(p.steps.is_empty());
    }
    // A plan that is valid without the post fails the validator with it, naming the pair.
    let (free, g0) = scene("manus-door");
    let plan = run(&free, &g0, PlannerKind::Discrete, None);
    assert!(plan.status.is_solved());
    assert!(validate(&free, &g0, &plan, &ValidationOptions::default()).is_valid());
    let r = validate(&s, &g, &plan, &ValidationOptions::default());
    let f = r
        .failures
        .iter()
        .find(|f| f.kind == FailureKind::ObjectCollision)
        .expect("the validator sees the door hit the post");
    assert!(f.detail.contains("post"), "{}", f.detail);
}

#[test]
fn a_base_inside_an_obstacle_is_an_invalid_start_naming_the_pair() {
    let (s, g) = scene("puma-cupboard");
    // The Puma's pedestal in the counter.
    for kind in PlannerKind::ALL {
        let p = run(&s, &g, kind, Some((0.95, 0.0, 0.0)));
        match &p.status {
            PlanStatus::InvalidStart { reason } => {
                assert!(
                    reason.contains("puma_base") && reason.contains("counter"),
                    "{reason}"
                )
            }
            other => panic!("{kind}: {other:?}"),
        }
    }
}

#[test]
fn same_seed_same_plan_on_one_and_two_threads() {
    let (s, g) = scene("manus-door");
    let seeds: Vec<u64> = (0..4).collect();
    let once = |seed: u64| {
        let mut req = PlanRequest::new(PlannerKind::Randomized, &s.planner);
        req.seed = seed;
        req.settings.time_limit = 0.0;
        req.settings.max_expansions = Some(5000);
        plan(&s, &g, &req, &Termination::new(None, None)).unwrap()
    };
    let serial: Vec<Plan> = seeds.iter().map(|&k| once(k)).collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let parallel: Vec<Plan> = pool.install(|| seeds.par_iter().map(|&k| once(k)).collect());
    for (a, b) in serial.iter().zip(&parallel) {
        assert!(a.status.is_solved());
        assert_eq!(a.steps, b.steps);
        assert_eq!(a.stats.expansions, b.stats.expansions);
        assert_eq!(a.stats.ik_calls, b.stats.ik_calls);
    }
    // Different seeds explore differently.
    assert!(
        serial.windows(2).any(|w| w[0].steps != w[1].steps),
        "the seed changes the randomized search"
    );
    // The discrete planner has no randomness at all.
    let d1 = run(&s, &g, PlannerKind::Discrete, None);
    let d2 = run(&s, &g, PlannerKind::Discrete, None);
    assert_eq!(d1.steps, d2.steps);
}

#[test]
fn a_planned_path_tampered_with_fails_validation_at_that_step() {
    let (s, g) = scene("puma-cupboard");
    let p = run(&s, &g, PlannerKind::Discrete, None);
    assert_valid(&s, &g, &p, "puma discrete");
    let o = ValidationOptions::from(&s.planner);
    let mut t = p.clone();
    t.steps[10].grasp = (t.steps[10].grasp + 1) % g.grasps.len();
    let r = validate(&s, &g, &t, &o);
    assert!(
        r.failures
            .iter()
            .any(|f| f.step == 10 && f.kind == FailureKind::OffGraspSet),
        "{r}"
    );
    // The arm teleported: step 20 given step 30's configuration.
    let mut t = p.clone();
    t.steps[20].q = t.steps[30].q.clone();
    let r = validate(&s, &g, &t, &o);
    let at = |k: usize| -> Vec<FailureKind> {
        r.failures
            .iter()
            .filter(|f| f.step == k)
            .map(|f| f.kind)
            .collect()
    };
    assert!(at(20).contains(&FailureKind::OffGraspSet), "{r}");
    assert!(at(20).contains(&FailureKind::JointJump), "{r}");
    assert!(at(21).contains(&FailureKind::JointJump), "{r}");
    assert!(
        r.failures.iter().all(|f| f.step == 20 || f.step == 21),
        "nothing else: {r}"
    );
}

#[test]
fn plans_round_trip_through_their_files() {
    let (s, g) = scene("panda-drawer");
    let p = run(&s, &g, PlannerKind::Randomized, None);
    let back = Plan::from_json(&p.to_json(), "mem").unwrap();
    assert_eq!(back, p);
    assert!(validate(&s, &g, &back, &ValidationOptions::default()).is_valid());
    let csv = p.to_csv(&s.object.tree.joint_names());
    assert_eq!(csv.lines().count(), p.steps.len() + 1);
}

#[test]
fn bad_input_is_an_error_naming_what_is_wrong() {
    // A grasp file for other geometry is refused.
    let (wam, _) = scene("wam-easy");
    let panda = Scene::load(scene_path("panda-drawer"), &SceneOptions::default()).unwrap();
    let e = GraspSet::load(&wam, &panda.grasp_cache_path().unwrap()).unwrap_err();
    assert!(
        e.to_string().contains("other hand or object geometry"),
        "{e}"
    );
    // Options out of range, and a non-finite base.
    let (s, g) = scene("panda-drawer");
    let mut req = PlanRequest::new(PlannerKind::Discrete, &s.planner);
    req.settings.bounds.epsilon2 = -1.0;
    let e = plan(&s, &g, &req, &Termination::new(None, None)).unwrap_err();
    assert!(e.to_string().contains("epsilon2"), "{e}");
    let mut req = PlanRequest::new(PlannerKind::Discrete, &s.planner);
    req.base = Some(s.placed_base(f64::NAN, 0.0, 0.0));
    let e = plan(&s, &g, &req, &Termination::new(None, None)).unwrap_err();
    assert!(e.to_string().contains("base"), "{e}");
    assert!(
        PlannerKind::parse("rrt")
            .unwrap_err()
            .to_string()
            .contains("rrt")
    );
}

#[test]
fn a_cancelled_or_exhausted_budget_is_a_timeout() {
    let (s, g) = scene("wam-easy");
    let term = Termination::new(None, None);
    term.cancel
        .store(true, std::sync::atomic::Ordering::Relaxed);
    let req = PlanRequest::new(PlannerKind::Randomized, &s.planner);
    let p = plan(&s, &g, &req, &term).unwrap();
    assert!(matches!(&p.status, PlanStatus::Timeout { reason } if reason.contains("cancelled")));
    let mut req = PlanRequest::new(PlannerKind::Discrete, &s.planner);
    req.settings.max_expansions = Some(3);
    let p = plan(&s, &g, &req, &Termination::new(None, None)).unwrap();
    assert!(
        matches!(&p.status, PlanStatus::Timeout { reason } if reason.contains("expansion limit of 3")),
        "{:?}",
        p.status
    );
}

/// The smoother keeps every plan valid and never adds switches; over seeds, on every scene,
/// for both relaxed planners. Prints before/after for the notes.
#[test]
fn smoothing_keeps_plans_valid_and_never_adds_switches() {
    let mut lines = Vec::new();
    for name in SCENES {
        let (s, g) = scene(name);
        for kind in [PlannerKind::Discrete, PlannerKind::Randomized] {
            for seed in 0..3 {
                let mut req = PlanRequest::new(kind, &s.planner);
                req.seed = seed;
                req.settings.time_limit = 30.0;
                let p = plan(&s, &g, &req, &Termination::new(None, None)).unwrap();
                if !p.status.is_solved() {
                    continue;
                }
                let (q, r) = cage::planning::smooth(&s, &g, &p, &req).unwrap();
                assert_valid(&s, &g, &q, &format!("{name} {kind} seed {seed} smoothed"));
                assert!(
                    r.switches_after <= r.switches_before,
                    "{name} {kind}: {r:?}"
                );
                assert_eq!(r.switches_after, q.grasp_switches());
                assert_eq!(q.steps.len(), p.steps.len());
                // Fewer switches, or as many on a path no longer.
                assert!(
                    r.switches_after < r.switches_before
                        || r.length_after <= r.length_before + 1e-9,
                    "{name} {kind}: {r:?}"
                );
                lines.push(format!(
                    "{name} {kind} seed {seed}: switches {} -> {}, length {:.2} -> {:.2} rad ({:.1} ms)",
                    r.switches_before,
                    r.switches_after,
                    r.length_before,
                    r.length_after,
                    r.seconds * 1e3
                ));
            }
        }
    }
    assert!(
        lines.len() >= 20,
        "too few solved plans to mean anything: {}",
        lines.len()
    );
    println!("{}", lines.join("\n"));
}

#[test]
fn a_randomized_search_that_stops_progressing_stops_before_its_limit() {
    // WAM-easy at a placement where the trees stall: with a patience of 50 expansions and
    // `stall_trees = 1` the search ends on its own, as a timeout saying it stalled, well
    // before the 2,000-expansion limit that it runs into with `stall_trees = 0`.
    let (s, g) = scene("wam-easy");
    let at = |trees: usize| {
        let mut req = PlanRequest::new(PlannerKind::Randomized, &s.planner);
        req.base = Some(s.placed_base(
            -0.09418614126418112,
            0.05106630720839603,
            0.3955515754152834,
        ));
        req.settings.randomized.stall_expansions = 50;
        req.settings.randomized.stall_trees = trees;
        req.settings.max_expansions = Some(2000);
        plan(&s, &g, &req, &Termination::new(None, None)).unwrap()
    };
    let p = at(1);
    match &p.status {
        PlanStatus::Timeout { reason } => {
            assert!(reason.starts_with("the search stalled"), "{reason}");
            assert!(reason.contains("tree in a row stalled"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
    assert!(p.stats.expansions < 2000, "{}", p.stats.expansions);
    let q = at(0);
    assert!(
        matches!(&q.status, PlanStatus::Timeout { reason } if reason.contains("expansion limit of 2000")),
        "{:?}",
        q.status
    );
    assert_eq!(q.stats.expansions, 2000);
}

#[test]
fn a_randomized_search_without_progress_for_its_patience_stops_the_same_way_each_time() {
    // WAM-easy at a placement where the search stops progressing for a long while: with a
    // patience of 100 expansions it stops as stalled, long before the search without one
    // (patience 0) ends, at the same expansion every time (the rule counts expansions, not
    // seconds), and only after at least as many fruitless expansions as the rule asks for.
    let (s, g) = scene("wam-easy");
    let at = |patience: usize| {
        let mut req = PlanRequest::new(PlannerKind::Randomized, &s.planner);
        req.base = Some(s.placed_base(
            -0.09418614126418112,
            0.05106630720839603,
            0.3955515754152834,
        ));
        req.settings.randomized.patience = patience;
        req.settings.max_expansions = Some(20_000);
        req.settings.time_limit = 0.0;
        plan(&s, &g, &req, &Termination::new(None, None)).unwrap()
    };
    let p = at(100);
    let PlanStatus::Timeout { reason } = &p.status else {
        panic!("{:?}", p.status);
    };
    assert!(
        reason.starts_with("stalled: no progress in the last"),
        "{reason}"
    );
    assert!(reason.contains("(patience 100)"), "{reason}");
    // "the last K of N expansions": K > max(100, N − K).
    let nums: Vec<usize> = reason
        .split(|c: char| !c.is_ascii_digit())
        .filter_map(|w| w.parse().ok())
        .collect();
    let (k, n) = (nums[0], nums[1]);
    assert_eq!(n, p.stats.expansions, "{reason}");
    assert!(k > 100 && k > n - k, "{reason}");
    assert!(n < 20_000, "{n}");
    let again = at(100);
    assert_eq!(again.stats.expansions, p.stats.expansions);
    assert_eq!(again.stats.ik_calls, p.stats.ik_calls);
    assert_eq!(again.status, p.status);
    // Without a patience the search goes on well past where the rule stops it (here to a
    // plan after many more expansions, with the hook's grasp set; before it, to the limit).
    let unbounded = at(0);
    assert!(
        unbounded.stats.expansions > 2 * p.stats.expansions,
        "{} vs {}: {:?}",
        unbounded.stats.expansions,
        p.stats.expansions,
        unbounded.status
    );
    // At every scene's nominal base the default patience changes no plan.
    for name in SCENES {
        let (s, g) = scene(name);
        let mut req = PlanRequest::new(PlannerKind::Randomized, &s.planner);
        req.settings.time_limit = 30.0;
        assert_eq!(req.settings.randomized.patience, 2000, "{name}");
        let patient = plan(&s, &g, &req, &Termination::new(None, None)).unwrap();
        req.settings.randomized.patience = 0;
        let free = plan(&s, &g, &req, &Termination::new(None, None)).unwrap();
        assert_eq!(patient.status, free.status, "{name}");
        assert_eq!(patient.steps, free.steps, "{name}");
        assert_eq!(patient.stats.expansions, free.stats.expansions, "{name}");
    }
}

#[test]
fn the_discrete_search_forward_from_the_start_finds_what_backward_alone_does_not() {
    // WAM-easy at a placement where the backward search reaches the step next to the start
    // within 50 expansions and then cannot take the last step for thousands more (19,493
    // in a sweep): searching forward from the start as well finds a plan in a few hundred
    // expansions, which the validator accepts; backward alone runs into the limit of 2,000.
    let (s, g) = scene("wam-easy");
    let at = |forward: bool| {
        let mut req = PlanRequest::new(PlannerKind::Discrete, &s.planner);
        req.base = Some(s.placed_base(-0.0942, 0.0511, 0.3956));
        req.settings.discrete.forward = forward;
        req.settings.max_expansions = Some(2000);
        req.settings.time_limit = 0.0;
        plan(&s, &g, &req, &Termination::new(None, None)).unwrap()
    };
    let both = at(true);
    assert_valid(&s, &g, &both, "forward and backward");
    assert!(both.stats.expansions < 2000, "{}", both.stats.expansions);
    let back = at(false);
    assert!(
        matches!(&back.status, PlanStatus::Timeout { reason }
            if reason.contains("expansion limit of 2000") && !reason.contains("forward")),
        "{:?}",
        back.status
    );
    // At the nominal base the backward search's first 300 expansions suffice: the plan is
    // the same with or without the forward search.
    let nominal = |forward: bool| {
        let mut req = PlanRequest::new(PlannerKind::Discrete, &s.planner);
        req.settings.discrete.forward = forward;
        req.settings.time_limit = 0.0;
        plan(&s, &g, &req, &Termination::new(None, None)).unwrap()
    };
    let (a, b) = (nominal(true), nominal(false));
    assert_valid(&s, &g, &a, "nominal");
    assert_eq!(a.steps, b.steps);
    assert_eq!(a.stats.expansions, b.stats.expansions);
}

#[test]
fn the_fixed_baseline_asks_no_ik_or_edge_question_twice() {
    // WAM-easy at the placement where the baseline's success takes longest of a
    // 400-placement sweep (seed 0): its search walks back down the same chains after failed
    // edges. With its answers remembered it asks each IK and edge question once: 14,924
    // expansions with 41,186 IK calls and 45,344 collision checks (measured 2026-12-22 with
    // the hook preshape; without the memo the same course asked several times as many, as
    // the WAM's earlier grasp set showed: 39,601 expansions, 96,582 IK calls and 450,008
    // collision checks before, under 20,000 and 30,000 after). The course (expansions, plan)
    // is pinned, and the questions may not grow.
    let (s, g) = scene("wam-easy");
    let mut req = PlanRequest::new(PlannerKind::Fixed, &s.planner);
    req.base = Some(s.placed_base(0.36669670279887423, 0.446105978940797, 0.20214517188786418));
    req.settings.time_limit = 0.0;
    let p = plan(&s, &g, &req, &Termination::new(None, None)).unwrap();
    assert_valid(&s, &g, &p, "fixed at the placement");
    assert_eq!(p.grasp_switches(), 0);
    assert_eq!(p.stats.expansions, 14_924);
    assert!(p.stats.ik_calls <= 41_186, "{}", p.stats.ik_calls);
    assert!(
        p.stats.collision_checks <= 45_344,
        "{}",
        p.stats.collision_checks
    );
}
