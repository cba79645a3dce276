//! Experiments over base placements (paper Section VI): many placements × planners, in
//! parallel, deterministic per trial; records; Tables I and II; the ranking of placements.
//!
//! Entry points: [`ExperimentOptions`] (with its [`PlacementRegion`]) → [`placements`]
//! (random or grid over the region) → [`run_each`] (trials in parallel with rayon, each
//! trial's records handed to a sink as it finishes, finished trials skipped for a resume;
//! [`run`] keeps them in memory) → [`Record`]s → a [`Tally`] (what the summary and figures
//! need, gathered as records stream by) → [`Summary`] (Table I and II), and
//! [`rank_placements`] (where to stand); an experiment folder with [`identity`],
//! [`RecordStore`] and [`run_stored`] (records streamed to the folder as trials finish,
//! resumable, tallied from the folder: memory does not grow with the records).
//!
//! A trial's seed is derived from (experiment seed, trial index), so the records do not
//! depend on the thread count; wall-clock times naturally do, and so does any outcome decided
//! by a time limit (use `max_expansions` for bit-identical runs).

use std::collections::{BTreeMap, HashSet};

use rand::Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

mod store;
mod tally;
pub use store::{
    FILES, RecordStore, for_each_record, identity, read_records, run_stored, run_stored_until,
};
pub use tally::{CELLS, Dot, MAX_DOTS, Outcome, PlannerTally, Tally};

use crate::error::{Error, Result};
use crate::grasp::{GraspSet, Progress};
use crate::math::Real;
use crate::planning::{
    PlanRequest, PlannerKind, PlannerSettings, Termination, ValidationOptions, plan, validate,
};
use crate::problem::Problem;
use crate::rng::{Stream, stream};

/// The region of base placements, as offsets from the nominal base pose: x and y in the
/// world (m), yaw about world z (rad). The scene's `[placement]` section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlacementRegion {
    /// [-0.25, 0.25]
    pub x: [Real; 2],
    /// [-0.25, 0.25]
    pub y: [Real; 2],
    /// [-0.5, 0.5]
    pub yaw: [Real; 2],
}

impl Default for PlacementRegion {
    fn default() -> Self {
        PlacementRegion {
            x: [-0.25, 0.25],
            y: [-0.25, 0.25],
            yaw: [-0.5, 0.5],
        }
    }
}

impl PlacementRegion {
    /// Refuses non-finite bounds and a lower bound above its upper.
    pub fn validate(&self) -> Result<()> {
        for (axis, r) in [("x", self.x), ("y", self.y), ("yaw", self.yaw)] {
            crate::error::check_finite("<placement>", axis, &r)?;
            if r[0] > r[1] {
                return Err(Error::Invalid {
                    what: format!("placement.{axis}"),
                    message: format!("lower {} exceeds upper {}", r[0], r[1]),
                });
            }
        }
        Ok(())
    }
}

/// How placements are drawn from the region.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Sampling {
    /// Uniform random (x, y, yaw), one stream per trial.
    Random,
    /// A regular grid of `grid` points along (x, y, yaw), the region's edges included.
    Grid,
}

/// The most trials one experiment runs (random `trials`, or the grid's product).
pub const MAX_TRIALS: usize = 1_000_000;
/// The largest expansion limit per planner per trial.
pub const MAX_EXPANSIONS: usize = 1_000_000_000;
/// The longest time limit per planner per trial (s).
pub const MAX_TIME_LIMIT: Real = 3600.0;

/// What an experiment runs. Defaults in brackets.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ExperimentOptions {
    /// [200] Placements (random sampling); the grid's size is its own.
    pub trials: usize,
    /// [random]
    pub sampling: Sampling,
    /// [10, 10, 3] Grid points along x, y and yaw (grid sampling).
    pub grid: [usize; 3],
    /// [all three] Planners run on every placement.
    pub planners: Vec<PlannerKind>,
    /// [0]
    pub seed: u64,
    /// [2.0] Time limit per planner per trial (s); 0 for none.
    pub time_limit: Real,
    /// [none] Expansion limit per planner per trial (deterministic budgets).
    pub max_expansions: Option<usize>,
    /// [the default region] Where the base is placed (a scene's `[placement]`).
    pub region: PlacementRegion,
    /// [none] Play every solved plan in physics (feature `sim`) with these settings, and
    /// record whether it executes (Table I's "executes in physics").
    #[serde(skip_serializing_if = "Option::is_none")]
    pub simulate: Option<SimulateOptions>,
}

