//! `cage experiment` (many base placements × planners, records streamed, tables, figures,
//! resumable) and `cage place` (where the robot should stand).

use std::collections::HashSet;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use cage_core::experiment::{
    ExperimentOptions, RecordStore, Sampling, Summary, identity, rank_placements, read_records,
    run, run_stored,
};
use cage_core::figures::{feasibility_map, time_histogram};
use cage_core::grasp::GraspSet;
use cage_core::planning::PlannerKind;
use cage_core::render::write_image;
use cage_core::scene::Scene;
use clap::Args;

use crate::plan::parse_time;
use crate::{Bar, Format, Global};

/// What to run: shared by `experiment` and `place`.
#[derive(Args)]
pub struct TrialArgs {
    /// Random placements (ignored with --grid).
    #[arg(long)]
    trials: Option<usize>,
    /// A grid of NX × NY × NYAW placements over the region instead of random ones.
    #[arg(long, num_args = 3, value_names = ["NX", "NY", "NYAW"])]
    grid: Option<Vec<usize>>,
    /// Comma-separated planners (discrete, randomized, fixed).
    #[arg(long, value_delimiter = ',')]
    planners: Option<Vec<String>>,
    /// Experiment seed: placements and each trial's planner seed derive from it.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Time limit per planner per trial, e.g. 2s, 500ms (default 2 s).
    #[arg(long)]
    time_limit: Option<String>,
    /// Expansion limit per planner per trial (for runs that must repeat bit for bit).
    #[arg(long)]
    max_expansions: Option<usize>,
}

impl TrialArgs {
    fn options(
        &self,
        scene: &Scene,
        default_planners: &[PlannerKind],
        default_trials: usize,
    ) -> Result<ExperimentOptions> {
        let mut o = ExperimentOptions {
            planners: default_planners.to_vec(),
            trials: default_trials,
            ..scene.experiment_options()
        };
        if let Some(n) = self.trials {
            o.trials = n;
        }
        if let Some(g) = &self.grid {
            o.sampling = Sampling::Grid;
            o.grid = [g[0], g[1], g[2]];
        }
        if let Some(p) = &self.planners {
            o.planners = p
                .iter()
                .map(|s| PlannerKind::parse(s))
                .collect::<cage_core::Result<Vec<_>>>()?;
            let mut seen = HashSet::new();
            o.planners.retain(|k| seen.insert(*k));
        }
        o.seed = self.seed;
        if let Some(t) = &self.time_limit {
            o.time_limit = parse_time(t)?;
        }
        o.max_expansions = self.max_expansions;
        o.validate()?;
        Ok(o)
    }
}

#[derive(Args)]
pub struct ExperimentArgs {
    /// Scene file (TOML).
    scene: PathBuf,
    #[command(flatten)]
    trials: TrialArgs,
    /// Output folder (default: experiment-<scene name>).
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Continue an interrupted run of the same experiment in the output folder.
    #[arg(long)]
    resume: bool,
    /// Replace what the output folder holds.
    #[arg(long)]
    force: bool,
}

impl ExperimentArgs {
    pub fn scene(&self) -> &PathBuf {
        &self.scene
    }
}

#[derive(Args)]
pub struct PlaceArgs {
    /// Scene file (TOML).
    scene: PathBuf,
    #[command(flatten)]
    trials: TrialArgs,
    /// How many placements to print.
    #[arg(long, default_value_t = 5)]
    top: usize,
    /// Rank the records of an experiment folder instead of running trials.
    #[arg(long)]
    from: Option<PathBuf>,
    /// Metres that one radian of yaw counts as when measuring distances between placements.
    #[arg(long, default_value_t = 0.3)]
    yaw_scale: f64,
}

impl PlaceArgs {
    pub fn scene(&self) -> &PathBuf {
        &self.scene
    }
}

