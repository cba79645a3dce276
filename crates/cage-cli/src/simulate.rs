//! `cage simulate`: play a plan (with its approach) or a trajectory in physics and say
//! whether the object reaches its goal; with `--base-error`, the base error the plan
//! survives, open loop and (with `--closed-loop`) re-planned at the measured base, beside
//! the fixed-grasp baseline when the scene is planned here.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Result, bail};
use cage_core::grasp::GraspSet;
use cage_core::planning::{MotionFile, Plan, PlanRequest, PlannerKind, TaskSettings, plan, smooth};
use cage_core::scene::Scene;
use cage_core::sim::study::{Offset, Study, StudySettings, Subject, base_error};
use cage_core::sim::{SimOutcome, SimSettings, plan_trajectory, simulate};
use clap::Args;

use crate::args::{load_grasps, planner_arg, termination};
use crate::{Format, Global};

#[derive(Args)]
pub struct SimulateArgs {
    /// Scene file (TOML).
    scene: PathBuf,
    /// A plan file (`cage plan -o`, played from its pre-grasp pose) or a trajectory file
    /// (`cage task -o`). Without one, the scene is planned here.
    input: Option<PathBuf>,
    /// Planner when the scene is planned here (default: the scene's).
    #[arg(long, value_parser = planner_arg)]
    planner: Option<PlannerKind>,
    /// Grasp set file (default: the cache beside the scene).
    #[arg(long)]
    grasps: Option<PathBuf>,
    /// Planner seed when the scene is planned here.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Where the robot really stands: x, y (m) and yaw (rad) off the planned base, in its frame.
    #[arg(long, num_args = 3, allow_negative_numbers = true, value_names = ["X", "Y", "YAW"])]
    offset: Option<Vec<f64>>,
    /// Study the base error the plan survives (ladders along x, y, yaw; random draws in bands).
    #[arg(long)]
    base_error: bool,
    /// Random draws of the study.
    #[arg(long, default_value_t = 100, requires = "base_error")]
    draws: usize,
    /// Also re-plan at the measured base before the approach (closed loop).
    #[arg(long, requires = "base_error")]
    closed_loop: bool,
    /// Measurement noise of the closed loop: σ of x and y (m), σ of yaw (rad).
    #[arg(long, num_args = 2, value_names = ["XY", "YAW"], requires = "closed_loop")]
    noise: Option<Vec<f64>>,
    /// Gravity on (the scene's [sim] gravity otherwise; default off).
    #[arg(long)]
    gravity: bool,
    /// Damping of the object's task joints (N·m·s/rad; default: the scene's [sim]).
    #[arg(long, allow_negative_numbers = true)]
    damping: Option<f64>,
    /// Friction coefficient of every contact (default: the scene's [sim]).
    #[arg(long, allow_negative_numbers = true)]
    friction: Option<f64>,
    /// Draw the object's simulated value against the plan's, and the hand force (.svg, .png).
    #[arg(long, conflicts_with = "base_error")]
    plot: Option<PathBuf>,
    /// Write the outcome (or the studies) as JSON.
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Overwrite an existing output file; play a plan file made for another scene (or for
    /// this one before it changed).
    #[arg(long)]
    force: bool,
}

impl SimulateArgs {
    pub fn scene(&self) -> &PathBuf {
        &self.scene
    }
}

fn settings(a: &SimulateArgs, s: &Scene) -> Result<SimSettings> {
    let mut set = s.sim.clone();
    set.gravity |= a.gravity;
    if let Some(d) = a.damping {
        set.damping = d;
    }
    if let Some(f) = a.friction {
        set.friction = f;
    }
    set.validate(s)?;
    Ok(set)
}

/// Plans the scene with `kind` (smoothed, as `cage plan` does).
fn plan_here(
    s: &Scene,
    grasps: &GraspSet,
    kind: PlannerKind,
    seed: u64,
    g: &Global,
) -> Result<Plan> {
    let req = PlanRequest {
        planner: kind,
        base: None,
        seed,
        settings: s.planner.clone(),
    };
    let p = plan(s, grasps, &req, &termination(g))?;
    if !p.status.is_solved() {
        bail!("no {kind} plan to simulate: {}", p.status.reason());
    }
    Ok(smooth(s, grasps, &p, &req)?.0)
}

fn print_outcome(out: &mut impl Write, what: &str, o: &SimOutcome) -> Result<()> {
    writeln!(
        out,
        "{what}: {} — {}",
        if o.success { "SUCCESS" } else { "FAILED" },
        o.reason
    )?;
    writeln!(
        out,
        "  lag {:.3?} (largest at {:.2} s), tracking error {:.4}, peak hand–object force {:.1} N, \
         arm contact {:.1} N, penetration {:.1} mm; {:.1} s simulated in {} steps, {:.1} ms",
        o.peaks.max_lag,
        o.peaks.max_lag_time,
        o.peaks.tracking_error,
        o.peaks.peak_force,
        o.peaks.arm_force,
        o.peaks.max_penetration * 1e3,
        o.duration,
        o.steps,
        o.seconds * 1e3
    )?;
    Ok(())
}

fn print_studies(out: &mut impl Write, studies: &[Study]) -> Result<()> {
    let cm = |v: f64| format!("{:.0}", v * 100.0);
    let deg = |v: f64| format!("{:.0}", v.to_degrees());
    let labels: Vec<String> = studies[0].bands.iter().map(|b| b.label.clone()).collect();
    writeln!(
        out,
        "{:<11} {:<6} {:>7}  largest error survived (cm, deg)  share of draws that succeed",
        "", "", ""
    )?;
    writeln!(
        out,
        "{:<11} {:<6} {:>7}  {:>3} {:>3} {:>3} {:>3} {:>4} {:>4}   {}   replan",
        "planner",
        "loop",
        "nominal",
        "x+",
        "x-",
        "y+",
        "y-",
        "yaw+",
        "yaw-",
        labels
            .iter()
            .map(|l| format!("{l:>7}"))
            .collect::<Vec<_>>()
            .join(" ")
    )?;
    for st in studies {
        let s = &st.survived;
        writeln!(
            out,
            "{:<11} {:<6} {:>7}  {:>3} {:>3} {:>3} {:>3} {:>4} {:>4}   {}   {}",
            st.planner,
            if st.closed_loop { "closed" } else { "open" },
            if st.nominal.success { "ok" } else { "FAIL" },
            cm(s.x_plus),
            cm(s.x_minus),
            cm(s.y_plus),
            cm(s.y_minus),
            deg(s.yaw_plus),
            deg(s.yaw_minus),
            st.bands
                .iter()
                .map(|b| format!("{:>7}", format!("{}/{}", b.successes, b.draws)))
                .collect::<Vec<_>>()
                .join(" "),
            st.replan_median
                .map(|t| format!("{:.0} ms", t * 1e3))
                .unwrap_or_else(|| "-".into())
        )?;
    }
    Ok(())
}

pub fn run(a: &SimulateArgs, s: &Scene, g: &Global, out: &mut impl Write) -> Result<ExitCode> {
    if let Some(o) = &a.output
        && o.exists()
        && !a.force
    {
        bail!("{} exists; pass --force to overwrite it", o.display());
    }
    if let Some(p) = &a.plot {
        if p.exists() && !a.force {
            bail!("{} exists; pass --force to overwrite it", p.display());
        }
        if !matches!(p.extension().and_then(|e| e.to_str()), Some("svg" | "png")) {
            bail!("{}: the plot must end in .svg or .png", p.display());
        }
    }
    let set = settings(a, s)?;
    let task = TaskSettings::default();
    let input = a
        .input
        .as_deref()
        .map(|p| MotionFile::load_for(s, p, a.force))
        .transpose()?;
    let grasps = load_grasps(s, a.grasps.as_ref(), g)?;
    if a.base_error {
        let plans: Vec<Plan> = match input {
            Some(MotionFile::Plan(p)) => vec![p],
            Some(MotionFile::Trajectory(_)) => bail!(
                "--base-error studies a plan (its approach and caging): give a plan file, or none \
                 to plan the scene here"
            ),
            None => {
                let kind = a.planner.unwrap_or(s.planner.planner);
                let mut v = vec![plan_here(s, &grasps, kind, a.seed, g)?];
                if kind != PlannerKind::Fixed {
                    match plan_here(s, &grasps, PlannerKind::Fixed, a.seed, g) {
                        Ok(p) => v.push(p),
                        Err(e) => eprintln!("note: no fixed-grasp plan beside it: {e}"),
                    }
                }
                v
            }
        };
        let mut studies = Vec::new();
        for p in &plans {
            let traj = plan_trajectory(s, &grasps, p, &s.planner, &task, &s.limits)?;
            let subject = Subject {
                problem: s,
                grasps: &grasps,
                plan: p,
                trajectory: &traj,
                planner: &s.planner,
                task: &task,
                limits: &s.limits,
                sim: &set,
            };
            let loops: &[bool] = if a.closed_loop {
                &[false, true]
            } else {
                &[false]
            };
            for &closed_loop in loops {
                let st = StudySettings {
                    draws: a.draws,
                    seed: a.seed,
                    closed_loop,
                    noise: match &a.noise {
                        Some(n) => [n[0], n[1]],
                        None => [0.0, 0.0],
                    },
                    ..StudySettings::default()
                };
                if !g.quiet {
                    eprintln!(
                        "studying the {} plan, {} loop: {} trials ...",
                        p.planner,
                        if closed_loop { "closed" } else { "open" },
                        1 + st.ladder_xy.len() * 4 + st.ladder_yaw.len() * 2 + st.draws
                    );
                }
                studies.push(base_error(&subject, &st)?);
            }
        }
        if let Some(o) = &a.output {
            cage_core::io::write_atomic(o, serde_json::to_string_pretty(&studies)?.as_bytes())?;
        }
        if g.format == Format::Json {
            writeln!(out, "{}", serde_json::to_string_pretty(&studies)?)?;
        } else {
            print_studies(out, &studies)?;
        }
        let ok = studies.iter().all(|st| st.nominal.success);
        return Ok(if ok {
            ExitCode::SUCCESS
        } else {
            ExitCode::from(1)
        });
    }
    let (what, traj, base) = match input {
        Some(MotionFile::Trajectory(t)) => ("trajectory".to_string(), t, s.base_pose),
        Some(MotionFile::Plan(p)) => {
            let t = plan_trajectory(s, &grasps, &p, &s.planner, &task, &s.limits)?;
            (format!("{} plan", p.planner), t, p.base)
        }
        None => {
            let kind = a.planner.unwrap_or(s.planner.planner);
            let p = plan_here(s, &grasps, kind, a.seed, g)?;
            let t = plan_trajectory(s, &grasps, &p, &s.planner, &task, &s.limits)?;
            (format!("{kind} plan"), t, p.base)
        }
    };
    let truth = match &a.offset {
        Some(v) => {
            if v.iter().any(|x| !x.is_finite()) {
                bail!("--offset {v:?}: every value must be finite");
            }
            Offset {
                x: v[0],
                y: v[1],
                yaw: v[2],
            }
            .apply(&base)
        }
        None => base,
    };
    let o = simulate(s, &traj, &truth, &set)?;
    if let Some(p) = &a.plot {
        let svg = cage_core::figures::sim_trace(&o, &s.object)?;
        cage_core::render::write_image(&svg, p)?;
    }
    if let Some(f) = &a.output {
        cage_core::io::write_atomic(f, serde_json::to_string_pretty(&o)?.as_bytes())?;
    }
    if g.format == Format::Json {
        writeln!(out, "{}", serde_json::to_string_pretty(&o)?)?;
    } else {
        print_outcome(out, &what, &o)?;
    }
    Ok(if o.success {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