/// How an experiment plays its solved plans in physics (a scene's `[sim]` and `[limits]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulateOptions {
    pub sim: crate::sim::SimSettings,
    pub limits: crate::planning::TrajectorySettings,
}

impl Default for ExperimentOptions {
    fn default() -> Self {
        ExperimentOptions {
            trials: 200,
            sampling: Sampling::Random,
            grid: [10, 10, 3],
            planners: PlannerKind::ALL.to_vec(),
            seed: 0,
            time_limit: 2.0,
            max_expansions: None,
            region: PlacementRegion::default(),
            simulate: None,
        }
    }
}

impl ExperimentOptions {
    /// The defaults of `cage place` and Python `cage.place` (one place for both): the
    /// relaxed planners over a 9 × 9 × 5 grid of the region, 1 s per planner.
    pub fn place_defaults() -> Self {
        ExperimentOptions {
            sampling: Sampling::Grid,
            grid: [9, 9, 5],
            planners: vec![PlannerKind::Discrete, PlannerKind::Randomized],
            time_limit: 1.0,
            ..ExperimentOptions::default()
        }
    }

    /// Refuses empty experiments and out-of-range values.
    pub fn validate(&self) -> Result<()> {
        let bad = |what: &str, message: String| {
            Err(Error::Invalid {
                what: format!("experiment {what}"),
                message,
            })
        };
        match self.sampling {
            Sampling::Random if self.trials == 0 => {
                return bad("trials", "must be at least 1".into());
            }
            Sampling::Grid if self.grid.contains(&0) => {
                return bad(
                    "grid",
                    format!("{:?}: every count must be at least 1", self.grid),
                );
            }
            _ => {}
        }
        let count = match self.sampling {
            Sampling::Random => Some(self.trials),
            Sampling::Grid => self.grid.iter().try_fold(1usize, |a, &b| a.checked_mul(b)),
        };
        if count.is_none_or(|n| n > MAX_TRIALS) {
            return bad(
                if self.sampling == Sampling::Grid {
                    "grid"
                } else {
                    "trials"
                },
                format!(
                    "{} trials: at most {MAX_TRIALS} in one experiment (split it by seed, or resume in parts)",
                    count.map_or("more than 2^64".to_string(), |n| n.to_string())
                ),
            );
        }
        if self.max_expansions.is_some_and(|m| m > MAX_EXPANSIONS) {
            return bad(
                "max_expansions",
                format!("at most {MAX_EXPANSIONS} per planner per trial"),
            );
        }
        if self.planners.is_empty() {
            return bad("planners", "name at least one planner".into());
        }
        self.region.validate()?;
        if self.time_limit > MAX_TIME_LIMIT {
            return bad(
                "time_limit",
                format!(
                    "{} s: at most {MAX_TIME_LIMIT} s per planner per trial (0: none, with max_expansions)",
                    self.time_limit
                ),
            );
        }
        if !self.time_limit.is_finite() || self.time_limit < 0.0 {
            return bad(
                "time_limit",
                format!(
                    "{}: must be a non-negative number of seconds",
                    self.time_limit
                ),
            );
        }
        Ok(())
    }

    /// The number of trials these options make.
    pub fn count(&self) -> usize {
        match self.sampling {
            Sampling::Random => self.trials,
            Sampling::Grid => self.grid.iter().product(),
        }
    }
}

/// One robot placement: the base at world (x, y), turned to yaw.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Placement {
    pub trial: usize,
    pub x: Real,
    pub y: Real,
    pub yaw: Real,
}

