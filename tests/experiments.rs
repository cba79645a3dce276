//! Experiments over base placements: the paper's qualitative result on our models, the same
//! records on 1 and 2 threads, resuming, the tables, the ranking, the tally of streamed
//! records (cells above `MAX_DOTS`, records files read a line at a time), bad input.

mod common;

use std::collections::HashSet;

use cage::experiment::PlacementRegion;
use cage::experiment::{
    CELLS, ExperimentOptions, MAX_DOTS, Record, Sampling, Summary, Tally, placements,
    rank_placements, read_records, run,
};
use cage::grasp::{GraspSet, NoProgress};
use cage::planning::PlannerKind;
use cage::scene::{Scene, SceneOptions};
use common::{SCENES, scene_path};

fn scene(name: &str) -> (Scene, GraspSet) {
    let s = Scene::load(scene_path(name), &SceneOptions::default()).unwrap();
    let g = GraspSet::load(&s, &s.grasp_cache_path().unwrap()).unwrap();
    (s, g)
}

/// A grid run with an expansion budget (no time limit): outcomes do not depend on timing.
fn grid(n: [usize; 3], budget: usize) -> ExperimentOptions {
    ExperimentOptions {
        sampling: Sampling::Grid,
        grid: n,
        time_limit: 0.0,
        max_expansions: Some(budget),
        ..ExperimentOptions::default()
    }
}

fn go(s: &Scene, g: &GraspSet, o: &ExperimentOptions, done: &HashSet<usize>) -> Vec<Record> {
    let o = ExperimentOptions {
        region: s.placement.clone(),
        ..o.clone()
    };
    run(s, g, &o, &s.planner, done, &|_| Ok(()), &NoProgress).unwrap()
}

fn successes(r: &[Record], k: PlannerKind) -> HashSet<usize> {
    r.iter()
        .filter(|x| x.planner == k && x.solved())
        .map(|x| x.trial)
        .collect()
}

#[test]
fn relaxed_grasps_reach_at_least_the_rigid_region_and_more_on_manus_and_puma() {
    for name in SCENES {
        let (s, g) = scene(name);
        let recs = go(&s, &g, &grid([4, 4, 2], 600), &HashSet::new());
        let fixed = successes(&recs, PlannerKind::Fixed);
        let relaxed: HashSet<usize> = successes(&recs, PlannerKind::Discrete)
            .union(&successes(&recs, PlannerKind::Randomized))
            .copied()
            .collect();
        eprintln!(
            "{name}: relaxed {} of 32 placements, fixed {}",
            relaxed.len(),
            fixed.len()
        );
        assert!(
            relaxed.len() >= fixed.len(),
            "{name}: relaxed {} placements, fixed {}",
            relaxed.len(),
            fixed.len()
        );
        if name == "manus-door" || name == "puma-cupboard" {
            assert!(
                relaxed.len() > fixed.len(),
                "{name}: relaxed {} placements, fixed {}",
                relaxed.len(),
                fixed.len()
            );
        }
    }
}

#[test]
fn same_seed_same_records_on_one_and_two_threads() {
    let (s, g) = scene("manus-door");
    let o = ExperimentOptions {
        trials: 24,
        time_limit: 0.0,
        max_expansions: Some(500),
        seed: 9,
        ..ExperimentOptions::default()
    };
    let on = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let r = pool.install(|| go(&s, &g, &o, &HashSet::new()));
        r.iter().map(Record::without_time).collect::<Vec<_>>()
    };
    let (a, b) = (on(1), on(2));
    assert_eq!(a.len(), 24 * 3);
    assert_eq!(a, b);
    let sa = Summary::new(&s, &g, &go(&s, &g, &o, &HashSet::new()));
    assert_eq!(
        sa.planners.iter().map(|p| p.successes).collect::<Vec<_>>(),
        PlannerKind::ALL
            .iter()
            .map(|k| a.iter().filter(|r| r.planner == *k && r.solved()).count())
            .collect::<Vec<_>>()
    );
    // Another seed draws other placements.
    let o2 = ExperimentOptions {
        seed: 10,
        ..o.clone()
    };
    assert_ne!(placements(&s, &o), placements(&s, &o2));
}

