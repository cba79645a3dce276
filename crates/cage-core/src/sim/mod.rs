//! Physics execution: does the door really open? A timed trajectory (a whole task, or a
//! caging plan after its straight approach) is played on the robot as a rapier articulation
//! with torque-limited joint servos, against the articulated object with damped task joints
//! (feature `sim`, on by default). The hand only touches the handle: the object moves when
//! the fingers push it, and lags, slips or stays behind when they do not.
//!
//! Entry points: [`simulate`] (a trajectory at a base: where the robot really stands) →
//! [`SimOutcome`] (success, the object's final value, lag, tracking error, peak hand–handle
//! force, penetration, and the [`SimTrace`]); [`plan_trajectory`] (a plan file's plan
//! with its approach, timed); [`SimSettings`] (a scene's `[sim]`); [`study`] (the base
//! error a plan survives, open and closed loop). Building blocks: [`Engine`] (the physics
//! world), [`Recorder`] and [`play`].

#[cfg(feature = "sim")]
mod engine;
pub mod settings;
#[cfg(feature = "sim")]
pub mod study;

pub use settings::SimSettings;

#[cfg(feature = "sim")]
pub use engine::{Engine, StepContacts};

#[cfg(feature = "sim")]
mod run {
    use serde::Serialize;

    use super::SimSettings;
    use super::engine::Engine;
    use crate::error::{Error, Result};
    use crate::grasp::GraspSet;
    use crate::math::{Pose, Real};
    use crate::model::JointKind;
    use crate::planning::{
        Plan, PlannerSettings, TaskSettings, Trajectory, TrajectorySettings, ValidationOptions,
        task_from_plan, time_task, validate,
    };
    use crate::problem::Problem;

    /// The object, the arm and the contacts over time (one row per trajectory period).
    #[derive(Debug, Clone, Default, PartialEq, Serialize)]
    pub struct SimTrace {
        pub t: Vec<Real>,
        /// The object's planned configuration.
        pub rho_plan: Vec<Vec<Real>>,
        /// The object's simulated configuration.
        pub rho: Vec<Vec<Real>>,
        /// Largest |q_target − q| over the arm's joints.
        pub tracking: Vec<Real>,
        /// Normal force between the hand and the handle (N).
        pub force: Vec<Real>,
    }

    /// What happened when a trajectory was played in physics.
    #[derive(Debug, Clone, PartialEq, Serialize)]
    pub struct SimOutcome {
        /// The object ended within the tolerance of its goal.
        pub success: bool,
        /// Why not (or what it reached).
        pub reason: String,
        pub final_rho: Vec<Real>,
        /// The trajectory's last object configuration.
        pub goal: Vec<Real>,
        /// The largest lag, tracking error, forces and penetration along the way.
        #[serde(flatten)]
        pub peaks: Peaks,
        /// Simulated time (s) and physics steps.
        pub duration: Real,
        pub steps: usize,
        /// Wall-clock time of the simulation (s).
        pub seconds: Real,
        pub trace: SimTrace,
    }

    /// The worst moments of a simulation.
    #[derive(Debug, Clone, Default, PartialEq, Serialize)]
    pub struct Peaks {
        /// Largest |rho_plan − rho| along the way, per task joint, and when.
        pub max_lag: Vec<Real>,
        pub max_lag_time: Real,
        /// Largest |q_target − q| of any arm joint along the way (rad or m).
        pub tracking_error: Real,
        /// Peak normal force between the hand and the object (N).
        pub peak_force: Real,
        /// Peak normal force between the arm (not the hand) and anything (N).
        pub arm_force: Real,
        /// Deepest penetration of the robot into the object or an obstacle (m).
        pub max_penetration: Real,
    }

    /// Accumulates a simulation's peaks and trace while trajectories are played.
    #[derive(Debug, Clone, Default)]
    pub struct Recorder {
        pub trace: SimTrace,
        pub peaks: Peaks,
        pub steps: usize,
        /// Trace every this many steps.
        every: usize,
    }

    impl Recorder {
        pub fn new(k: usize, every: usize) -> Recorder {
            Recorder {
                peaks: Peaks {
                    max_lag: vec![0.0; k],
                    ..Peaks::default()
                },
                every: every.max(1),
                ..Recorder::default()
            }
        }
    }

