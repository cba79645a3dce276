//! `cage experiment`: many base placements × planners, records streamed, tables, figures,
//! resumable (the folder logic is the core's `experiment::RecordStore`).

use std::collections::HashSet;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use cage_core::experiment::{ExperimentOptions, RecordStore, Sampling, identity, run_stored};
use cage_core::figures::{feasibility_map, time_histogram};
use cage_core::grasp::GraspSet;
use cage_core::planning::PlannerKind;
use cage_core::render::write_image;
use cage_core::scene::Scene;
use clap::Args;

use crate::{Bar, Format, Global};

/// What to run: shared by `experiment` and `place`.
#[derive(Args)]
pub(crate) struct TrialArgs {
    /// Random placements instead of the default sampling (experiment: 200 random; place: a
    /// 9 × 9 × 5 grid).
    #[arg(long, conflicts_with = "grid", allow_negative_numbers = true, value_parser = crate::args::count_arg)]
    pub(crate) trials: Option<usize>,
    /// A grid of NX × NY × NYAW placements over the region instead of random ones.
    #[arg(long, num_args = 3, value_names = ["NX", "NY", "NYAW"], allow_negative_numbers = true, value_parser = crate::args::count_arg)]
    pub(crate) grid: Option<Vec<usize>>,
    /// Comma-separated planners (discrete, randomized, fixed; experiment default: all, place:
    /// discrete and randomized).
    #[arg(long, value_delimiter = ',', value_parser = crate::args::planner_arg)]
    pub(crate) planners: Option<Vec<PlannerKind>>,
    /// Experiment seed: placements and each trial's planner seed derive from it.
    #[arg(long, default_value_t = 0)]
    pub(crate) seed: u64,
    /// Worker threads (default: all cores).
    #[arg(long, allow_negative_numbers = true, value_parser = crate::args::count_arg)]
    pub(crate) threads: Option<usize>,
    /// Time limit per planner per trial, e.g. 2s, 500ms (experiment default 2 s, place 1 s).
    #[arg(long, value_parser = crate::args::seconds_arg)]
    pub(crate) time_limit: Option<f64>,
    /// Expansion limit per planner per trial (for runs that must repeat bit for bit).
    #[arg(long)]
    pub(crate) max_expansions: Option<usize>,
}

impl TrialArgs {
    /// The flags over `defaults` and the scene's placement region.
    pub(crate) fn options(
        &self,
        scene: &Scene,
        defaults: ExperimentOptions,
    ) -> Result<ExperimentOptions> {
        let mut o = scene.experiment_options(defaults);
        if let Some(n) = self.trials {
            o.sampling = Sampling::Random;
            o.trials = n;
        }
        if let Some(g) = &self.grid {
            o.sampling = Sampling::Grid;
            o.grid = [g[0], g[1], g[2]];
        }
        if let Some(p) = &self.planners {
            let mut seen = HashSet::new();
            o.planners = p.iter().copied().filter(|k| seen.insert(*k)).collect();
        }
        o.seed = self.seed;
        if let Some(t) = self.time_limit {
            o.time_limit = t;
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
    /// Also play every solved plan in physics (the scene's [sim]); Table I gains
    /// "executes in physics".
    #[arg(long)]
    simulate: bool,
}

impl ExperimentArgs {
    pub fn scene(&self) -> &PathBuf {
        &self.scene
    }
}

pub fn run(a: &ExperimentArgs, s: &Scene, g: &Global, out: &mut impl Write) -> Result<ExitCode> {
    let mut opts = a.trials.options(s, ExperimentOptions::default())?;
    if a.simulate {
        opts.simulate = Some(cage_core::experiment::SimulateOptions {
            sim: s.sim.clone(),
            limits: s.limits.clone(),
        });
    }
    let grasps = load_grasps(s, g)?;
    let dir = a
        .output
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("experiment-{}", s.name)));
    let id = identity(&s.problem, &s.source(), &grasps, &opts, &s.planner);
    let store = RecordStore::open(&dir, &id, opts.planners.len(), a.resume, a.force)
        .map_err(|e| anyhow::anyhow!("{e} (--resume, --force, or -o another folder)"))?;
    if !store.done_trials().is_empty() && !g.quiet {
        eprintln!(
            "resuming: {} of {} trials already done",
            store.done_trials().len(),
            opts.count()
        );
    }
    let bar = Bar::new(g.quiet);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.trials.threads.unwrap_or(0))
        .build()?;
    let t0 = std::time::Instant::now();
    let tally = pool.install(|| run_stored(s, &grasps, &opts, &s.planner, &store, &bar))?;
    bar.done();
    let secs = t0.elapsed().as_secs_f64();
    let summary = tally.summary();
    let md = summary.to_markdown();
    cage_core::io::write_atomic(&dir.join("summary.md"), md.as_bytes())?;
    for (name, fig) in [
        ("feasibility", feasibility_map(s, &tally)),
        ("times", time_histogram(&tally)),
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

pub(crate) fn load_grasps(s: &Scene, g: &Global) -> Result<GraspSet> {
    let bar = Bar::new(g.quiet);
    let (set, src) = s.grasp_set(0, false, &bar)?;
    bar.done();
    if let Some(w) = src.warning() {
        eprintln!("warning: {w}");
    }
    Ok(set)
}