pub fn run_experiment(
    a: &ExperimentArgs,
    s: &Scene,
    g: &Global,
    out: &mut impl Write,
) -> Result<ExitCode> {
    let opts = a.trials.options(s, &PlannerKind::ALL, 200)?;
    let grasps = load_grasps(s, g)?;
    let dir = a
        .output
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("experiment-{}", s.name)));
    let id = identity(&s.problem, &s.source(), &grasps, &opts, &s.planner);
    let store = RecordStore::open(&dir, &id, opts.planners.len(), a.resume, a.force)
        .map_err(|e| anyhow::anyhow!("{e} (--resume, --force, or -o another folder)"))?;
    if !store.done().is_empty() && !g.quiet {
        eprintln!(
            "resuming: {} of {} trials already done",
            store.done().len() / opts.planners.len(),
            opts.count()
        );
    }
    let bar = Bar::new(g.quiet);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.trials.threads.unwrap_or(0))
        .build()?;
    let t0 = std::time::Instant::now();
    let all = pool.install(|| run_stored(s, &grasps, &opts, &s.planner, &store, &bar))?;
    bar.done();
    let secs = t0.elapsed().as_secs_f64();
    let summary = Summary::new(s, &grasps, &all);
    let md = summary.to_markdown();
    cage_core::io::write_atomic(&dir.join("summary.md"), md.as_bytes())?;
    for (name, fig) in [
        ("feasibility", feasibility_map(s, &all, &opts.planners)),
        ("times", time_histogram(&all, &opts.planners)),
    ] {
        match fig {
            Ok(svg) => {
                write_image(&svg, &dir.join(format!("{name}.svg")))?;
                write_image(&svg, &dir.join(format!("{name}.png")))?;
            }
            Err(e) => eprintln!("warning: no {name} figure: {e}"),
        }
    }
    if g.format == Format::Json {
        let v = serde_json::json!({ "dir": dir, "seconds": secs, "summary": summary });
        writeln!(out, "{}", serde_json::to_string_pretty(&v)?)?;
    } else {
        write!(out, "{md}")?;
        writeln!(
            out,
            "\n{} trials in {secs:.1} s; records, summary and figures in {}",
            opts.count(),
            dir.display()
        )?;
    }
    Ok(ExitCode::SUCCESS)
}

fn load_grasps(s: &Scene, g: &Global) -> Result<GraspSet> {
    let bar = Bar::new(g.quiet);
    let (set, src) = s.grasp_set(0, false, &bar)?;
    bar.done();
    if let Some(w) = src.warning() {
        eprintln!("warning: {w}");
    }
    Ok(set)
}

pub fn run_place(a: &PlaceArgs, s: &Scene, g: &Global, out: &mut impl Write) -> Result<ExitCode> {
    let recs = match &a.from {
        Some(dir) => {
            let n = a
                .trials
                .planners
                .as_ref()
                .map_or(PlannerKind::ALL.len(), |p| p.len());
            read_records(&dir.join("records.jsonl"), n)?
        }
        None => {
            let mut o =
                a.trials
                    .options(s, &[PlannerKind::Discrete, PlannerKind::Randomized], 200)?;
            if a.trials.grid.is_none() && a.trials.trials.is_none() {
                o.sampling = Sampling::Grid;
                o.grid = [9, 9, 5];
            }
            if a.trials.time_limit.is_none() {
                o.time_limit = 1.0;
            }
            let grasps = load_grasps(s, g)?;
            let bar = Bar::new(g.quiet);
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(a.trials.threads.unwrap_or(0))
                .build()?;
            let r = pool.install(|| {
                run(
                    s,
                    &grasps,
                    &o,
                    &s.planner,
                    &HashSet::new(),
                    &|_| Ok(()),
                    &bar,
                )
            })?;
            bar.done();
            r
        }
    };
    let ranked = rank_placements(&recs, a.yaw_scale);
    if g.format == Format::Json {
        let top: Vec<_> = ranked.iter().take(a.top).collect();
        writeln!(out, "{}", serde_json::to_string_pretty(&top)?)?;
    } else if ranked.is_empty() {
        writeln!(out, "no placement of the {} tried is feasible", recs.len())?;
    } else {
        writeln!(
            out,
            "{} of {} placements feasible; the most robust first (clearance: distance to the nearest infeasible one):",
            ranked.len(),
            recs.iter().map(|r| r.trial).collect::<HashSet<_>>().len()
        )?;
        for r in ranked.iter().take(a.top) {
            let p = &r.placement;
            writeln!(
                out,
                "  x {:+.3} y {:+.3} yaw {:+.3}   clearance {}   {} in {:.1} ms   (cage plan {} --base {:.3} {:.3} {:.3})",
                p.x,
                p.y,
                p.yaw,
                if r.clearance.is_finite() {
                    format!("{:.3}", r.clearance)
                } else {
                    "∞".into()
                },
                r.planner,
                r.seconds * 1e3,
                s.source(),
                p.x,
                p.y,
                p.yaw
            )?;
        }
    }
    Ok(if ranked.is_empty() {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}
