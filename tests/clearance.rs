//! The clearance free motions keep: the rule, its check against parry's distances, the
//! bundled tasks keeping it, the validator refusing a task that does not, and bad values.

mod common;

use cage::grasp::GraspSet;
use cage::planning::{
    End, FailureKind, GapCheck, MotionGap, PlanRequest, PlannerKind, SegmentKind, TaskRequest,
    TaskSettings, Termination, ValidationOptions, motion_gap, plan_task, segment_clearances,
    validate_task,
};
use cage::scene::{Scene, SceneOptions};
use common::{SCENES, random_q, scene_path};
use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;

fn scene(name: &str) -> (Scene, GraspSet) {
    let s = Scene::load(scene_path(name), &SceneOptions::default()).unwrap();
    let g = GraspSet::load(&s, &s.grasp_cache_path().unwrap()).unwrap();
    (s, g)
}

fn request(s: &Scene) -> TaskRequest {
    TaskRequest {
        plan: PlanRequest::new(PlannerKind::Discrete, &s.planner),
        q_start: Some(s.home.clone()),
        stages: s.stages.clone(),
        end: End::Home,
        settings: TaskSettings::default(),
    }
}

/// The smallest distance from a robot link to an obstacle or the object (parry's distance
/// queries, not the narrow phase the checks use).
fn distance(s: &Scene, q: &[f64], rho: &[f64]) -> f64 {
    let w = &s.world;
    let mut cd = w.data();
    w.place(&s.base_pose, q, rho, &mut cd);
    w.placed_clearance(&cd, 1.0).map_or(f64::INFINITY, |c| c.0)
}

/// At random configurations, the check of a motion between two of them says "free" exactly
/// when the robot is collision-free and parry's distance exceeds the gap the rule gives
/// there; the rule gives a hair less than the nearer end's distance at the ends.
#[test]
fn the_gap_check_agrees_with_parry_distances() {
    let mut near_all = 0;
    for name in ["wam-easy", "panda-drawer"] {
        let (s, _) = scene(name);
        let mut rng = Pcg64Mcg::seed_from_u64(11);
        let mut cd = s.world.data();
        let mut free = |q: &[f64]| !s.world.in_collision(&s.base_pose, q, &s.start, &mut cd);
        let mut qs = Vec::new();
        while qs.len() < 2 {
            let q = random_q(&s.robot, &mut rng);
            if free(&q) {
                qs.push(q);
            }
        }
        let (a, b) = (&qs[0], &qs[1]);
        let gap = motion_gap(&s, &s.base_pose, &s.start, a, b);
        let ends = distance(&s, a, &s.start).min(distance(&s, b, &s.start));
        assert_eq!(gap.full, s.world.clearance());
        assert!(
            gap.ends <= gap.full && gap.ends <= ends,
            "{gap:?} ends {ends}"
        );
        let mut check = GapCheck::with_gap(&s, gap, a, b);
        let (mut tested, mut refused, mut near) = (0, 0, 0);
        for _ in 0..3000 {
            let q = random_q(&s.robot, &mut rng);
            let g = check.gap_at(&q);
            let d = distance(&s, &q, &s.start);
            // Within 1e-6 m of the boundary the two distance algorithms may disagree.
            if (d - g).abs() < 1e-6 {
                continue;
            }
            let expect = free(&q) && d > g;
            assert_eq!(
                check.free(&s.base_pose, &q, &s.start),
                expect,
                "{name}: q {q:?} gap {g} distance {d}"
            );
            tested += 1;
            refused += usize::from(!expect);
            near += usize::from(d > 0.0 && d <= g);
        }
        assert!(tested > 2500 && refused > 0, "{name}: {tested} {refused}");
        near_all += near;
        // At the ends the gap is below what the end keeps: the ends are free.
        assert!(check.free(&s.base_pose, a, &s.start) && check.free(&s.base_pose, b, &s.start));
    }
    // The samples met configurations refused for the gap alone, not only collisions.
    assert!(near_all > 0);
}

/// Every bundled whole task (from home, back home) keeps its free motions' gap at every
/// waypoint, measured by parry's distances; the summary's least distance agrees.
#[test]
fn every_bundled_task_keeps_its_clearance() {
    let mut names: Vec<&str> = SCENES.to_vec();
    names.push("wam-cabinet-cup");
    for name in names {
        let (s, g) = scene(name);
        let t = plan_task(&s, &g, &request(&s), &Termination::new(None, None)).unwrap();
        assert!(t.status.is_solved(), "{name}: {:?}", t.status);
        let clearances = segment_clearances(&s, &t);
        assert_eq!(clearances.len(), t.segments.len());
        let mut full = 0;
        for (seg, c) in t.segments.iter().zip(&clearances) {
            if seg.kind != SegmentKind::Free {
                assert_eq!(c.promised, MotionGap::NONE, "{name}: {:?}", seg.kind);
                continue;
            }
            assert_eq!(c.promised.full, 0.01, "{name}");
            full += usize::from(c.promised.is_full());
            if let Some(l) = &c.least {
                assert!(
                    l.distance >= c.promised.ends - 1e-9,
                    "{name}: {:?} keeps {:?} but {} is {} m from {}",
                    seg.kind,
                    c.promised,
                    l.link,
                    l.distance,
                    l.other
                );
            }
        }
        assert!(
            t.segments.iter().any(|x| x.kind == SegmentKind::Free),
            "{name}"
        );
        println!("{name}: {full} free motions keep the full clearance");
    }
}

/// The validator recomputes the gap from the problem and the motion's ends: the same task
/// checked against a problem that asks for 10 cm is refused, naming the pair.
#[test]
fn a_task_that_does_not_keep_the_clearance_is_refused() {
    let (s, g) = scene("wam-harder");
    let req = request(&s);
    let t = plan_task(&s, &g, &req, &Termination::new(None, None)).unwrap();
    assert!(t.status.is_solved());
    let o = ValidationOptions::from(&req.plan.settings);
    let r = validate_task(&s, &g, &t, Some(&s.home), Some(&s.home), &o);
    assert!(r.is_valid(), "{r}");
    let text = std::fs::read_to_string(scene_path("wam-harder"))
        .unwrap()
        .replace("[task]", "[collision]\nclearance = 0.1\n\n[task]");
    let wide = Scene::from_toml(&text, scene_path("wam-harder"), &Default::default()).unwrap();
    let r = validate_task(&wide, &g, &t, Some(&s.home), Some(&s.home), &o);
    let f = r
        .failures
        .iter()
        .find(|f| f.detail.contains("comes within"))
        .unwrap_or_else(|| panic!("{r}"));
    assert!(
        matches!(f.kind, FailureKind::Collision | FailureKind::EdgeCollision),
        "{f:?}"
    );
    assert!(f.detail.contains("Free"), "{}", f.detail);
}

#[test]
fn a_bad_clearance_is_an_error_naming_the_file_and_the_value() {
    let path = scene_path("panda-drawer");
    let text = std::fs::read_to_string(&path).unwrap();
    for (v, what) in [("-0.01", "-0.01"), ("0.2", "0.2")] {
        let bad = format!("{text}\n[collision]\nclearance = {v}\n");
        let e = Scene::from_toml(&bad, &path, &Default::default())
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("panda-drawer") && e.contains("clearance") && e.contains(what),
            "{e}"
        );
    }
    let bad = text.replace("[task]", "[limits]\nclearance = 0.02\n\n[task]");
    let e = Scene::from_toml(&bad, &path, &Default::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("[collision] clearance") && e.contains("0.02"),
        "{e}"
    );
}
