//! `cage place`: where should the robot stand? Feasible base placements, the most robust
//! first (from new trials over a grid, or from an experiment folder's records).

use std::collections::HashSet;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use cage_core::experiment::{ExperimentOptions, rank_placements, read_records, run as run_trials};
use cage_core::planning::PlannerKind;
use cage_core::scene::Scene;
use clap::Args;

use crate::experiment::{TrialArgs, load_grasps};
use crate::{Bar, Format, Global};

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

pub fn run(a: &PlaceArgs, s: &Scene, g: &Global, out: &mut impl Write) -> Result<ExitCode> {
    let recs = match &a.from {
        Some(dir) => {
            let n = a
                .trials
                .planners
                .as_ref()
                .map_or(PlannerKind::ALL.len(), |p| {
                    p.iter().collect::<HashSet<_>>().len()
                });
            read_records(&dir.join("records.jsonl"), n)?
        }
        None => {
            let o = a.trials.options(s, ExperimentOptions::place_defaults())?;
            let grasps = load_grasps(s, g)?;
            let bar = Bar::new(g.quiet);
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(a.trials.threads.unwrap_or(0))
                .build()?;
            let r = pool.install(|| {
                run_trials(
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