#[test]
fn a_resumed_run_gives_the_records_of_an_uninterrupted_one() {
    let (s, g) = scene("puma-cupboard");
    let o = grid([3, 3, 2], 400);
    let full: Vec<Record> = go(&s, &g, &o, &HashSet::new());
    // "Interrupted" after the first 7 trials: the rest run later.
    let done: HashSet<usize> = (0..7).collect();
    let first: Vec<Record> = full
        .iter()
        .filter(|r| done.contains(&r.trial))
        .cloned()
        .collect();
    let rest = go(&s, &g, &o, &done);
    assert!(rest.iter().all(|r| !done.contains(&r.trial)));
    let mut joined: Vec<Record> = first.into_iter().chain(rest).collect();
    joined.sort_by_key(|r| (r.trial, r.planner));
    let strip = |v: &[Record]| v.iter().map(Record::without_time).collect::<Vec<_>>();
    assert_eq!(strip(&joined), strip(&full));
}

fn rec(trial: usize, x: f64, planner: PlannerKind, ok: bool, seconds: f64) -> Record {
    Record {
        trial,
        x,
        y: 0.0,
        yaw: 0.0,
        planner,
        status: if ok { "solved" } else { "no_solution" }.into(),
        reason: String::new(),
        seconds,
        steps: 0,
        path_length: 0.0,
        grasp_switches: 0,
        expansions: 0,
        ik_calls: 0,
        collision_checks: 0,
        executes: None,
        sim_reason: None,
    }
}

#[test]
fn tables_and_ranking_on_known_records() {
    let (s, g) = scene("manus-door");
    use PlannerKind::*;
    // Five placements along x; discrete solves 4, fixed 2.
    let mut r = vec![];
    for (t, (d, f)) in [
        (true, true),
        (true, false),
        (true, true),
        (true, false),
        (false, false),
    ]
    .into_iter()
    .enumerate()
    {
        r.push(rec(t, t as f64, Discrete, d, 0.01 * (t + 1) as f64));
        r.push(rec(t, t as f64, Fixed, f, 0.002));
    }
    let sm = Summary::new(&s, &g, &r);
    let d = sm.planners.iter().find(|p| p.planner == Discrete).unwrap();
    assert_eq!((d.trials, d.successes), (5, 4));
    assert_eq!(d.increase_over_fixed_percent, Some(100.0));
    assert!((d.success_mean_s.unwrap() - 0.025).abs() < 1e-12);
    assert!((d.success_median_s.unwrap() - 0.025).abs() < 1e-12);
    assert_eq!(d.failure_median_s, Some(0.05));
    let md = sm.to_markdown();
    assert!(md.contains("+100%") && md.contains("+441%"), "{md}");
    // The placement farthest from the infeasible one (x = 4) ranks first.
    let ranked = rank_placements(&r, 0.3);
    let xs: Vec<f64> = ranked.iter().map(|p| p.placement.x).collect();
    assert_eq!(xs, vec![0.0, 1.0, 2.0, 3.0]);
    assert!((ranked[0].clearance - 4.0).abs() < 1e-12);
    assert_eq!(ranked[0].planner, Fixed, "the fastest planner there");
}

/// `n` placements on a line across the region's x at the nominal y: solved left of the
/// middle, failed right of it, the discrete planner's time growing with the trial.
fn line_of_records(s: &Scene, n: usize) -> Vec<Record> {
    let t = s.base_pose.translation.vector;
    let r = &s.placement;
    let mut out = Vec::new();
    for i in 0..n {
        let u = (i as f64 + 0.5) / n as f64;
        let x = t.x + r.x[0] + u * (r.x[1] - r.x[0]);
        let mut a = rec(i, x, PlannerKind::Discrete, u < 0.5, 1e-3 * (i + 1) as f64);
        a.y = t.y;
        let mut b = rec(i, x, PlannerKind::Fixed, u < 0.25, 2e-3);
        b.y = t.y;
        out.extend([a, b]);
    }
    out
}