/// The placements of an experiment, in trial order: the options' region (offsets from the
/// nominal base) sampled at random (a stream per trial) or on a grid.
pub fn placements(problem: &Problem, opts: &ExperimentOptions) -> Vec<Placement> {
    let r = &opts.region;
    let t = problem.base_pose.translation.vector;
    let yaw0 = problem.base_pose.rotation.euler_angles().2;
    let at = |trial, dx: Real, dy: Real, dw: Real| Placement {
        trial,
        x: t.x + dx,
        y: t.y + dy,
        yaw: yaw0 + dw,
    };
    match opts.sampling {
        Sampling::Random => (0..opts.trials)
            .map(|i| {
                let mut rng = stream(opts.seed, Stream::Placement { trial: i });
                let u = |rng: &mut rand_pcg::Pcg64Mcg, lo: Real, hi: Real| {
                    if hi > lo {
                        rng.random_range(lo..=hi)
                    } else {
                        lo
                    }
                };
                let dx = u(&mut rng, r.x[0], r.x[1]);
                let dy = u(&mut rng, r.y[0], r.y[1]);
                let dw = u(&mut rng, r.yaw[0], r.yaw[1]);
                at(i, dx, dy, dw)
            })
            .collect(),
        Sampling::Grid => {
            let lerp = |lo: Real, hi: Real, i: usize, n: usize| {
                if n == 1 {
                    0.5 * (lo + hi)
                } else {
                    lo + (hi - lo) * i as Real / (n - 1) as Real
                }
            };
            let [nx, ny, nw] = opts.grid;
            let mut out = Vec::with_capacity(nx * ny * nw);
            for iw in 0..nw {
                for iy in 0..ny {
                    for ix in 0..nx {
                        let k = out.len();
                        out.push(at(
                            k,
                            lerp(r.x[0], r.x[1], ix, nx),
                            lerp(r.y[0], r.y[1], iy, ny),
                            lerp(r.yaw[0], r.yaw[1], iw, nw),
                        ));
                    }
                }
            }
            out
        }
    }
}

/// One planner's outcome at one placement.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Record {
    pub trial: usize,
    pub x: Real,
    pub y: Real,
    pub yaw: Real,
    pub planner: PlannerKind,
    /// "solved", "no_solution", "timeout", "invalid_start" or "invalid_task".
    pub status: String,
    pub reason: String,
    pub seconds: Real,
    pub steps: usize,
    /// Arm path length in joint space (rad, summed over steps).
    pub path_length: Real,
    pub grasp_switches: usize,
    pub expansions: usize,
    pub ik_calls: usize,
    pub collision_checks: usize,
    /// Whether the solved plan, played in physics from its pre-grasp pose, brings the object
    /// to its goal (`None`: not simulated; experiments without `simulate`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub executes: Option<bool>,
    /// Why it does not (the simulation's reason), when it does not.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sim_reason: Option<String>,
}

impl Record {
    pub fn solved(&self) -> bool {
        self.status == "solved"
    }

    /// The record without its wall-clock time (what must not depend on threads).
    pub fn without_time(&self) -> Record {
        Record {
            seconds: 0.0,
            ..self.clone()
        }
    }
}

/// Runs every planner at one placement (with the trial's own seed); solved plans are
/// validated, and a plan the validator rejects is recorded as a failure saying so.
pub fn run_trial(
    problem: &Problem,
    grasps: &GraspSet,
    p: &Placement,
    opts: &ExperimentOptions,
    planner_opts: &PlannerSettings,
) -> Result<Vec<Record>> {
    let seed = stream(opts.seed, Stream::TrialSeed { trial: p.trial }).random::<u64>();
    let mut out = Vec::with_capacity(opts.planners.len());
    for &kind in &opts.planners {
        let mut o = planner_opts.clone();
        o.time_limit = opts.time_limit;
        o.max_expansions = opts.max_expansions;
        let req = PlanRequest {
            planner: kind,
            base: Some(problem.placed_base(p.x, p.y, p.yaw)),
            seed,
            settings: o,
        };
        let plan_ = plan(problem, grasps, &req, &Termination::new(None, None))?;
        let mut status = plan_.status.name();
        let mut reason = plan_.status.reason().to_string();
        let (mut executes, mut sim_reason) = (None, None);
        if plan_.status.is_solved() {
            let r = validate(
                problem,
                grasps,
                &plan_,
                &ValidationOptions::from(&req.settings),
            );
            if !r.is_valid() {
                status = "no_solution";
                reason = format!("the plan failed validation (a planner bug): {r}");
            } else if let Some(sim) = &opts.simulate {
                let (ok, why) = executes_in_physics(problem, grasps, &plan_, &req.settings, sim)?;
                executes = Some(ok);
                sim_reason = (!ok).then_some(why);
            }
        }
        let path_length = plan_
            .steps
            .windows(2)
            .map(|w| crate::planning::joint_distance(&w[0].q, &w[1].q))
            .sum();
        out.push(Record {
            trial: p.trial,
            x: p.x,
            y: p.y,
            yaw: p.yaw,
            planner: kind,
            status: status.into(),
            reason,
            seconds: plan_.stats.seconds,
            steps: plan_.steps.len(),
            path_length,
            grasp_switches: plan_.grasp_switches(),
            expansions: plan_.stats.expansions,
            ik_calls: plan_.stats.ik_calls,
            collision_checks: plan_.stats.collision_checks,
            executes,
            sim_reason,
        });
    }
    Ok(out)
}

