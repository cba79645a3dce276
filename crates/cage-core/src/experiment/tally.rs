//! What an experiment's summary and figures need of its records, gathered as the records
//! stream by, so that a run's memory does not grow with its records.
//!
//! Entry points: [`Tally::for_experiment`] (the extent from the options' placement
//! region) or [`Tally::from_records`] (records in memory), [`Tally::add`] (one record),
//! [`Tally::summary`] (Tables I and II); the figures read it through
//! [`crate::figures::feasibility_map`] and [`crate::figures::time_histogram`].
//!
//! Per record it keeps 8 bytes (the planning time, for exact means and medians); the
//! feasibility map keeps the first [`MAX_DOTS`] placements per planner as dots and counts
//! every placement in a fixed grid of [`CELLS`] × [`CELLS`] cells, drawn instead of the
//! dots when there are more.

use std::collections::BTreeMap;

use super::{ExperimentOptions, PlannerSummary, Record, Summary};
use crate::grasp::GraspSet;
use crate::math::Real;
use crate::planning::PlannerKind;
use crate::problem::Problem;

/// Placements per planner drawn as dots; above this the map shows cells.
pub const MAX_DOTS: usize = 2_000;
/// Cells along x and along y of the feasibility map's grid.
pub const CELLS: usize = 40;

/// A placement's outcome, as the feasibility map colours it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Outcome {
    /// The base stands inside something (`invalid_start`).
    Blocked = 0,
    Failed = 1,
    Solved = 2,
}

impl Outcome {
    fn of(r: &Record) -> Outcome {
        if r.solved() {
            Outcome::Solved
        } else if r.status == "invalid_start" {
            Outcome::Blocked
        } else {
            Outcome::Failed
        }
    }
}

/// One placement drawn as a dot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dot {
    pub trial: usize,
    pub x: Real,
    pub y: Real,
    pub yaw: Real,
    pub outcome: Outcome,
}

/// One planner's share of a [`Tally`].
#[derive(Debug, Clone, Default)]
pub struct PlannerTally {
    pub records: usize,
    /// Planning times (s) of the successes and of the failures.
    pub solved_seconds: Vec<Real>,
    pub failed_seconds: Vec<Real>,
    /// Successes that execute in physics; `None` until a record says it was simulated.
    pub executes: Option<usize>,
    /// The first [`MAX_DOTS`] placements.
    pub dots: Vec<Dot>,
    /// Placements per cell (row-major, y then x) and outcome (indexed by [`Outcome`]).
    pub cells: Vec<[u32; 3]>,
}

/// Records summed up for the summary and the figures (see the module docs).
#[derive(Debug, Clone)]
pub struct Tally {
    pub scene: String,
    pub grasps: usize,
    pub contact_grasps: usize,
    /// The planners in the order they are drawn.
    pub planners: Vec<PlannerKind>,
    pub per: BTreeMap<PlannerKind, PlannerTally>,
    /// The cells' extent: x from `[0]` to `[1]`, y from `[2]` to `[3]` (m).
    pub extent: [Real; 4],
}

impl Tally {
    /// An empty tally for `planners` whose placements lie in `extent` (x0, x1, y0, y1);
    /// placements outside it count in the nearest edge cell.
    pub fn new(
        problem: &Problem,
        grasps: &GraspSet,
        planners: &[PlannerKind],
        extent: [Real; 4],
    ) -> Tally {
        Tally {
            scene: problem.name.clone(),
            grasps: grasps.grasps.len(),
            contact_grasps: grasps.contact.len(),
            planners: planners.to_vec(),
            per: BTreeMap::new(),
            extent,
        }
    }

    /// An empty tally for an experiment: its planners, its placement region's extent.
    pub fn for_experiment(problem: &Problem, grasps: &GraspSet, opts: &ExperimentOptions) -> Tally {
        let t = problem.base_pose.translation.vector;
        let r = &opts.region;
        let extent = [t.x + r.x[0], t.x + r.x[1], t.y + r.y[0], t.y + r.y[1]];
        Tally::new(problem, grasps, &opts.planners, extent)
    }

