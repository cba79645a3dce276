//! `cage task`: the scene's whole task (its `[[stages]]`, or open the object), planned from
//! the robot's configuration, validated, timed, validated again, written as a trajectory.
//! Also what `cage plan --start-q/--end` runs.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Result, bail};
use cage_core::grasp::GraspSet;
use cage_core::planning::{
    CLEARANCE_REPORTED, End, GAP_RAMP, PlanRequest, PlannerKind, SegmentClearance, Stage,
    TaskRequest, TaskSettings, Termination, checked_task,
};
use cage_core::render::{View, task_picture, write_image};
use cage_core::scene::Scene;
use clap::Args;

use crate::args::{load_grasps, planner_arg, seconds_arg, termination};
use crate::{Format, Global};

#[derive(Args)]
pub struct TaskArgs {
    /// Scene file (TOML); its [[stages]] are the task (none: open the object).
    scene: PathBuf,
    /// Write the timed trajectory: .json (versioned) or .csv (one row per sample).
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Also write the planned task (its segments): .json or .csv.
    #[arg(long)]
    plan: Option<PathBuf>,
    /// Also write the trajectory in the ROS 2 layout (.yaml): the arm's
    /// control_msgs/action/FollowJointTrajectory goal, and the hand's beside it
    /// (NAME.hand.yaml), for `ros2 action send_goal ... "$(cat FILE)"`.
    #[arg(long)]
    ros2: Option<PathBuf>,
    /// Overwrite existing output files.
    #[arg(long)]
    force: bool,
    /// The robot's configuration now, one value per planned joint (default: home).
    #[arg(long, num_args = 1.., allow_negative_numbers = true, value_name = "Q")]
    start_q: Option<Vec<f64>>,
    /// Where the robot ends: `home` (default), `stay`, or a configuration.
    #[arg(long, num_args = 1.., allow_negative_numbers = true, value_name = "home|stay|Q")]
    end: Option<Vec<String>>,
    /// discrete, randomized or fixed (default: the scene's [planner] planner).
    #[arg(long, value_parser = planner_arg)]
    planner: Option<PlannerKind>,
    /// Grasp set file (default: the cache beside the scene, generated when missing).
    #[arg(long)]
    grasps: Option<PathBuf>,
    /// Seed of the planners (the caging plans and the free motions).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Time limit of each caging plan, e.g. 5s (default: the scene's).
    #[arg(long, value_parser = seconds_arg)]
    time_limit: Option<f64>,
    /// Sampling period of the trajectory, e.g. 4ms (default: the scene's [limits], 4 ms).
    #[arg(long, value_parser = seconds_arg)]
    period: Option<f64>,
    /// Do not smooth the caging plans.
    #[arg(long)]
    no_smooth: bool,
    /// Draw the task, one panel per stage (.svg or .png).
    #[arg(long)]
    picture: Option<PathBuf>,
    /// The pictures' view: front, side or top.
    #[arg(long, default_value = "top", requires = "picture")]
    view: String,
}

impl TaskArgs {
    pub fn scene(&self) -> &PathBuf {
        &self.scene
    }
}

/// A whole task as the CLI asks for it.
pub(crate) struct Whole {
    pub start_q: Option<Vec<f64>>,
    pub end: End,
    /// Empty: open the object to the task's goal.
    pub stages: Vec<Stage>,
    pub smooth: bool,
    pub task_file: Option<PathBuf>,
    pub trajectory: Option<PathBuf>,
    /// The ROS 2 goals (the trajectory is timed for them).
    pub ros2: Option<PathBuf>,
    pub period: Option<f64>,
    /// Draw the task (one panel per stage) in this view.
    pub picture: Option<(PathBuf, View)>,
}