/// Whether a valid plan, played in physics from its pre-grasp pose at its own base, brings
/// the object to its goal (no straight approach onto its first grasp: it does not), and
/// why not.
#[cfg(feature = "sim")]
fn executes_in_physics(
    problem: &Problem,
    grasps: &GraspSet,
    plan_: &crate::planning::Plan,
    settings: &PlannerSettings,
    sim: &SimulateOptions,
) -> Result<(bool, String)> {
    let task = crate::planning::TaskSettings::default();
    let t = crate::planning::task_from_plan(problem, grasps, plan_, settings, &task)?;
    if !t.status.is_solved() {
        return Ok((false, t.status.reason().to_string()));
    }
    let traj = crate::planning::time_task(problem, &t, &sim.limits)?;
    let o = crate::sim::simulate(problem, &traj, &plan_.base, &sim.sim)?;
    Ok((o.success, o.reason))
}

#[cfg(not(feature = "sim"))]
fn executes_in_physics(
    _: &Problem,
    _: &GraspSet,
    _: &crate::planning::Plan,
    _: &PlannerSettings,
    _: &SimulateOptions,
) -> Result<(bool, String)> {
    Err(Error::Invalid {
        what: "experiment".into(),
        message: "`simulate` needs cage-core's `sim` feature".into(),
    })
}

/// The placements an experiment still has to run: those not in `done`, in trial order.
/// Refuses a region where every placement puts the robot inside something.
pub fn pending(
    problem: &Problem,
    opts: &ExperimentOptions,
    planner_opts: &PlannerSettings,
    done: &HashSet<usize>,
) -> Result<Vec<Placement>> {
    opts.validate()?;
    planner_opts.validate(problem.robot.dof())?;
    let all = placements(problem, opts);
    let mut cd = problem.world.data();
    let blocked: Vec<String> = all
        .iter()
        .filter_map(|p| {
            crate::planning::start_blocked(problem, &problem.placed_base(p.x, p.y, p.yaw), &mut cd)
        })
        .collect();
    if blocked.len() == all.len() {
        return Err(Error::Invalid {
            what: format!("placement region of `{}`", problem.name),
            message: format!(
                "every one of the {} placements puts the robot inside something (e.g. {}); move the nominal base or the [placement] region",
                all.len(),
                blocked[0]
            ),
        });
    }
    Ok(all
        .into_iter()
        .filter(|p| !done.contains(&p.trial))
        .collect())
}

/// Runs the trials not in `done`, in parallel (the current rayon pool). `sink` gets each
/// trial's records as the trial finishes (any order) and is the only place they are kept:
/// an error from it (a records file that cannot be written) stops the run and is returned.
/// Returns the number of trials run. `progress` counts trials.
pub fn run_each(
    problem: &Problem,
    grasps: &GraspSet,
    opts: &ExperimentOptions,
    planner_opts: &PlannerSettings,
    done: &HashSet<usize>,
    sink: &(dyn Fn(&[Record]) -> Result<()> + Sync),
    progress: &dyn Progress,
) -> Result<usize> {
    let todo = pending(problem, opts, planner_opts, done)?;
    progress.start("trials", todo.len() as u64);
    todo.par_iter().try_for_each(|p| {
        let r = run_trial(problem, grasps, p, opts, planner_opts)?;
        sink(&r)?;
        progress.advance(1);
        Ok::<(), Error>(())
    })?;
    Ok(todo.len())
}

/// [`run_each`] keeping the records in memory: every record, in (trial, planner) order,
/// after `sink` has seen them.
pub fn run(
    problem: &Problem,
    grasps: &GraspSet,
    opts: &ExperimentOptions,
    planner_opts: &PlannerSettings,
    done: &HashSet<usize>,
    sink: &(dyn Fn(&[Record]) -> Result<()> + Sync),
    progress: &dyn Progress,
) -> Result<Vec<Record>> {
    let kept = std::sync::Mutex::new(Vec::new());
    run_each(
        problem,
        grasps,
        opts,
        planner_opts,
        done,
        &|r| {
            sink(r)?;
            kept.lock()
                .unwrap_or_else(|p| p.into_inner())
                .extend_from_slice(r);
            Ok(())
        },
        progress,
    )?;
    let mut all = kept.into_inner().unwrap_or_else(|p| p.into_inner());
    all.sort_by_key(|r| (r.trial, r.planner));
    Ok(all)
}