    /// The target (q, qd, rho) of a trajectory at time `t` (clamped to its ends), linear
    /// between samples; `cursor` is the sample index the last call stopped at. Returns the
    /// hand's opening there.
    fn target(
        traj: &Trajectory,
        t: Real,
        cursor: &mut usize,
        q: &mut [Real],
        qd: &mut [Real],
        rho: &mut [Real],
    ) -> Real {
        let s = &traj.samples;
        while *cursor + 1 < s.len() && s[*cursor + 1].t <= t {
            *cursor += 1;
        }
        let a = &s[*cursor];
        let Some(b) = s.get(*cursor + 1).filter(|b| b.t > a.t && t > a.t) else {
            q.copy_from_slice(&a.q);
            rho.copy_from_slice(&a.rho);
            if *cursor + 1 >= s.len() {
                qd.fill(0.0);
            } else {
                qd.copy_from_slice(&a.qd);
            }
            return a.hand;
        };
        let w = ((t - a.t) / (b.t - a.t)).clamp(0.0, 1.0);
        for i in 0..q.len() {
            q[i] = a.q[i] + w * (b.q[i] - a.q[i]);
            qd[i] = a.qd[i] + w * (b.qd[i] - a.qd[i]);
        }
        for ((r, x), y) in rho.iter_mut().zip(&a.rho).zip(&b.rho) {
            *r = x + w * (y - x);
        }
        a.hand + w * (b.hand - a.hand)
    }

