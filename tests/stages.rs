//! Multi-stage tasks: the paper's Fig. 8 (`wam-cabinet-cup`: open the cabinet, carry a mug
//! in, let go, close it, go home) planned, validated, timed and validated again; the
//! validator catching tampered tasks; bad stages refused before anything is planned.
mod common;

use cage::grasp::GraspSet;
use cage::item::ItemState;
use cage::planning::{
    End, PlanRequest, SegmentKind, Stage, StageKind, Target, TaskPlan, TaskRequest, TaskSettings,
    Termination, ValidationOptions, check_stages, plan_task, time_task, validate_task,
    validate_trajectory,
};
use cage::scene::{Scene, SceneOptions};
use common::scene_path;

fn cup() -> (Scene, GraspSet) {
    let s = Scene::load(scene_path("wam-cabinet-cup"), &SceneOptions::default()).unwrap();
    let g = GraspSet::load(&s, &s.grasp_cache_path().unwrap()).unwrap();
    (s, g)
}

fn request(s: &Scene, stages: Vec<Stage>, seed: u64) -> TaskRequest {
    TaskRequest {
        plan: PlanRequest {
            seed,
            ..PlanRequest::new(s.planner.planner, &s.planner)
        },
        q_start: Some(s.home.clone()),
        stages,
        end: End::Stay,
        settings: TaskSettings::default(),
    }
}

fn plan(s: &Scene, g: &GraspSet, seed: u64) -> TaskPlan {
    let t = plan_task(
        s,
        g,
        &request(s, s.stages.clone(), seed),
        &Termination::new(None, None),
    )
    .unwrap();
    assert!(t.status.is_solved(), "seed {seed}: {:?}", t.status);
    t
}

fn carry_target(s: &Scene) -> cage::Pose {
    s.stages
        .iter()
        .find_map(|st| match &st.kind {
            StageKind::Carry { to, .. } => Some(*to),
            _ => None,
        })
        .unwrap()
}

#[test]
fn the_fig8_task_plans_validates_and_times_on_five_seeds() {
    let (s, g) = cup();
    let o = ValidationOptions::from(&s.planner);
    for seed in 0..5 {
        let t = plan(&s, &g, seed);
        let r = validate_task(&s, &g, &t, Some(&s.home), Some(&s.home), &o);
        assert!(r.is_valid(), "seed {seed}: {r}");
        // Every stage has its segments, in order, and the mug is carried by its own kinds.
        let kinds: Vec<SegmentKind> = t.segments.iter().map(|x| x.kind).collect();
        for k in [
            SegmentKind::Pick,
            SegmentKind::Lift,
            SegmentKind::Place,
            SegmentKind::Release,
        ] {
            assert_eq!(kinds.iter().filter(|&&x| x == k).count(), 1, "{kinds:?}");
        }
        assert_eq!(
            kinds.iter().filter(|&&x| x == SegmentKind::Caging).count(),
            2
        );
        assert_eq!(t.caging.len(), 2);
        let stages: Vec<usize> = t.segments.iter().map(|x| x.stage).collect();
        assert!(stages.windows(2).all(|w| w[0] <= w[1]), "{stages:?}");
        assert_eq!(*stages.last().unwrap(), s.stages.len() - 1);
        // The door ends closed, the mug rests at its target.
        let frames = t.stage_frames(&s);
        assert_eq!(frames.len(), s.stages.len());
        let last = frames.last().unwrap();
        assert_eq!(last.rho, s.start);
        let ItemState::Resting(at) = last.items[0] else {
            panic!("the mug is still held: {:?}", last.items)
        };
        let d = at.inverse() * carry_target(&s);
        assert!(d.translation.vector.norm() < 1e-4 && d.rotation.angle() < 1e-3);
        // Timed: every limit at every sample, every sample collision-free with the mug where
        // it is (in the hand, or resting).
        let traj = time_task(&s, &t, &s.limits).unwrap();
        let r = validate_trajectory(&s, &traj, &t.base, Some(&s.home));
        assert!(r.is_valid(), "seed {seed}: {r}");
        assert_eq!(traj.stages.len(), s.stages.len());
        assert_eq!(traj.items, vec!["mug".to_string()]);
        println!(
            "seed {seed}: {} segments, {:.0} ms, trajectory {:.1} s",
            t.segments.len(),
            t.seconds * 1e3,
            traj.duration()
        );
    }
}