/// The records of the trials `trials` (indices into [`placements`]), run in parallel (the
/// current rayon pool), in the given order: what a worker of a distributed run computes
/// for its shard. Each trial has its own seed, so the records equal those of [`run`].
pub fn run_shard(
    problem: &Problem,
    grasps: &GraspSet,
    opts: &ExperimentOptions,
    planner_opts: &PlannerSettings,
    trials: &[usize],
) -> Result<Vec<Record>> {
    opts.validate()?;
    planner_opts.validate(problem.robot.dof())?;
    let all = placements(problem, opts);
    if let Some(&t) = trials.iter().find(|&&t| t >= all.len()) {
        return Err(Error::Invalid {
            what: "trials".into(),
            message: format!("trial {t} is outside the experiment's {} trials", all.len()),
        });
    }
    let recs: Vec<Vec<Record>> = trials
        .par_iter()
        .map(|&t| run_trial(problem, grasps, &all[t], opts, planner_opts))
        .collect::<Result<_>>()?;
    Ok(recs.into_iter().flatten().collect())
}

/// Checks one trial's records returned by an executor outside this process (a Ray worker)
/// before they are stored: a pending trial not yet received, one record per planner in the
/// options' order, at the trial's own placement. Returns the trial.
pub fn check_shard_records(
    opts: &ExperimentOptions,
    pending: &std::collections::HashMap<usize, Placement>,
    received: &HashSet<usize>,
    recs: &[Record],
) -> Result<usize> {
    let bad = |message: String| Error::Invalid {
        what: "records from the experiment's executor".into(),
        message,
    };
    let Some(first) = recs.first() else {
        return Err(bad("an empty batch of records".into()));
    };
    let t = first.trial;
    let Some(p) = pending.get(&t) else {
        return Err(bad(format!("trial {t} was not asked for")));
    };
    if received.contains(&t) {
        return Err(bad(format!("trial {t} came back twice")));
    }
    let planners: Vec<PlannerKind> = recs.iter().map(|r| r.planner).collect();
    if planners != opts.planners {
        return Err(bad(format!(
            "trial {t} has records for {planners:?}, expected {:?}",
            opts.planners
        )));
    }
    if recs
        .iter()
        .any(|r| r.trial != t || r.x != p.x || r.y != p.y || r.yaw != p.yaw)
    {
        return Err(bad(format!(
            "trial {t}'s records are not at its placement ({}, {}, {})",
            p.x, p.y, p.yaw
        )));
    }
    Ok(t)
}

/// Table I and II figures of one planner.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlannerSummary {
    pub planner: PlannerKind,
    pub trials: usize,
    pub successes: usize,
    pub success_mean_s: Option<Real>,
    pub success_median_s: Option<Real>,
    pub failure_mean_s: Option<Real>,
    pub failure_median_s: Option<Real>,
    /// Table II: (successes − fixed successes) / fixed successes, in percent; `None` for the
    /// fixed baseline itself, when it was not run, or when it never succeeded.
    pub increase_over_fixed_percent: Option<Real>,
    /// Successes whose plan executes in physics (`None`: not simulated).
    pub executes: Option<usize>,
}

/// The summary of an experiment.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    pub scene: String,
    pub trials: usize,
    pub grasps: usize,
    pub contact_grasps: usize,
    pub planners: Vec<PlannerSummary>,
}

/// The paper's Table I (mean s, successes / failures) and Table II (percent) for a scene.
fn paper_figures(scene: &str, planner: PlannerKind) -> Option<(Real, Real, Real)> {
    let t = match (scene, planner) {
        ("manus-door", PlannerKind::Discrete) => (0.235, 0.234, 441.0),
        ("manus-door", PlannerKind::Randomized) => (0.143, 0.23, 503.0),
        ("puma-cupboard", PlannerKind::Discrete) => (1.49, 0.043, 130.0),
        ("puma-cupboard", PlannerKind::Randomized) => (1.83, 0.028, 126.0),
        ("wam-easy", PlannerKind::Discrete) => (10.5, 8.43, 13.0),
        ("wam-easy", PlannerKind::Randomized) => (10.5, 37.4, 24.0),
        ("wam-harder", PlannerKind::Discrete) => (0.116, 0.021, 163.0),
        ("wam-harder", PlannerKind::Randomized) => (0.209, 0.029, 162.0),
        _ => return None,
    };
    Some(t)
}

