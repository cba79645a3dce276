//! The base error a plan survives: the plan (with its approach) played with the robot
//! really standing off the base it was planned for — a ladder along each direction (x, y in
//! the base frame, yaw) for the largest error survived, and random draws in bands (±1, ±2,
//! ±5 cm; ±1°, ±3°) for the share that succeeds. Open loop, the plan is played as planned;
//! closed loop, the base error is measured at the pre-grasp pose (the true displacement,
//! plus noise when asked) and the rest of the task is re-planned there with the same grasp
//! set and planner before it is executed.
//!
//! Entry point: [`base_error`] with [`StudySettings`] → [`Study`].

use rand::Rng;
use rayon::prelude::*;
use serde::Serialize;

use super::{SimSettings, simulate};
use crate::error::{Result, check_range};
use crate::grasp::GraspSet;
use crate::math::{Pose, Real};
use crate::planning::{
    End, Plan, PlanRequest, PlannerKind, PlannerSettings, TaskRequest, TaskSettings, Termination,
    Trajectory, TrajectorySettings, plan_task, time_task,
};
use crate::problem::Problem;
use crate::rng::{Stream, stream};

/// Settings of a base-error study. Defaults in brackets.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StudySettings {
    /// [100] Random draws, split evenly over the five bands.
    pub draws: usize,
    /// [0] Seed of the draws (and of the closed loop's re-planning).
    pub seed: u64,
    /// [false] Re-plan at the measured base before the approach.
    pub closed_loop: bool,
    /// [0, 0] Measurement noise of the closed loop: σ of x and y (m), σ of yaw (rad).
    pub noise: [Real; 2],
    /// [1, 2, 3, 5, 7, 10 cm] The translation ladder.
    pub ladder_xy: Vec<Real>,
    /// [1, 2, 3, 5, 7, 10°] The yaw ladder (rad).
    pub ladder_yaw: Vec<Real>,
}

impl Default for StudySettings {
    fn default() -> Self {
        StudySettings {
            draws: 100,
            seed: 0,
            closed_loop: false,
            noise: [0.0, 0.0],
            ladder_xy: vec![0.01, 0.02, 0.03, 0.05, 0.07, 0.1],
            ladder_yaw: [1.0, 2.0, 3.0, 5.0, 7.0, 10.0]
                .iter()
                .map(|d: &Real| d.to_radians())
                .collect(),
        }
    }
}

/// A displacement of the true base from the planned one, in the planned base's frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Offset {
    pub x: Real,
    pub y: Real,
    pub yaw: Real,
}

impl Offset {
    /// The true base when the robot was planned at `base`.
    pub fn apply(&self, base: &Pose) -> Pose {
        base * Pose::from_parts(
            nalgebra::Translation3::new(self.x, self.y, 0.0),
            nalgebra::UnitQuaternion::from_axis_angle(&nalgebra::Vector3::z_axis(), self.yaw),
        )
    }
}

/// One played offset.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Trial {
    pub offset: Offset,
    pub success: bool,
    pub final_rho: Vec<Real>,
    /// Why it failed (the simulation's reason, or the re-planning's).
    pub reason: String,
    /// Closed loop: the re-planning's time (s).
    pub replan_seconds: Option<Real>,
}

/// Draws in one band and how many succeeded.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Band {
    /// E.g. "±2 cm" or "±3°".
    pub label: String,
    pub draws: usize,
    pub successes: usize,
}

/// The largest error survived along each direction (every smaller rung succeeded too; 0
/// when the first rung fails).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Survived {
    pub x_plus: Real,
    pub x_minus: Real,
    pub y_plus: Real,
    pub y_minus: Real,
    pub yaw_plus: Real,
    pub yaw_minus: Real,
}

/// A base-error study of one plan.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Study {
    pub planner: String,
    pub closed_loop: bool,
    /// At the planned base.
    pub nominal: Trial,
    pub survived: Survived,
    pub bands: Vec<Band>,
    pub ladder: Vec<Trial>,
    pub draws: Vec<Trial>,
    /// Median re-planning time of the closed loop (s).
    pub replan_median: Option<Real>,
    pub seconds: Real,
}