    /// The tally of records in memory (planners in their usual order, the records' extent).
    pub fn from_records(problem: &Problem, grasps: &GraspSet, records: &[Record]) -> Tally {
        let mut e = [Real::MAX, Real::MIN, Real::MAX, Real::MIN];
        for r in records {
            e = [e[0].min(r.x), e[1].max(r.x), e[2].min(r.y), e[3].max(r.y)];
        }
        let planners: Vec<PlannerKind> = PlannerKind::ALL
            .into_iter()
            .filter(|k| records.iter().any(|r| r.planner == *k))
            .collect();
        let mut t = Tally::new(problem, grasps, &planners, e);
        for r in records {
            t.add(r);
        }
        t
    }

    /// The cell a position falls in.
    fn cell(&self, x: Real, y: Real) -> usize {
        let [x0, x1, y0, y1] = self.extent;
        let at = |v: Real, lo: Real, hi: Real| {
            if hi > lo {
                (((v - lo) / (hi - lo) * CELLS as Real).floor().max(0.0) as usize).min(CELLS - 1)
            } else {
                CELLS / 2
            }
        };
        at(y, y0, y1) * CELLS + at(x, x0, x1)
    }

    /// Counts one record.
    pub fn add(&mut self, r: &Record) {
        let cell = self.cell(r.x, r.y);
        if !self.planners.contains(&r.planner) {
            self.planners.push(r.planner);
        }
        let p = self.per.entry(r.planner).or_insert_with(|| PlannerTally {
            cells: vec![[0; 3]; CELLS * CELLS],
            ..PlannerTally::default()
        });
        p.records += 1;
        let outcome = Outcome::of(r);
        if outcome == Outcome::Solved {
            p.solved_seconds.push(r.seconds);
        } else {
            p.failed_seconds.push(r.seconds);
        }
        if let Some(e) = r.executes {
            *p.executes.get_or_insert(0) += usize::from(e);
        }
        if p.dots.len() < MAX_DOTS {
            p.dots.push(Dot {
                trial: r.trial,
                x: r.x,
                y: r.y,
                yaw: r.yaw,
                outcome,
            });
        }
        p.cells[cell][outcome as usize] += 1;
    }

    /// The placements tallied (each trial has one record per planner).
    pub fn trials(&self) -> usize {
        self.per.values().map(|p| p.records).max().unwrap_or(0)
    }

    /// Tables I and II.
    pub fn summary(&self) -> Summary {
        let fixed = self
            .per
            .get(&PlannerKind::Fixed)
            .map(|p| p.solved_seconds.len());
        let planners = self
            .per
            .iter()
            .map(|(&k, p)| {
                let successes = p.solved_seconds.len();
                let (sm, smed) = mean_median(&p.solved_seconds);
                let (fm, fmed) = mean_median(&p.failed_seconds);
                let increase = match (k, fixed) {
                    (PlannerKind::Fixed, _) | (_, None) | (_, Some(0)) => None,
                    (_, Some(f)) => Some(100.0 * (successes as Real - f as Real) / f as Real),
                };
                PlannerSummary {
                    planner: k,
                    trials: p.records,
                    successes,
                    success_mean_s: sm,
                    success_median_s: smed,
                    failure_mean_s: fm,
                    failure_median_s: fmed,
                    increase_over_fixed_percent: increase,
                    executes: p.executes,
                }
            })
            .collect();
        Summary {
            scene: self.scene.clone(),
            trials: self.trials(),
            grasps: self.grasps,
            contact_grasps: self.contact_grasps,
            planners,
        }
    }
}

fn mean_median(v: &[Real]) -> (Option<Real>, Option<Real>) {
    if v.is_empty() {
        return (None, None);
    }
    let mut v = v.to_vec();
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    let med = if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    };
    (Some(v.iter().sum::<Real>() / n as Real), Some(med))
}
