//! The plan validator on a plan built by hand (the Panda pulling the drawer, grasps changed
//! greedily, a contact grasp at the goal), and on tampered copies of it; plan files.

mod common;

use cage::grasp::GraspSet;
use cage::ik::{IkSolver, IkWorkspace, collision_free};
use cage::math::{pose_distance, pose_distance_sq};
use cage::planning::{FailureKind, Plan, PlanStats, PlanStatus, Step, ValidationOptions, validate};
use cage::scene::{Scene, SceneOptions};
use cage::{Pose, Real};
use common::scene_path;

fn setup() -> (Scene, GraspSet, Plan) {
    let s = Scene::load(scene_path("panda-drawer"), &SceneOptions::default()).unwrap();
    let set = GraspSet::load(&s, &s.grasp_cache_path().unwrap()).unwrap();
    let (dt, da) = pose_distance(&set.grasps[0], &s.seed_grasp);
    assert!(dt < 1e-9 && da < 1e-6, "the set starts from the seed grasp");
    let ik = s.ik().unwrap();
    let n = ((s.goal[0] - s.start[0]) / s.step).ceil() as usize;
    let mut ws = IkWorkspace::new(&s.robot);
    let mut steps: Vec<Step> = Vec::new();
    let mut prev = s.home.clone();
    for i in 0..=n {
        let rho = vec![s.start[0] + (s.goal[0] - s.start[0]) * i as Real / n as Real];
        let task = s.object.task_frame(&rho, &mut s.object.data());
        // Greedy and without backtracking (a test fixture, not a planner): keep the current
        // grasp if the arm follows it, else the nearest grasp (in the grasp metric) it can
        // reach within the continuity bounds; a contact grasp at the goal.
        let current = steps.last().map(|st: &Step| st.grasp).unwrap_or(0);
        let pool: Vec<usize> = if i < n {
            (0..set.grasps.len()).collect()
        } else {
            set.contact.clone()
        };
        let mut candidates = pool;
        candidates.sort_by(|a, b| {
            pose_distance_sq(&set.grasps[*a], &set.grasps[current], 0.4).total_cmp(
                &pose_distance_sq(&set.grasps[*b], &set.grasps[current], 0.4),
            )
        });
        candidates.truncate(40);
        let mut found = None;
        for g in candidates {
            let target = s.base_pose.inverse() * task * set.grasps[g];
            let mut cd = s.world.data();
            let mut free = collision_free(&s.world, &s.base_pose, &rho, &mut cd);
            let mut q = vec![0.0; 7];
            if ik
                .solve_near(&target, &prev, &mut ws, &mut free, &mut q)
                .solved
                && (i == 0 || dist(&q, &prev) < 0.3)
            {
                found = Some((g, q));
                break;
            }
        }
        let (g, q) = found.unwrap_or_else(|| panic!("no continuous step at {i}"));
        prev = q.clone();
        steps.push(Step { rho, q, grasp: g });
    }
    let plan = Plan {
        scene: s.name.clone(),
        fingerprint: String::new(),
        status: PlanStatus::Solved,
        steps,
        base: s.base_pose,
        joint_names: s.robot.tree.joint_names(),
        planner: "hand-built (test)".into(),
        seed: 0,
        stats: PlanStats::default(),
    };
    (s, set, plan)
}

fn dist(a: &[Real], b: &[Real]) -> Real {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<Real>()
        .sqrt()
}

fn kinds_at(r: &cage::planning::Report, step: usize) -> Vec<FailureKind> {
    r.failures
        .iter()
        .filter(|f| f.step == step)
        .map(|f| f.kind)
        .collect()
}

#[test]
fn a_hand_built_plan_validates() {
    let (s, set, plan) = setup();
    let r = validate(&s, &set, &plan, &ValidationOptions::default());
    assert!(r.is_valid(), "{r}");
    assert_eq!(plan.steps.len(), 16);
}

#[test]
fn tampered_plans_fail_with_the_step_named() {
    let (s, set, plan) = setup();
    let o = ValidationOptions::default();
    // One step moved off the grasp set.
    let mut p = plan.clone();
    p.steps[5].q[0] += 0.05;
    let r = validate(&s, &set, &p, &o);
    assert!(kinds_at(&r, 5).contains(&FailureKind::OffGraspSet), "{r}");
    assert!(
        r.failures.iter().all(|f| f.step == 5 || f.step == 6),
        "only the moved step and its edges: {r}"
    );
    // One step pushed into collision: the hand 3 cm down into the drawer at step 7.
    let mut p = plan.clone();
    let task = s.object.task_frame(&p.steps[7].rho, &mut s.object.data());
    let deep = s.base_pose.inverse()
        * task
        * set.grasps[p.steps[7].grasp]
        * Pose::translation(0.0, 0.0, 0.03);
    let mut ws = IkWorkspace::new(&s.robot);
    let mut q = vec![0.0; 7];
    assert!(
        s.ik()
            .unwrap()
            .solve_near(&deep, &p.steps[7].q, &mut ws, &mut |_| true, &mut q)
            .solved
    );
    p.steps[7].q = q;
    let r = validate(&s, &set, &p, &o);
    assert!(kinds_at(&r, 7).contains(&FailureKind::Collision), "{r}");
    assert!(
        r.failures
            .iter()
            .any(|f| f.kind == FailureKind::Collision && f.detail.contains("drawer")),
        "{r}"
    );
    // The goal not reached.
    let mut p = plan.clone();
    p.steps.pop();
    let r = validate(&s, &set, &p, &o);
    assert!(
        kinds_at(&r, p.steps.len() - 1).contains(&FailureKind::GoalMismatch),
        "{r}"
    );
    // A last grasp that is not a contact grasp.
    let mut p = plan.clone();
    let last = p.steps.len() - 1;
    p.steps[last].grasp = (0..set.grasps.len())
        .find(|g| !set.contact.contains(g))
        .expect("a non-contact grasp");
    assert!(kinds_at(&validate(&s, &set, &p, &o), last).contains(&FailureKind::NotContact));
    // Straight from start to goal: the arm jumps (ε2); the hand moves 0.3 m, inside the
    // reference's loose ε1 = 0.2 (squared metric) but not inside a tight one.
    let mut p = plan.clone();
    p.steps = vec![plan.steps[0].clone(), plan.steps.last().unwrap().clone()];
    let r = validate(&s, &set, &p, &o);
    assert!(kinds_at(&r, 1).contains(&FailureKind::JointJump), "{r}");
    let tight = ValidationOptions {
        epsilon1: 0.01,
        ..o.clone()
    };
    assert!(kinds_at(&validate(&s, &set, &p, &tight), 1).contains(&FailureKind::HandJump));
    // A joint beyond its limit, and a grasp index outside the set.
    let mut p = plan.clone();
    p.steps[3].q[5] = 3.9;
    p.steps[4].grasp = 10_000;
    let r = validate(&s, &set, &p, &o);
    assert!(kinds_at(&r, 3).contains(&FailureKind::JointLimits), "{r}");
    assert!(kinds_at(&r, 4).contains(&FailureKind::GraspIndex), "{r}");
    // Wrong start.
    let mut p = plan.clone();
    p.steps[0].rho[0] = 0.1;
    assert!(kinds_at(&validate(&s, &set, &p, &o), 0).contains(&FailureKind::StartMismatch));
}