#[test]
fn the_same_seed_gives_the_same_task() {
    let (s, g) = cup();
    let a = plan(&s, &g, 7);
    let b = plan(&s, &g, 7);
    assert_eq!(a.segments, b.segments);
    let steps = |t: &TaskPlan| t.caging.iter().map(|p| p.steps.clone()).collect::<Vec<_>>();
    assert_eq!(steps(&a), steps(&b));
}

#[test]
fn a_tampered_task_fails_validation() {
    let (s, g) = cup();
    let o = ValidationOptions::from(&s.planner);
    let t = plan(&s, &g, 0);
    // The carry's target moved 5 cm: the mug does not end there.
    let mut bad = t.clone();
    for st in &mut bad.stages {
        if let StageKind::Carry { to, .. } = &mut st.kind {
            to.translation.vector.x += 0.05;
        }
    }
    let r = validate_task(&s, &g, &bad, Some(&s.home), None, &o);
    assert!(r.to_string().contains("from its target"), "{r}");
    // Without the pick, the hand takes the mug from afar.
    let mut bad = t.clone();
    let pick = bad
        .segments
        .iter()
        .position(|x| x.kind == SegmentKind::Pick)
        .unwrap();
    bad.segments.remove(pick);
    let r = validate_task(&s, &g, &bad, Some(&s.home), None, &o);
    assert!(!r.is_valid());
    // The carrying motion swapped for the one without the mug (the segment before the pick
    // moved where the mug is): the held mug must be checked against everything.
    let mut bad = t.clone();
    let carry = bad
        .segments
        .iter()
        .position(|x| x.kind == SegmentKind::Free && x.held().is_some())
        .unwrap();
    bad.segments[carry].item = None;
    let r = validate_task(&s, &g, &bad, Some(&s.home), None, &o);
    assert!(!r.is_valid(), "a carrying motion without its item");
    // A stage the plan does not do.
    let mut bad = t.clone();
    bad.stages.push(Stage::move_to(Target::Home));
    let r = validate_task(&s, &g, &bad, Some(&s.home), None, &o);
    assert!(r.to_string().contains("stages"), "{r}");
}

#[test]
fn bad_stages_are_errors_naming_the_stage_and_field() {
    let (s, g) = cup();
    let term = Termination::new(None, None);
    let err = |stages: Vec<Stage>| {
        let e = check_stages(&s, &stages).unwrap_err().to_string();
        let p = plan_task(&s, &g, &request(&s, stages, 0), &term)
            .unwrap_err()
            .to_string();
        assert_eq!(e, p);
        e
    };
    // A close first leaves the door where it is.
    let e = err(vec![Stage::close(s.start.clone())]);
    assert!(
        e.contains("stages[0]") && e.contains("leaves the object"),
        "{e}"
    );
    // An open beyond the hinge's limit.
    let e = err(vec![Stage::open(vec![3.0])]);
    assert!(
        e.contains("stages[0]") && e.contains("right_door_hinge"),
        "{e}"
    );
    // A carry of an item the scene does not have.
    let e = err(vec![Stage::carry("cup", carry_target(&s))]);
    assert!(e.contains("cup") && e.contains("mug"), "{e}");
    // Releasing nothing; opening with the mug in the hand.
    let e = err(vec![Stage::release()]);
    assert!(e.contains("holds nothing"), "{e}");
    let e = err(vec![
        Stage::carry("mug", carry_target(&s)),
        Stage::open(s.goal.clone()),
    ]);
    assert!(
        e.contains("stages[1]") && e.contains("release it first"),
        "{e}"
    );
    // A move to a configuration of the wrong length.
    let e = err(vec![Stage::move_to(Target::Joints(vec![0.0; 3]))]);
    assert!(e.contains("stages[0]") && e.contains("expected 7"), "{e}");
    // A start configuration outside the limits.
    let mut req = request(&s, s.stages.clone(), 0);
    req.q_start = Some(vec![9.0; 7]);
    let e = plan_task(&s, &g, &req, &term).unwrap_err().to_string();
    assert!(
        e.contains("start configuration") && e.contains("limits"),
        "{e}"
    );
}