/// What a study plays.
pub struct Subject<'a> {
    pub problem: &'a Problem,
    pub grasps: &'a GraspSet,
    pub plan: &'a Plan,
    /// The plan with its approach, timed ([`super::plan_trajectory`]).
    pub trajectory: &'a Trajectory,
    pub planner: &'a PlannerSettings,
    pub task: &'a TaskSettings,
    pub limits: &'a TrajectorySettings,
    pub sim: &'a SimSettings,
}

impl Subject<'_> {
    /// Plays the plan with the true base displaced by `o`.
    fn trial(&self, o: Offset, s: &StudySettings, index: u64) -> Result<Trial> {
        let truth = o.apply(&self.plan.base);
        let mut replan_seconds = None;
        let traj = if s.closed_loop {
            // The measured base: the truth, plus noise.
            let mut rng = stream(
                s.seed,
                Stream::BaseError {
                    trial: index as usize + 1,
                },
            );
            let mut gauss = |sigma: Real| {
                if sigma == 0.0 {
                    return 0.0;
                }
                // Box–Muller.
                let (u, v): (Real, Real) = (rng.random::<Real>().max(1e-12), rng.random());
                sigma * (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
            };
            let measured = Offset {
                x: o.x + gauss(s.noise[0]),
                y: o.y + gauss(s.noise[0]),
                yaw: o.yaw + gauss(s.noise[1]),
            }
            .apply(&self.plan.base);
            let started = std::time::Instant::now();
            let planner = PlannerKind::parse(&self.plan.planner)?;
            let req = TaskRequest {
                plan: PlanRequest {
                    planner,
                    base: Some(measured),
                    seed: self.plan.seed,
                    settings: self.planner.clone(),
                },
                q_start: Some(self.trajectory.samples[0].q.clone()),
                stages: Vec::new(),
                end: End::Stay,
                settings: self.task.clone(),
            };
            let task = plan_task(
                self.problem,
                self.grasps,
                &req,
                &Termination::new(None, None),
            )?;
            replan_seconds = Some(started.elapsed().as_secs_f64());
            if !task.status.is_solved() {
                return Ok(Trial {
                    offset: o,
                    success: false,
                    final_rho: self.problem.start.clone(),
                    reason: format!("re-planning at the measured base: {}", task.status.reason()),
                    replan_seconds,
                });
            }
            std::borrow::Cow::Owned(time_task(self.problem, &task, self.limits)?)
        } else {
            std::borrow::Cow::Borrowed(self.trajectory)
        };
        let out = simulate(self.problem, &traj, &truth, self.sim)?;
        Ok(Trial {
            offset: o,
            success: out.success,
            final_rho: out.final_rho,
            reason: if out.success {
                String::new()
            } else {
                out.reason
            },
            replan_seconds,
        })
    }
}