#[test]
fn plan_files_round_trip() {
    let (s, set, plan) = setup();
    let text = plan.to_json();
    assert!(
        text.contains("\"format\": \"cage-plan\"")
            && text.contains("\"result\": {")
            && text.contains("\"status\": \"solved\"")
    );
    let back = Plan::from_json(&text, "<test>").unwrap();
    assert_eq!(back.steps, plan.steps);
    let (dt, da) = pose_distance(&back.base, &plan.base);
    assert!(dt < 1e-12 && da < 1e-9);
    assert!(validate(&s, &set, &back, &ValidationOptions::default()).is_valid());
    let csv = plan.to_csv(&s.object.tree.joint_names());
    let header = csv.lines().next().unwrap();
    assert_eq!(
        header,
        "step,drawer_slide,panda_joint1,panda_joint2,panda_joint3,panda_joint4,panda_joint5,panda_joint6,panda_joint7,grasp"
    );
    assert_eq!(csv.lines().count(), plan.steps.len() + 1);
    assert!(
        Plan::from_json(&text.replace("\"version\": 1", "\"version\": 2"), "<test>")
            .unwrap_err()
            .to_string()
            .contains("version 2")
    );
}

/// A plan or trajectory file says which scene it was made for and what that scene was (its
/// fingerprint); handed to another scene, or to the same scene after its obstacles moved, it
/// is refused in one sentence naming both, unless forced (a file that does not say is let
/// through to the validators).
#[test]
fn a_file_made_for_another_scene_is_refused_naming_both() {
    use cage::planning::{MotionFile, PlanRequest, PlannerKind, Termination, plan};
    let (s, g) = common::scene_and_grasps("manus-door");
    let other = common::scene("panda-drawer");
    let p = plan(
        &s,
        &g,
        &PlanRequest::new(PlannerKind::Discrete, &s.planner),
        &Termination::new(None, None),
    )
    .unwrap();
    assert_eq!(p.scene, "manus-door");
    let dir = std::env::temp_dir().join(format!("cage-made-for-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("plan.json");
    p.save(&s, &path).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.contains(&format!("\"fingerprint\": \"{}\"", s.fingerprint())));
    match MotionFile::load_for(&s, &path, false).unwrap() {
        MotionFile::Plan(q) => assert_eq!(q.steps, p.steps),
        MotionFile::Trajectory(_) => panic!("a plan file read as a trajectory"),
    }
    let e = MotionFile::load_for(&other, &path, false)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("plan.json was made for `manus-door`; this is `panda-drawer`")
            && e.contains("--force"),
        "{e}"
    );
    assert!(MotionFile::load_for(&other, &path, true).is_ok());
    // The same scene with an obstacle moved 1 cm is another problem: refused, saying so.
    let scene_text = std::fs::read_to_string(common::scene_path("manus-door")).unwrap();
    let moved = scene_text.replacen("xyz = [-0.05, -0.85, 1.2]", "xyz = [-0.06, -0.85, 1.2]", 1);
    assert_ne!(
        moved, scene_text,
        "manus-door's wall_left is where this test expects"
    );
    let changed = Scene::from_toml(
        &moved,
        common::scene_path("manus-door"),
        &SceneOptions::default(),
    )
    .unwrap();
    assert_ne!(changed.fingerprint(), s.fingerprint());
    let e = MotionFile::load_for(&changed, &path, false)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("made for `manus-door` as it was then") && e.contains("changed since"),
        "{e}"
    );
    // Read again from the same text, the scene has the same fingerprint.
    let same = Scene::from_toml(
        &scene_text,
        common::scene_path("manus-door"),
        &SceneOptions::default(),
    )
    .unwrap();
    assert_eq!(same.fingerprint(), s.fingerprint());
    // Without the stamps (a file from before them), the file loads.
    let text = text
        .replace("\"scene\": \"manus-door\",", "")
        .replace(&format!("\"fingerprint\": \"{}\",", s.fingerprint()), "");
    std::fs::write(&path, text).unwrap();
    assert!(MotionFile::load_for(&other, &path, false).is_ok());
    std::fs::remove_dir_all(&dir).unwrap();
}