    /// Plays `traj` on `engine` from its start up to `until` (its end when `None`; times
    /// relative to the trajectory's start), then holds the last targets for `settle` seconds.
    /// The hand takes the trajectory's opening at every step ([`Engine::set_hand`]); every
    /// contact is on throughout.
    pub fn play(
        engine: &mut Engine,
        traj: &Trajectory,
        until: Option<Real>,
        settle: Real,
        dt: Real,
        rec: &mut Recorder,
    ) {
        let dof = traj.joint_names.len();
        let k = traj.object_joints.len();
        let (mut q, mut qd, mut rho_plan) = (vec![0.0; dof], vec![0.0; dof], vec![0.0; k]);
        let (mut q_sim, mut rho) = (vec![0.0; dof], vec![0.0; k]);
        let end = until.unwrap_or(traj.duration()).min(traj.duration());
        let steps = ((end + settle) / dt).ceil().max(0.0) as usize;
        let mut cursor = 0;
        for i in 1..=steps {
            let t = (i as Real * dt).min(end);
            let opening = target(traj, t, &mut cursor, &mut q, &mut qd, &mut rho_plan);
            engine
                .set_hand(opening)
                .expect("the trajectory's hand openings lie within [0, 1] (checked on load)");
            let c = engine.step(&q, &qd);
            engine.q(&mut q_sim);
            engine.rho(&mut rho);
            let track = q
                .iter()
                .zip(&q_sim)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, Real::max);
            let pk = &mut rec.peaks;
            pk.tracking_error = pk.tracking_error.max(track);
            pk.peak_force = pk.peak_force.max(c.hand_object_force);
            pk.arm_force = pk.arm_force.max(c.arm_force);
            pk.max_penetration = pk.max_penetration.max(c.penetration);
            for j in 0..k {
                let lag = (rho_plan[j] - rho[j]).abs();
                if lag > pk.max_lag[j] {
                    pk.max_lag[j] = lag;
                    pk.max_lag_time = engine.t;
                }
            }
            rec.steps += 1;
            if rec.steps.is_multiple_of(rec.every) {
                rec.trace.t.push(engine.t);
                rec.trace.rho_plan.push(rho_plan.clone());
                rec.trace.rho.push(rho.clone());
                rec.trace.tracking.push(track);
                rec.trace.force.push(c.hand_object_force);
            }
        }
    }

    /// Refuses a trajectory for another robot or object, or with non-finite values.
    pub fn check_trajectory(problem: &Problem, traj: &Trajectory) -> Result<()> {
        let bad = |message: String| Error::Invalid {
            what: "trajectory".into(),
            message,
        };
        let names = problem.robot.tree.joint_names();
        if traj.joint_names != names {
            return Err(bad(format!(
                "its joints {:?} are not the scene's {names:?}: a trajectory for another robot",
                traj.joint_names
            )));
        }
        let object = problem.object.tree.joint_names();
        if traj.object_joints != object {
            return Err(bad(format!(
                "its object joints {:?} are not the scene's {object:?}",
                traj.object_joints
            )));
        }
        if traj.samples.is_empty() {
            return Err(bad("it has no samples".into()));
        }
        for (i, s) in traj.samples.iter().enumerate() {
            let finite =
                s.t.is_finite() && s.q.iter().chain(&s.qd).chain(&s.rho).all(|v| v.is_finite());
            if !finite {
                return Err(bad(format!(
                    "sample {i} (t = {}) has a non-finite value",
                    s.t
                )));
            }
            if s.q.len() != names.len() || s.qd.len() != names.len() || s.rho.len() != object.len()
            {
                return Err(bad(format!("sample {i} has the wrong number of values")));
            }
            if !(0.0..=1.0).contains(&s.hand) {
                return Err(bad(format!(
                    "sample {i} (t = {}) has the hand at opening {}, outside [0, 1]",
                    s.t, s.hand
                )));
            }
        }
        if traj.hand_joint_names != problem.hand.joints {
            return Err(bad(format!(
                "its hand joints {:?} are not the scene's {:?}",
                traj.hand_joint_names, problem.hand.joints
            )));
        }
        Ok(())
    }

    /// Whether `rho` is within the settings' tolerance of `goal`.
    pub fn reached(problem: &Problem, rho: &[Real], goal: &[Real], s: &SimSettings) -> bool {
        problem
            .object
            .tree
            .active
            .iter()
            .zip(rho.iter().zip(goal))
            .all(|(j, (r, g))| {
                let tol = if j.kind == JointKind::Prismatic {
                    s.distance_tolerance
                } else {
                    s.angle_tolerance
                };
                (r - g).abs() <= tol
            })
    }

    /// The outcome of a recording that ended with the object at `final_rho`.
    pub fn outcome(
        problem: &Problem,
        rec: Recorder,
        final_rho: Vec<Real>,
        goal: Vec<Real>,
        settings: &SimSettings,
        duration: Real,
        started: std::time::Instant,
    ) -> SimOutcome {
        let success = reached(problem, &final_rho, &goal, settings);
        let reason = if success {
            format!("the object reached {final_rho:.3?} (goal {goal:.3?})")
        } else {
            format!(
                "the object stopped at {final_rho:.3?}, goal {goal:.3?} (tolerance {:.1}° / {} m); \
                 largest lag {:.3?} at t = {:.2} s, largest tracking error {:.3}",
                settings.angle_tolerance.to_degrees(),
                settings.distance_tolerance,
                rec.peaks.max_lag,
                rec.peaks.max_lag_time,
                rec.peaks.tracking_error
            )
        };
        SimOutcome {
            success,
            reason,
            final_rho,
            goal,
            peaks: rec.peaks,
            duration,
            steps: rec.steps,
            seconds: started.elapsed().as_secs_f64(),
            trace: rec.trace,
        }
    }

    /// Plays a trajectory with the robot really standing at `base` (the planned base, or
    /// one displaced from it): the arm starts at the first sample, the object at its first
    /// object configuration. Bad input (another robot's trajectory, non-finite values, bad
    /// settings) is an error; a door that does not open is the outcome.
    pub fn simulate(
        problem: &Problem,
        traj: &Trajectory,
        base: &Pose,
        settings: &SimSettings,
    ) -> Result<SimOutcome> {
        let started = std::time::Instant::now();
        check_trajectory(problem, traj)?;
        let first = &traj.samples[0];
        let mut engine = Engine::new(problem, base, &first.q, &first.rho, settings)?;
        let every = (traj.period / settings.dt).round().max(1.0) as usize;
        let mut rec = Recorder::new(first.rho.len(), every);
        play(
            &mut engine,
            traj,
            None,
            settings.settle,
            settings.dt,
            &mut rec,
        );
        let mut rho = vec![0.0; first.rho.len()];
        engine.rho(&mut rho);
        let goal = traj.samples.last().expect("checked").rho.clone();
        Ok(outcome(
            problem, rec, rho, goal, settings, engine.t, started,
        ))
    }

    /// A plan file's plan as the trajectory a robot at its pre-grasp pose executes: the
    /// straight approach onto its first grasp, then the plan, timed. A plan for another
    /// robot, one the validator refuses in this scene, one that is not solved, or whose
    /// approach cannot be built, is an error naming why.
    pub fn plan_trajectory(
        problem: &Problem,
        grasps: &GraspSet,
        plan: &Plan,
        planner: &PlannerSettings,
        task: &TaskSettings,
        limits: &TrajectorySettings,
    ) -> Result<Trajectory> {
        let names = problem.robot.tree.joint_names();
        if plan.joint_names != names {
            return Err(Error::Invalid {
                what: "plan".into(),
                message: format!(
                    "its joints {:?} are not the scene's {names:?}: a plan for another robot",
                    plan.joint_names
                ),
            });
        }
        let report = validate(problem, grasps, plan, &ValidationOptions::from(planner));
        if !report.is_valid() {
            return Err(Error::Invalid {
                what: "plan".into(),
                message: format!("it is not a valid plan for this scene: {report}"),
            });
        }
        let t = task_from_plan(problem, grasps, plan, planner, task)?;
        if !t.status.is_solved() {
            return Err(Error::Invalid {
                what: "plan".into(),
                message: format!("nothing to simulate: {}", t.status.reason()),
            });
        }
        time_task(problem, &t, limits)
    }
}

#[cfg(feature = "sim")]
pub use run::{
    Peaks, Recorder, SimOutcome, SimTrace, check_trajectory, outcome, plan_trajectory, play,
    reached, simulate,
};
