//! `cage experiment` (many base placements × planners, records streamed, tables, figures,
//! resumable) and `cage place` (where the robot should stand).

use std::collections::HashSet;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Mutex;

use anyhow::{Context, Result, bail};
use cage_core::experiment::{ExperimentOptions, Record, Sampling, Summary, rank_placements, run};
use cage_core::figures::{feasibility_map, time_histogram};
use cage_core::grasp::{GraspSet, geometry_hash};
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
        default_planners: &[PlannerKind],
        default_trials: usize,
    ) -> Result<ExperimentOptions> {
        let mut o = ExperimentOptions {
            planners: default_planners.to_vec(),
            trials: default_trials,
            ..ExperimentOptions::default()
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

const FILES: [&str; 6] = [
    "experiment.json",
    "records.jsonl",
    "summary.md",
    "feasibility.svg",
    "feasibility.png",
    "times.png",
];

fn identity(s: &Scene, g: &GraspSet, o: &ExperimentOptions) -> serde_json::Value {
    serde_json::json!({
        "format": "cage-experiment",
        "version": 1,
        "scene": s.name,
        "scene_file": s.path,
        "geometry_hash": geometry_hash(s),
        "grasp_seed": g.seed,
        "grasps": g.grasps.len(),
        "contact_grasps": g.contact.len(),
        "base": cage_core::scene::PoseSpec::from_pose(&s.base_pose),
        "placement": s.spec.placement,
        "planner_options": s.spec.planner,
        "experiment": o,
    })
}

/// Reads the finished trials' records (a trial is finished when every planner has one); a
/// last line cut short by an interruption is dropped.
fn read_records(path: &Path, planners: usize) -> Result<Vec<Record>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut recs: Vec<Record> = Vec::new();
    let lines: Vec<&str> = text.lines().collect();
    for (i, l) in lines.iter().enumerate() {
        match serde_json::from_str::<Record>(l) {
            Ok(r) => recs.push(r),
            Err(_) if i + 1 == lines.len() => {}
            Err(e) => bail!("{}: line {}: not a record: {e}", path.display(), i + 1),
        }
    }
    let mut per: std::collections::HashMap<usize, usize> = Default::default();
    for r in &recs {
        *per.entry(r.trial).or_default() += 1;
    }
    recs.retain(|r| per[&r.trial] == planners);
    Ok(recs)
}

fn sorted(mut recs: Vec<Record>) -> Vec<Record> {
    recs.sort_by_key(|r| (r.trial, r.planner));
    recs
}

pub fn run_experiment(
    a: &ExperimentArgs,
    s: &Scene,
    g: &Global,
    out: &mut impl Write,
) -> Result<ExitCode> {
    let opts = a.trials.options(&PlannerKind::ALL, 200)?;
    let grasps = load_grasps(s, g)?;
    let dir = a
        .output
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("experiment-{}", s.name)));
    let id = identity(s, &grasps, &opts);
    let id_path = dir.join("experiment.json");
    let rec_path = dir.join("records.jsonl");
    let mut done_recs: Vec<Record> = Vec::new();
    if id_path.exists() {
        let old: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&id_path)?)
            .with_context(|| format!("{} is not an experiment file", id_path.display()))?;
        if old != id && !a.force {
            bail!(
                "{} holds a different experiment (scene, grasp set, options or seed differ); pass --force to replace it, or -o another folder",
                dir.display()
            );
        }
        if old == id && !a.force {
            if !a.resume {
                bail!(
                    "{} already holds this experiment; pass --resume to continue it or --force to start over",
                    dir.display()
                );
            }
            if rec_path.exists() {
                done_recs = read_records(&rec_path, opts.planners.len())?;
            }
        }
    } else if !a.force
        && let Some(f) = FILES.iter().map(|f| dir.join(f)).find(|p| p.exists())
    {
        bail!("{} exists; pass --force to overwrite it", f.display());
    }
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    std::fs::write(&id_path, serde_json::to_string_pretty(&id)? + "\n")?;
    // Finished trials are kept, a cut-off line is dropped: rewrite, then append.
    {
        let mut f = std::fs::File::create(&rec_path)?;
        for r in &done_recs {
            writeln!(f, "{}", serde_json::to_string(r)?)?;
        }
    }
    let done: HashSet<usize> = done_recs.iter().map(|r| r.trial).collect();
    if !done.is_empty() && !g.quiet {
        eprintln!(
            "resuming: {} of {} trials already done",
            done.len(),
            opts.count()
        );
    }
    let file = Mutex::new(
        std::fs::OpenOptions::new()
            .append(true)
            .open(&rec_path)
            .with_context(|| format!("opening {}", rec_path.display()))?,
    );
    let sink = |recs: &[Record]| {
        let mut f = file.lock().expect("not poisoned");
        for r in recs {
            let _ = writeln!(f, "{}", serde_json::to_string(r).expect("serializable"));
        }
        let _ = f.flush();
    };
    let bar = Bar::new(g.quiet);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.trials.threads.unwrap_or(0))
        .build()?;
    let t0 = std::time::Instant::now();
    let new = pool.install(|| run(s, &grasps, &opts, &s.spec.planner, &done, &sink, &bar))?;
    bar.done();
    let secs = t0.elapsed().as_secs_f64();
    let all = sorted(done_recs.into_iter().chain(new).collect());
    let summary = Summary::new(s, &grasps, &all);
    let md = summary.to_markdown();
    std::fs::write(dir.join("summary.md"), &md)?;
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
    let (set, src) = GraspSet::for_scene(s, 0, &bar)?;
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
            let mut o = a
                .trials
                .options(&[PlannerKind::Discrete, PlannerKind::Randomized], 200)?;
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
                    &s.spec.planner,
                    &HashSet::new(),
                    &|_| {},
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
                s.path.display(),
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