/// A scene file with one change, loaded (written to a temporary folder, its model paths
/// made absolute).
fn variant(edit: impl Fn(String) -> String) -> cage::Result<Scene> {
    static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let text = std::fs::read_to_string(scene_path("wam-cabinet-cup")).unwrap();
    let assets = scene_path("wam-cabinet-cup")
        .parent()
        .unwrap()
        .parent()
        .unwrap()
        .to_path_buf();
    let n = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let dir = std::env::temp_dir().join(format!("cage-stages-{}-{n}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("variant.toml");
    let text = edit(text).replace("\"../", &format!("\"{}/", assets.display()));
    std::fs::write(&path, text).unwrap();
    let s = Scene::load(&path, &SceneOptions::default());
    std::fs::remove_dir_all(&dir).ok();
    s
}

#[test]
fn bad_stage_and_item_tables_are_scene_errors() {
    let e = variant(|t| t.replace("kind = \"release\"", "kind = \"drop\""))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("stages[2]") && e.contains("drop") && e.contains("release"),
        "{e}"
    );
    let e = variant(|t| t.replace("item = \"mug\"\n", ""))
        .unwrap_err()
        .to_string();
    assert!(e.contains("stages[1]") && e.contains("needs `item`"), "{e}");
    let e = variant(|t| t.replace("to = \"home\"", "to = \"kitchen\""))
        .unwrap_err()
        .to_string();
    assert!(e.contains("stages[4]") && e.contains("kitchen"), "{e}");
    let e = variant(|t| t.replacen("grip = {", "hold = {", 1))
        .unwrap_err()
        .to_string();
    assert!(e.contains("grip") || e.contains("hold"), "{e}");
    // The mug sunk 2 cm into its table: refused when the task is planned, naming both.
    let s = variant(|t| t.replace("xyz = [0.85, 0.12, 0.9]", "xyz = [0.85, 0.12, 0.88]")).unwrap();
    let (_, g) = cup();
    let e = plan_task(
        &s,
        &g,
        &request(&s, s.stages.clone(), 0),
        &Termination::new(None, None),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("mug") && e.contains("side_table"), "{e}");
}

#[test]
fn a_task_that_cages_nothing_needs_no_grasp_set() {
    use cage::planning::{checked_task, needs_grasps};
    let s = Scene::load(scene_path("wam-easy"), &SceneOptions::default()).unwrap();
    let mut away = s.home.clone();
    away[0] += 0.4;
    away[1] += 0.3;
    let stages = vec![
        Stage {
            name: "away".into(),
            kind: StageKind::Move {
                to: Target::Joints(away.clone()),
            },
        },
        Stage {
            name: "back".into(),
            kind: StageKind::Move { to: Target::Home },
        },
    ];
    assert!(!needs_grasps(&stages) && needs_grasps(&[]) && needs_grasps(&s.stages));
    let none = GraspSet::none(&s);
    assert!(none.grasps.is_empty());
    let c = checked_task(
        &s,
        &none,
        &request(&s, stages.clone(), 0),
        Some(&s.limits),
        &Termination::new(None, None),
    )
    .unwrap();
    assert!(c.succeeded(), "{:?} {:?}", c.task.status, c.report);
    assert!(
        c.task
            .segments
            .iter()
            .all(|seg| seg.kind == SegmentKind::Free && seg.grasp.iter().all(Option::is_none))
    );
    let last = c.task.segments.last().unwrap().q.last().unwrap().clone();
    assert_eq!(last, s.home);
    // A caging stage with no grasps is refused, saying why.
    let open = vec![Stage {
        name: "open".into(),
        kind: StageKind::Open { to: s.goal.clone() },
    }];
    let e = checked_task(
        &s,
        &none,
        &request(&s, open, 0),
        None,
        &Termination::new(None, None),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("grasp set") && e.contains("0 grasps"), "{e}");
}
