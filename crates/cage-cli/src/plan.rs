//! `cage plan`: load (or generate) the grasp set, plan, validate, summarize, write the plan.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Result, bail};
use cage_core::planning::{PlanRequest, PlanStatus, PlannerKind, checked_plan};
use cage_core::scene::Scene;
use clap::Args;

use crate::args::{load_grasps, planner_arg, seconds_arg, termination};
use crate::{Format, Global};

#[derive(Args)]
pub struct PlanArgs {
    /// Scene file (TOML).
    scene: PathBuf,
    /// discrete, randomized or fixed (default: the scene's [planner] planner, else discrete).
    #[arg(long, value_parser = planner_arg)]
    planner: Option<PlannerKind>,
    /// Grasp set file (default: the cache beside the scene, generated when missing).
    #[arg(long)]
    grasps: Option<PathBuf>,
    /// Seed of the randomized planner.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Time limit, e.g. 5s, 250ms, 2.5 (seconds); 0 for none (default: the scene's, 5 s).
    #[arg(long, value_parser = seconds_arg)]
    time_limit: Option<f64>,
    /// Limit on expanded search nodes.
    #[arg(long)]
    max_expansions: Option<usize>,
    /// Base placement: x, y (m) and yaw (rad) in the world; height, roll and pitch stay the
    /// scene's.
    #[arg(long, num_args = 3, allow_negative_numbers = true, value_names = ["X", "Y", "YAW"])]
    base: Option<Vec<f64>>,
    /// Write the plan: .json (versioned, re-loadable) or .csv (one row per step).
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Overwrite an existing output file.
    #[arg(long)]
    force: bool,
    /// Plan the whole task from the robot's configuration now (one value per planned
    /// joint): free motion, the straight approach, the caging plan, and with --end the
    /// retreat. The output file then holds the task's segments.
    #[arg(long, num_args = 1.., allow_negative_numbers = true, value_name = "Q")]
    start_q: Option<Vec<f64>>,
    /// Where the robot ends the task: `home`, or a configuration (one value per joint).
    #[arg(long, num_args = 1.., allow_negative_numbers = true, value_name = "home|Q")]
    end: Option<Vec<String>>,
    /// Smooth the caging plan (fewer grasp switches); on by default for a whole task.
    #[arg(long, conflicts_with = "no_smooth")]
    smooth: bool,
    /// Do not smooth the caging plan of a whole task.
    #[arg(long)]
    no_smooth: bool,
    /// Also time the whole task (TOPP-RA under the URDF's velocity limits, 2 rad/s²,
    /// the object at up to 0.5 rad/s) and write the trajectory: .json or .csv.
    #[arg(long, requires = "start_q")]
    trajectory: Option<PathBuf>,
    /// Also write the timed whole task in the ROS 2 layout (.yaml): the arm's
    /// FollowJointTrajectory goal, and the hand's beside it (NAME.hand.yaml).
    #[arg(long, requires = "start_q")]
    ros2: Option<PathBuf>,
    /// Sampling period of the trajectory, e.g. 4ms (default 4 ms).
    #[arg(long, value_parser = seconds_arg, requires = "trajectory")]
    period: Option<f64>,
}

impl PlanArgs {
    pub fn scene(&self) -> &PathBuf {
        &self.scene
    }
}

pub fn run(a: &PlanArgs, s: &Scene, g: &Global, out: &mut impl Write) -> Result<ExitCode> {
    let mut opts = s.planner.clone();
    let kind = a.planner.unwrap_or(opts.planner);
    if let Some(t) = a.time_limit {
        opts.time_limit = t;
    }
    if let Some(m) = a.max_expansions {
        opts.max_expansions = Some(m);
    }
    if let Some(o) = &a.output {
        if o.exists() && !a.force {
            bail!("{} exists; pass --force to overwrite it", o.display());
        }
        if !matches!(o.extension().and_then(|e| e.to_str()), Some("json" | "csv")) {
            bail!("{}: the plan file must end in .json or .csv", o.display());
        }
    }
    let base = match &a.base {
        Some(v) => {
            if v.iter().any(|x| !x.is_finite()) {
                bail!("--base {v:?}: every value must be finite");
            }
            Some(s.placed_base(v[0], v[1], v[2]))
        }
        None => None,
    };
    let grasps = load_grasps(s, a.grasps.as_ref(), g)?;
    let req = PlanRequest {
        planner: kind,
        base,
        seed: a.seed,
        settings: opts.clone(),
    };
    let term = termination(g);
    if a.start_q.is_some() || a.end.is_some() {
        crate::task::check_ros2_output(&a.ros2, a.force)?;
        let whole = crate::task::Whole {
            start_q: a.start_q.clone(),
            end: crate::task::end_arg(a.end.as_deref())?,
            stages: Vec::new(),
            smooth: !a.no_smooth,
            task_file: a.output.clone(),
            trajectory: a.trajectory.clone(),
            ros2: a.ros2.clone(),
            period: a.period,
            picture: None,
        };
        return crate::task::run_whole(&whole, s, g, &grasps, req, &term, out);
    }
    let checked = checked_plan(s, &grasps, &req, &term, a.smooth)?;
    if let Some(r) = &checked.smoothing
        && !g.quiet
    {
        eprintln!(
            "smoothed: grasp switches {} -> {}, joint path {:.2} -> {:.2} rad ({:.1} ms)",
            r.switches_before,
            r.switches_after,
            r.length_before,
            r.length_after,
            r.seconds * 1e3
        );
    }
    let valid = checked.valid();
    let (p, report) = (checked.plan, checked.report);
    if let Some(o) = &a.output {
        p.save(s, o)?;
    }
    if g.format == Format::Json {
        let (status, reason) = (p.status.name().replace('_', " "), p.status.reason());
        let v = serde_json::json!({
            "scene": s.name,
            "planner": kind.name(),
            "status": status,
            "reason": reason,
            "steps": p.steps.len(),
            "grasp_switches": p.grasp_switches(),
            "stats": p.stats,
            "grasps": grasps.grasps.len(),
            "contact_grasps": grasps.contact.len(),
            "valid": report.as_ref().map(|r| r.is_valid()),
            "failures": report.as_ref().map(|r| &r.failures),
            "output": a.output,
        });
        writeln!(out, "{}", serde_json::to_string_pretty(&v)?)?;
    } else {
        let st = &p.stats;
        let counts = format!(
            "{:.1} ms; {} expansions, {} IK calls, {} collision checks",
            st.seconds * 1e3,
            st.expansions,
            st.ik_calls,
            st.collision_checks
        );
        match &p.status {
            PlanStatus::Solved => writeln!(
                out,
                "{kind} on {}: solved, {} steps, {} grasp switches ({counts})",
                s.name,
                p.steps.len(),
                p.grasp_switches()
            )?,
            other => writeln!(
                out,
                "{kind} on {}: {}: {} ({counts})",
                s.name,
                other.name().replace('_', " "),
                other.reason()
            )?,
        }
        if let Some(r) = &report {
            if r.is_valid() {
                writeln!(
                    out,
                    "validated: every step in the grasp set, ends in the contact set, ε1 {} ε2 {}, no collision (edges at {} rad)",
                    opts.bounds.epsilon1, opts.bounds.epsilon2, opts.bounds.edge_resolution
                )?;
            } else {
                writeln!(out, "INVALID PLAN (a planner bug; please report it): {r}")?;
            }
        }
        if let Some(o) = &a.output
            && !g.quiet
        {
            eprintln!("wrote {}", o.display());
        }
    }
    Ok(if p.status.is_solved() && valid {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