impl Summary {
    /// The summary of records in memory ([`Tally::from_records`]); a run that streams its
    /// records sums them up in a [`Tally`] instead.
    pub fn new(problem: &Problem, grasps: &GraspSet, records: &[Record]) -> Summary {
        Tally::from_records(problem, grasps, records).summary()
    }

    /// Tables I and II as Markdown, the paper's figures beside ours where it has them.
    pub fn to_markdown(&self) -> String {
        let ms = |v: Option<Real>| v.map_or("—".to_string(), |s| format!("{:.1}", s * 1e3));
        let mut s = format!(
            "# Experiment: {}\n\n{} placements; grasp set {} grasps, contact set {}.\n\n",
            self.scene, self.trials, self.grasps, self.contact_grasps
        );
        s += "## Table I: planning time (ms)\n\n";
        s += "| planner | successes | success mean | success median | failures | failure mean | failure median | executes in physics | paper mean success / failure (s, 2008) |\n";
        s += "|---|---|---|---|---|---|---|---|---|\n";
        for p in &self.planners {
            let paper = paper_figures(&self.scene, p.planner)
                .map_or("—".to_string(), |(a, b, _)| format!("{a} / {b}"));
            let executes = p
                .executes
                .map_or("—".to_string(), |e| format!("{e} of {}", p.successes));
            s += &format!(
                "| {} | {} of {} | {} | {} | {} | {} | {} | {} | {} |\n",
                p.planner,
                p.successes,
                p.trials,
                ms(p.success_mean_s),
                ms(p.success_median_s),
                p.trials - p.successes,
                ms(p.failure_mean_s),
                ms(p.failure_median_s),
                executes,
                paper
            );
        }
        s += "\n## Table II: feasibility increase over the fixed grasp\n\n";
        s += "| planner | ours | paper |\n|---|---|---|\n";
        for p in self
            .planners
            .iter()
            .filter(|p| p.planner != PlannerKind::Fixed)
        {
            let ours = match p.increase_over_fixed_percent {
                Some(v) => format!("{v:+.0}%"),
                None => "undefined (the fixed grasp never succeeded, or was not run)".into(),
            };
            let paper = paper_figures(&self.scene, p.planner)
                .map_or("—".to_string(), |(_, _, t)| format!("+{t:.0}%"));
            s += &format!("| {} | {} | {} |\n", p.planner, ours, paper);
        }
        s
    }
}

/// A feasible placement, ranked for a mobile base to drive to.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RankedPlacement {
    pub placement: Placement,
    /// Distance (m, with yaw scaled by `yaw_scale` m/rad) to the nearest placement where no
    /// planner succeeded; infinite when every placement succeeded.
    pub clearance: Real,
    /// The fastest successful planner's time there (s), and which.
    pub seconds: Real,
    pub planner: PlannerKind,
}

/// Ranks the placements where any planner succeeded: farthest from the nearest infeasible
/// placement first (robust to where the base actually stops), then fastest.
pub fn rank_placements(records: &[Record], yaw_scale: Real) -> Vec<RankedPlacement> {
    let mut by: BTreeMap<usize, Vec<&Record>> = BTreeMap::new();
    for r in records {
        by.entry(r.trial).or_default().push(r);
    }
    let (mut ok, mut bad) = (Vec::new(), Vec::new());
    for (t, v) in &by {
        let p = Placement {
            trial: *t,
            x: v[0].x,
            y: v[0].y,
            yaw: v[0].yaw,
        };
        match v
            .iter()
            .filter(|r| r.solved())
            .min_by(|a, b| a.seconds.total_cmp(&b.seconds))
        {
            Some(best) => ok.push((p, best.seconds, best.planner)),
            None => bad.push(p),
        }
    }
    let d = |a: &Placement, b: &Placement| {
        let dw = (a.yaw - b.yaw + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
            - std::f64::consts::PI;
        ((a.x - b.x).powi(2) + (a.y - b.y).powi(2) + (yaw_scale * dw).powi(2)).sqrt()
    };
    let mut out: Vec<RankedPlacement> = ok
        .into_iter()
        .map(|(p, s, k)| RankedPlacement {
            clearance: bad.iter().map(|b| d(&p, b)).fold(Real::INFINITY, Real::min),
            placement: p,
            seconds: s,
            planner: k,
        })
        .collect();
    out.sort_by(|a, b| {
        b.clearance
            .total_cmp(&a.clearance)
            .then(a.seconds.total_cmp(&b.seconds))
            .then(a.placement.trial.cmp(&b.placement.trial))
    });
    out
}