/// The study (see the module doc); trials run in parallel (rayon), each deterministic.
pub fn base_error(subject: &Subject<'_>, s: &StudySettings) -> Result<Study> {
    let started = std::time::Instant::now();
    let f = "<study settings>";
    check_range(f, "draws", s.draws as Real, 0.0, 1e6)?;
    check_range(f, "noise[0]", s.noise[0], 0.0, 1.0)?;
    check_range(f, "noise[1]", s.noise[1], 0.0, 1.0)?;
    for &v in s.ladder_xy.iter().chain(&s.ladder_yaw) {
        check_range(f, "ladder", v, 0.0, 1.0)?;
    }
    let nominal = Offset {
        x: 0.0,
        y: 0.0,
        yaw: 0.0,
    };
    // The ladder: +x, -x, +y, -y, +yaw, -yaw.
    let mut ladder = Vec::new();
    for (dir, rungs) in [
        ([1.0, 0.0, 0.0], &s.ladder_xy),
        ([-1.0, 0.0, 0.0], &s.ladder_xy),
        ([0.0, 1.0, 0.0], &s.ladder_xy),
        ([0.0, -1.0, 0.0], &s.ladder_xy),
        ([0.0, 0.0, 1.0], &s.ladder_yaw),
        ([0.0, 0.0, -1.0], &s.ladder_yaw),
    ] {
        for &r in rungs {
            ladder.push(Offset {
                x: dir[0] * r,
                y: dir[1] * r,
                yaw: dir[2] * r,
            });
        }
    }
    // The bands: (label, half-width in x and y, half-width in yaw).
    let bands: [(&str, Real, Real); 5] = [
        ("±1 cm", 0.01, 0.0),
        ("±2 cm", 0.02, 0.0),
        ("±5 cm", 0.05, 0.0),
        ("±1°", 0.0, 1.0_f64.to_radians()),
        ("±3°", 0.0, 3.0_f64.to_radians()),
    ];
    let mut rng = stream(s.seed, Stream::BaseError { trial: 0 });
    let mut draws = Vec::new();
    let mut band_of = Vec::new();
    for i in 0..s.draws {
        let b = i * bands.len() / s.draws.max(1);
        let (_, xy, yaw) = bands[b];
        let mut u = || 2.0 * rng.random::<Real>() - 1.0;
        draws.push(Offset {
            x: xy * u(),
            y: xy * u(),
            yaw: yaw * u(),
        });
        band_of.push(b);
    }
    let all: Vec<Offset> = std::iter::once(nominal)
        .chain(ladder.iter().copied())
        .chain(draws.iter().copied())
        .collect();
    let trials = all
        .par_iter()
        .enumerate()
        .map(|(i, &o)| subject.trial(o, s, i as u64))
        .collect::<Result<Vec<Trial>>>()?;
    let nominal = trials[0].clone();
    let ladder_trials = trials[1..1 + ladder.len()].to_vec();
    let draw_trials = trials[1 + ladder.len()..].to_vec();
    let survived_along = |k: usize, n: usize, rungs: &[Real]| -> Real {
        let mut best = 0.0;
        for (j, &r) in rungs.iter().enumerate().take(n) {
            if !ladder_trials[k + j].success {
                break;
            }
            best = r;
        }
        best
    };
    let (nx, ny) = (s.ladder_xy.len(), s.ladder_yaw.len());
    let survived = Survived {
        x_plus: survived_along(0, nx, &s.ladder_xy),
        x_minus: survived_along(nx, nx, &s.ladder_xy),
        y_plus: survived_along(2 * nx, nx, &s.ladder_xy),
        y_minus: survived_along(3 * nx, nx, &s.ladder_xy),
        yaw_plus: survived_along(4 * nx, ny, &s.ladder_yaw),
        yaw_minus: survived_along(4 * nx + ny, ny, &s.ladder_yaw),
    };
    let bands = bands
        .iter()
        .enumerate()
        .map(|(b, (label, _, _))| {
            let mine: Vec<&Trial> = draw_trials
                .iter()
                .zip(&band_of)
                .filter(|(_, bb)| **bb == b)
                .map(|(t, _)| t)
                .collect();
            Band {
                label: label.to_string(),
                draws: mine.len(),
                successes: mine.iter().filter(|t| t.success).count(),
            }
        })
        .collect();
    let mut replans: Vec<Real> = trials.iter().filter_map(|t| t.replan_seconds).collect();
    replans.sort_by(|a, b| a.total_cmp(b));
    let replan_median = (!replans.is_empty()).then(|| replans[replans.len() / 2]);
    Ok(Study {
        planner: subject.plan.planner.clone(),
        closed_loop: s.closed_loop,
        nominal,
        survived,
        bands,
        ladder: ladder_trials,
        draws: draw_trials,
        replan_median,
        seconds: started.elapsed().as_secs_f64(),
    })
}
