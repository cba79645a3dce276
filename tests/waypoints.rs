//! Tasks in two object joints along a waypoint path (`panda-lever-door`: turn the lever,
//! then open the door holding it): the planners stay on the path and pass every waypoint,
//! the validator refuses a plan that leaves it, stages follow it backwards, and bad
//! waypoints are named.

mod common;

use cage::grasp::GraspSet;
use cage::planning::{
    FailureKind, Plan, PlanRequest, PlannerKind, Termination, ValidationOptions, plan, validate,
};
use cage::scene::{Scene, SceneOptions};
use common::scene_path;

fn lever() -> (Scene, GraspSet) {
    let s = Scene::load(scene_path("panda-lever-door"), &SceneOptions::default()).unwrap();
    let g = GraspSet::load(&s, &s.grasp_cache_path().unwrap()).unwrap();
    (s, g)
}

fn run(s: &Scene, g: &GraspSet, kind: PlannerKind, seed: u64) -> Plan {
    let mut req = PlanRequest::new(kind, &s.planner);
    req.seed = seed;
    req.settings.time_limit = 30.0;
    plan(s, g, &req, &Termination::new(None, None)).unwrap()
}

/// Distance from `rho` to the polyline through `points` (written here, apart from the
/// library's path code).
fn off_polyline(points: &[Vec<f64>], rho: &[f64]) -> f64 {
    points
        .windows(2)
        .map(|w| {
            let (a, b) = (&w[0], &w[1]);
            let ab: f64 = a.iter().zip(b).map(|(x, y)| (y - x).powi(2)).sum();
            let t: f64 = a
                .iter()
                .zip(b)
                .zip(rho)
                .map(|((x, y), r)| (y - x) * (r - x))
                .sum::<f64>()
                / ab;
            let t = t.clamp(0.0, 1.0);
            a.iter()
                .zip(b)
                .zip(rho)
                .map(|((x, y), r)| (x + t * (y - x) - r).powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn the_scene_is_a_two_joint_task_along_three_waypoints() {
    let (s, _) = lever();
    assert_eq!(s.object.dof(), 2);
    assert_eq!(s.start, vec![0.0, 0.0]);
    assert_eq!(s.via, vec![vec![0.7, 0.0]]);
    assert_eq!(s.goal, vec![0.7, 0.6]);
    let levels = s.levels();
    // 0.7 in 14 steps of 0.05, then 0.6 in 12; the corner once, exactly.
    assert_eq!(levels.len(), 1 + 14 + 12);
    assert_eq!(levels[14], vec![0.7, 0.0]);
    let points = s.path().points().to_vec();
    assert!(levels.iter().all(|l| off_polyline(&points, l) < 1e-12));
}

#[test]
fn every_planner_solves_and_stays_on_the_path_through_the_corner() {
    let (s, g) = lever();
    let points = s.path().points().to_vec();
    for kind in [
        PlannerKind::Discrete,
        PlannerKind::Randomized,
        PlannerKind::Fixed,
    ] {
        let p = run(&s, &g, kind, 0);
        assert!(p.status.is_solved(), "{kind}: {:?}", p.status);
        let r = validate(&s, &g, &p, &ValidationOptions::from(&s.planner));
        assert!(r.is_valid(), "{kind}: {r}");
        assert_eq!(p.steps.first().unwrap().rho, s.start);
        assert_eq!(p.steps.last().unwrap().rho, s.goal);
        // Every step on the path, and the corner itself a step: no edge cuts it.
        for st in &p.steps {
            assert!(
                off_polyline(&points, &st.rho) < 1e-9,
                "{kind}: {:?}",
                st.rho
            );
        }
        assert!(
            p.steps.iter().any(|st| st.rho == vec![0.7, 0.0]),
            "{kind}: the lever is turned fully before the door moves"
        );
        // The lever turns first: until the corner the door stays shut.
        let corner = p
            .steps
            .iter()
            .position(|st| st.rho == vec![0.7, 0.0])
            .unwrap();
        assert!(
            p.steps[..corner].iter().all(|st| st.rho[1] == 0.0),
            "{kind}"
        );
        assert!(
            p.steps[corner..]
                .iter()
                .all(|st| (st.rho[0] - 0.7).abs() < 1e-12),
            "{kind}"
        );
    }
}

#[test]
fn the_randomized_planner_on_the_path_is_deterministic() {
    let (s, g) = lever();
    let a = run(&s, &g, PlannerKind::Randomized, 7);
    let b = run(&s, &g, PlannerKind::Randomized, 7);
    assert!(a.status.is_solved(), "{:?}", a.status);
    assert_eq!(a.steps, b.steps);
    assert_eq!(a.stats.expansions, b.stats.expansions);
}

#[test]
fn the_validator_refuses_a_plan_that_leaves_the_path_or_cuts_the_corner() {
    let (s, g) = lever();
    let p = run(&s, &g, PlannerKind::Discrete, 0);
    let corner = p
        .steps
        .iter()
        .position(|st| st.rho == vec![0.7, 0.0])
        .unwrap();
    let opts = ValidationOptions::from(&s.planner);
    // A step off the path (the door opened before the lever is fully turned).
    let mut off = p.clone();
    off.steps[corner - 1].rho = vec![0.65, 0.02];
    let r = validate(&s, &g, &off, &opts);
    let f = r
        .failures
        .iter()
        .find(|f| f.kind == FailureKind::OffPath)
        .unwrap_or_else(|| panic!("{r}"));
    assert_eq!(f.step, corner - 1, "{r}");
    // The corner dropped: the straight edge between its neighbours cuts it.
    let mut cut = p.clone();
    cut.steps.remove(corner);
    let r = validate(&s, &g, &cut, &opts);
    let f = r
        .failures
        .iter()
        .find(|f| f.kind == FailureKind::OffPath)
        .unwrap_or_else(|| panic!("{r}"));
    assert_eq!(
        f.step, corner,
        "the edge ending at the old corner's index: {r}"
    );
    assert!(f.detail.contains("edge"), "{}", f.detail);
    // The untouched plan has no such failure.
    assert!(validate(&s, &g, &p, &opts).is_valid());
}

#[test]
fn a_close_stage_follows_the_path_backwards() {
    let (s, _) = lever();
    let back = s.with_task(s.goal.clone(), s.start.clone()).unwrap();
    assert_eq!(back.via, vec![vec![0.7, 0.0]]);
    assert_eq!(back.start, vec![0.7, 0.6]);
    assert_eq!(back.goal, vec![0.0, 0.0]);
    // Part of the path: from the middle of the door's swing back to the corner and on.
    let part = s.with_task(vec![0.7, 0.3], vec![0.35, 0.0]).unwrap();
    assert_eq!(part.via, vec![vec![0.7, 0.0]]);
    // Off the path: straight.
    let straight = s.with_task(vec![0.2, 0.2], vec![0.0, 0.0]).unwrap();
    assert!(straight.via.is_empty());
}

fn with_task(text: &str) -> String {
    let base = std::fs::read_to_string(scene_path("panda-lever-door")).unwrap();
    let start = base.find("[task]").unwrap();
    let end = start + base[start..].find("\n\n").unwrap();
    base[..start].to_string() + text + &base[end..]
}

fn load_error(text: &str) -> String {
    let dir = tempfile::Builder::new()
        .prefix("cage-waypoints-")
        .tempdir()
        .unwrap();
    let f = dir.path().join("bad.toml");
    let abs = scene_path("panda-lever-door")
        .parent()
        .unwrap()
        .display()
        .to_string();
    std::fs::write(&f, text.replace("\"../", &format!("\"{abs}/../"))).unwrap();
    let e = Scene::load(&f, &SceneOptions::default())
        .err()
        .map(|e| e.to_string())
        .expect("the scene is refused");
    assert!(e.contains("bad.toml"), "names the file: {e}");
    e
}

#[test]
fn bad_waypoints_are_named() {
    let e = load_error(&with_task(
        "[task]\nwaypoints = [[0.0, 0.0], [0.9, 0.0], [0.9, 0.6]]",
    ));
    assert!(
        e.contains("task.waypoints[1]") && e.contains("door_lever") && e.contains("0.9"),
        "a waypoint outside the lever's limits: {e}"
    );
    let e = load_error(&with_task("[task]\nwaypoints = [[0.0], [0.7]]"));
    assert!(
        e.contains("task.waypoints[0]") && e.contains("door_lever"),
        "one value for a two-joint object: {e}"
    );
    let e = load_error(&with_task("[task]\nwaypoints = [[0.0, 0.0]]"));
    assert!(e.contains("[task]") && e.contains("at least two"), "{e}");
    let e = load_error(&with_task(
        "[task]\nstart = [0.0, 0.0]\nwaypoints = [[0.0, 0.0], [0.7, 0.0]]",
    ));
    assert!(e.contains("not both"), "{e}");
    let e = load_error(&with_task(
        "[task]\nwaypoints = [[0.0, 0.0], [0.7, 0.0], [0.7, 0.0], [0.7, 0.6]]",
    ));
    assert!(
        e.contains("task.waypoints[2]") && e.contains("repeats"),
        "{e}"
    );
    let e = load_error(&with_task("[task]\ngoal = [0.7, 0.6]"));
    assert!(e.contains("needs `start`"), "{e}");
}