/// `--end`: `home`, `stay` or a configuration (absent: stay).
pub(crate) fn end_arg(v: Option<&[String]>) -> Result<End> {
    let Some(v) = v else {
        return Ok(End::Stay);
    };
    if v.len() == 1 && v[0].eq_ignore_ascii_case("home") {
        return Ok(End::Home);
    }
    if v.len() == 1 && v[0].eq_ignore_ascii_case("stay") {
        return Ok(End::Stay);
    }
    let q = v
        .iter()
        .map(|x| {
            x.parse::<f64>().map_err(|_| {
                anyhow::anyhow!(
                    "--end {}: `{x}` is neither `home`, `stay` nor a number",
                    v.join(" ")
                )
            })
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(End::At(q))
}

/// Refuses a ROS 2 output path that exists (or whose hand file does) without `--force`,
/// or that does not end in .yaml or .yml.
pub(crate) fn check_ros2_output(p: &Option<PathBuf>, force: bool) -> Result<()> {
    let Some(o) = p else {
        return Ok(());
    };
    if !matches!(o.extension().and_then(|e| e.to_str()), Some("yaml" | "yml")) {
        bail!("{}: the ROS 2 file must end in .yaml or .yml", o.display());
    }
    let stem = o
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    for f in [o.clone(), o.with_file_name(format!("{stem}.hand.yaml"))] {
        if f.exists() && !force {
            bail!("{} exists; pass --force to overwrite it", f.display());
        }
    }
    Ok(())
}

/// Refuses an output path that exists (without `--force`) or has another extension.
fn check_output(p: &Option<PathBuf>, force: bool, what: &str) -> Result<()> {
    if let Some(o) = p {
        if o.exists() && !force {
            bail!("{} exists; pass --force to overwrite it", o.display());
        }
        if !matches!(o.extension().and_then(|e| e.to_str()), Some("json" | "csv")) {
            bail!("{}: the {what} file must end in .json or .csv", o.display());
        }
    }
    Ok(())
}

pub fn run(a: &TaskArgs, s: &Scene, g: &Global, out: &mut impl Write) -> Result<ExitCode> {
    check_output(&a.output, a.force, "trajectory")?;
    check_output(&a.plan, a.force, "task")?;
    check_ros2_output(&a.ros2, a.force)?;
    let view = match View::parse_list(&a.view)?.as_slice() {
        [v] => *v,
        _ => bail!("--view {}: one of front, side, top", a.view),
    };
    if let Some(p) = &a.picture {
        if p.exists() && !a.force {
            bail!("{} exists; pass --force to overwrite it", p.display());
        }
        if !matches!(p.extension().and_then(|e| e.to_str()), Some("svg" | "png")) {
            bail!("{}: the picture must end in .svg or .png", p.display());
        }
    }
    let mut settings = s.planner.clone();
    if let Some(t) = a.time_limit {
        settings.time_limit = t;
    }
    let req = PlanRequest {
        planner: a.planner.unwrap_or(settings.planner),
        base: None,
        seed: a.seed,
        settings,
    };
    // A scene with stages says where the task ends; without, the task goes home.
    let end = match &a.end {
        None if s.stages.is_empty() => End::Home,
        None => End::Stay,
        Some(v) => end_arg(Some(v))?,
    };
    // A task that cages nothing (only move, carry, release) grows no grasp set.
    let grasps = if a.grasps.is_some() || cage_core::planning::needs_grasps(&s.stages) {
        load_grasps(s, a.grasps.as_ref(), g)?
    } else {
        GraspSet::none(s)
    };
    let term = termination(g);
    let whole = Whole {
        start_q: Some(a.start_q.clone().unwrap_or_else(|| s.home.clone())),
        end,
        stages: s.stages.clone(),
        smooth: !a.no_smooth,
        task_file: a.plan.clone(),
        trajectory: Some(a.output.clone().unwrap_or_default()),
        ros2: a.ros2.clone(),
        period: a.period,
        picture: a.picture.clone().map(|p| (p, view)),
    };
    run_whole(&whole, s, g, &grasps, req, &term, out)
}

/// A length in mm below 1 cm, else in cm.
fn length(m: f64) -> String {
    if m.abs() < 0.01 {
        format!("{:.1} mm", m * 1e3)
    } else {
        format!("{:.1} cm", m * 1e2)
    }
}

/// What a segment keeps, for the summary: the gap a free motion promises (and why less than
/// asked), and the least distance at its waypoints with that pair.
fn clearance_note(c: Option<&SegmentClearance>, keeps: bool) -> String {
    let Some(c) = c else {
        return String::new();
    };
    let least = match &c.least {
        Some(l) => format!(
            "least {} (`{}` to `{}`, waypoint {})",
            length(l.distance),
            l.link,
            l.other,
            l.waypoint
        ),
        None => format!("nothing within {}", length(CLEARANCE_REPORTED)),
    };
    if !keeps {
        return format!("checked exactly, {least}");
    }
    let g = c.promised;
    if g.is_full() {
        format!("keeps {}, {least}", length(g.full))
    } else {
        format!(
            "keeps {} (an end is that close; the {} asked from {GAP_RAMP} rad off its ends), {least}",
            length(g.ends),
            length(g.full)
        )
    }
}

/// Plans, validates, times (when `w.trajectory` is given: an empty path times without
/// writing), validates the trajectory, writes, summarizes.
pub(crate) fn run_whole(
    w: &Whole,
    s: &Scene,
    g: &Global,
    grasps: &GraspSet,
    plan: PlanRequest,
    term: &Termination,
    out: &mut impl Write,
) -> Result<ExitCode> {
    let req = TaskRequest {
        plan,
        q_start: w.start_q.clone(),
        stages: w.stages.clone(),
        end: w.end.clone(),
        settings: TaskSettings {
            smooth: w.smooth,
            ..TaskSettings::default()
        },
    };
    let wants_time = w
        .trajectory
        .clone()
        .or_else(|| w.ros2.as_ref().map(|_| PathBuf::new()));
    let mut timing = s.limits.clone();
    if let Some(p) = w.period {
        timing.period = p;
    }
    let checked = checked_task(s, grasps, &req, wants_time.as_ref().map(|_| &timing), term)?;
    let (t, report) = (&checked.task, &checked.report);
    let valid = checked.valid();
    let timed = checked
        .trajectory
        .as_ref()
        .zip(wants_time.as_ref())
        .map(|((traj, r), path)| (traj, r, path.clone()));
    // Nothing is written unless everything validated.
    if valid {
        if let Some(o) = &w.task_file
            && t.status.is_solved()
        {
            t.save(s, o)?;
        }
        if let Some((traj, _, path)) = &timed
            && !path.as_os_str().is_empty()
        {
            traj.save(path)?;
        }
        if let (Some((traj, _, _)), Some(path)) = (&timed, &w.ros2) {
            for f in cage_core::planning::save_ros2(traj, path)? {
                if !g.quiet {
                    eprintln!("wrote {}", f.display());
                }
            }
        }
        if let Some((path, view)) = &w.picture
            && t.status.is_solved()
        {
            let svg = task_picture(s, t, *view, 3)?;
            write_image(&svg, path)?;
        }
    }
    let lengths = t.segment_lengths();
    let stage_name = |k: usize| t.stages.get(k).map_or("", |s| s.name.as_str());
    if g.format == Format::Json {
        let segs: Vec<_> = t
            .segments
            .iter()
            .zip(&lengths)
            .enumerate()
            .map(|(k, (sg, l))| {
                serde_json::json!({
                    "stage": stage_name(sg.stage), "kind": sg.kind,
                    "waypoints": sg.q.len(), "length": l,
                    "hand": [sg.hand.first(), sg.hand.last()],
                    "clearance": checked.clearances.get(k),
                })
            })
            .collect();
        let v = serde_json::json!({
            "scene": s.name,
            "planner": req.plan.planner.name(),
            "status": t.status.name().replace('_', " "),
            "reason": t.status.reason(),
            "seconds": t.seconds,
            "stages": t.stages.iter().map(|s| &s.name).collect::<Vec<_>>(),
            "segments": segs,
            "smoothing": t.smoothing,
            "valid": report.as_ref().map(|r| r.is_valid()),
            "failures": report.as_ref().map(|r| &r.failures),
            "task_file": w.task_file,
            "trajectory": timed.as_ref().map(|(tr, r, path)| serde_json::json!({
                "file": (!path.as_os_str().is_empty()).then_some(path),
                "duration": tr.duration(), "samples": tr.samples.len(),
                "valid": r.is_valid(), "failures": r.failures,
            })),
        });
        writeln!(out, "{}", serde_json::to_string_pretty(&v)?)?;
    } else {
        if t.status.is_solved() {
            writeln!(
                out,
                "task on {}: {} stages solved in {:.1} ms with the {} planner",
                s.name,
                t.stages.len(),
                t.seconds * 1e3,
                req.plan.planner
            )?;
        } else {
            writeln!(
                out,
                "task on {}: {}: {}",
                s.name,
                t.status.name().replace('_', " "),
                t.status.reason()
            )?;
        }
        let width = t
            .stages
            .iter()
            .map(|s| s.name.chars().count())
            .max()
            .unwrap_or(0);
        for (k, (sg, l)) in t.segments.iter().zip(&lengths).enumerate() {
            let kind = serde_json::to_value(sg.kind)?;
            let motion = if sg.kind.moves_hand() {
                let (a, b) = (sg.hand[0], sg.hand[sg.hand.len() - 1]);
                format!("the hand {:.0} -> {:.0} % open", a * 100.0, b * 100.0)
            } else {
                format!("{l:.2} rad")
            };
            writeln!(
                out,
                "  {:<width$}  {:<10} {:>4} waypoints, {motion}; {}",
                stage_name(sg.stage),
                kind.as_str().unwrap_or(""),
                sg.q.len(),
                clearance_note(checked.clearances.get(k), sg.kind.keeps_clearance())
            )?;
        }
        for r in t.smoothing.iter().flatten() {
            writeln!(
                out,
                "  smoothing: grasp switches {} -> {}, caging path {:.2} -> {:.2} rad",
                r.switches_before, r.switches_after, r.length_before, r.length_after
            )?;
        }
        if let Some(r) = &report {
            if r.is_valid() {
                writeln!(
                    out,
                    "validated: every segment joined, in limits and collision-free (items where the task put them); every caging plan valid"
                )?;
            } else {
                writeln!(out, "INVALID TASK (a planner bug; please report it): {r}")?;
            }
        }
        if let Some((traj, r, _)) = &timed {
            writeln!(
                out,
                "trajectory: {:.2} s, {} samples every {} ms{}",
                traj.duration(),
                traj.samples.len(),
                traj.period * 1e3,
                if r.is_valid() {
                    "; every sample within the position, velocity and acceleration limits and collision-free".to_string()
                } else {
                    format!("; INVALID: {r}")
                }
            )?;
        }
        if !g.quiet && valid {
            for p in [
                &w.task_file,
                &timed.as_ref().map(|x| x.2.clone()),
                &w.picture.as_ref().map(|x| x.0.clone()),
            ]
            .into_iter()
            .flatten()
            .filter(|p| !p.as_os_str().is_empty())
            {
                if t.status.is_solved() {
                    eprintln!("wrote {}", p.display());
                }
            }
        }
    }
    Ok(if t.status.is_solved() && valid {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