#[test]
fn a_tally_keeps_exact_tables_and_draws_cells_above_max_dots() {
    let (s, g) = scene("manus-door");
    let opts = ExperimentOptions {
        planners: vec![PlannerKind::Discrete, PlannerKind::Fixed],
        region: s.placement.clone(),
        ..ExperimentOptions::default()
    };
    let count = |svg: &str, pat: &str| svg.matches(pat).count();
    for n in [MAX_DOTS / 2, 3 * MAX_DOTS] {
        let recs = line_of_records(&s, n);
        let mut t = Tally::for_experiment(&s, &g, &opts);
        // Streamed in any order (as threads finish): the tables do not depend on it.
        for r in recs.iter().rev() {
            t.add(r);
        }
        let sm = t.summary();
        assert_eq!(sm, Summary::new(&s, &g, &recs));
        let d = &sm.planners[0];
        assert_eq!((sm.trials, d.trials, d.successes), (n, n, n / 2));
        // Times 1 ms .. n ms: the successes are the first half.
        let half = (n / 2) as f64;
        assert!((d.success_mean_s.unwrap() - 1e-3 * (half + 1.0) / 2.0).abs() < 1e-12);
        assert!((d.success_median_s.unwrap() - 1e-3 * (half + 1.0) / 2.0).abs() < 1e-12);
        assert_eq!(d.increase_over_fixed_percent, Some(100.0));
        let svg = cage::figures::feasibility_map(&s, &t).unwrap();
        // The caption names only colours that appear (these records: solved and failed,
        // none blocked); the object at its start and goal and the walls are drawn.
        assert!(svg.contains("green solved, red failed)"), "caption");
        assert!(
            !svg.contains("grey blocked"),
            "no blocked placement, no grey in the caption"
        );
        for label in ["obstacles", "object at the start", "object at the goal"] {
            assert_eq!(count(&svg, label), 2, "`{label}` in each panel's legend");
        }
        if n <= MAX_DOTS {
            assert_eq!(
                count(&svg, "<circle"),
                2 * n,
                "one dot per placement and planner"
            );
            assert!(!svg.contains("share solved per cell"));
        } else {
            assert_eq!(count(&svg, "<circle"), 0, "cells, not {n} dots");
            assert!(svg.contains("share solved per cell"), "the caption says so");
            // The line of placements crosses CELLS cells in each panel: pure green left of
            // the middle, pure red right of it (rgb(30,140,60) and rgb(210,70,60)).
            let green = count(&svg, "#1E8C3C");
            let red = count(&svg, "#D2463C");
            assert!(
                green >= CELLS / 4 && red >= CELLS / 2,
                "green {green}, red {red}"
            );
            assert!(svg.len() < 200_000, "{} bytes", svg.len());
        }
        assert!(cage::figures::time_histogram(&t).is_ok());
    }
}

#[test]
fn records_files_are_read_a_line_at_a_time_and_bad_lines_named() {
    let (s, _) = scene("manus-door");
    let dir = std::env::temp_dir().join(format!("cage-records-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("records.jsonl");
    let lines: Vec<String> = line_of_records(&s, 4)
        .iter()
        .map(|r| serde_json::to_string(r).unwrap())
        .collect();
    // A last line cut short (an interruption) is dropped, with its trial.
    let cut = format!("{}\n{}", lines[..7].join("\n"), &lines[7][..30]);
    std::fs::write(&path, &cut).unwrap();
    let recs = read_records(&path, 2).unwrap();
    assert_eq!(recs.len(), 6);
    assert!(recs.iter().all(|r| r.trial < 3));
    // A bad line in the middle is an error naming it.
    let bad = format!("{}\nnot json\n{}\n", lines[0], lines[1]);
    std::fs::write(&path, &bad).unwrap();
    let e = read_records(&path, 2).unwrap_err().to_string();
    assert!(e.contains("line 2") && e.contains("not a record"), "{e}");
    // A line of 2 MB is refused without reading the rest of it into a record.
    let huge = format!("{}\n{}\n{}\n", lines[0], "x".repeat(2 << 20), lines[1]);
    std::fs::write(&path, &huge).unwrap();
    let e = read_records(&path, 2).unwrap_err().to_string();
    assert!(e.contains("line 2") && e.contains("longer than"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_experiments_are_refused_with_the_reason() {
    let (mut s, g) = scene("puma-cupboard");
    let zero = ExperimentOptions {
        trials: 0,
        ..ExperimentOptions::default()
    };
    let e = run(
        &s,
        &g,
        &zero,
        &s.planner,
        &HashSet::new(),
        &|_| Ok(()),
        &NoProgress,
    );
    assert!(e.unwrap_err().to_string().contains("at least 1"));
    let none = ExperimentOptions {
        planners: vec![],
        ..ExperimentOptions::default()
    };
    let e = run(
        &s,
        &g,
        &none,
        &s.planner,
        &HashSet::new(),
        &|_| Ok(()),
        &NoProgress,
    );
    assert!(e.unwrap_err().to_string().contains("planner"));
    // A region entirely inside the counter.
    s.problem.base_pose = s.placed_base(0.95, 0.0, 0.0);
    let inside = ExperimentOptions {
        region: PlacementRegion {
            x: [-0.05, 0.05],
            y: [-0.05, 0.05],
            yaw: [0.0, 0.0],
        },
        ..grid([2, 2, 1], 10)
    };
    let e = run(
        &s,
        &g,
        &inside,
        &s.planner,
        &HashSet::new(),
        &|_| Ok(()),
        &NoProgress,
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("every one of the 4 placements") && e.contains("counter"),
        "{e}"
    );
}
