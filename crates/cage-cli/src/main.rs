//! `cage`: plan how a robot arm opens doors and drawers with caging grasps.
//!
//! Exit codes: 0 success, 1 negative result (e.g. the home configuration collides),
//! 2 bad input. Data goes to stdout (`--format json` for machines), logs to stderr.

mod args;
mod check;
mod experiment;
mod fk;
mod grasps;
mod ik;
mod place;
mod plan;
mod python;
mod render;
mod seed;
mod simulate;
mod task;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Result;
use cage_core::grasp::Progress;
use cage_core::scene::{Scene, SceneOptions};
use clap::{Args, Parser, Subcommand, ValueEnum};

#[derive(Parser)]
#[command(
    name = "cage",
    version,
    about = "Manipulation planning with caging grasps",
    propagate_version = true
)]
struct Cli {
    #[command(flatten)]
    global: Global,
    #[command(subcommand)]
    command: Command,
}

#[derive(Args)]
#[command(next_help_heading = "Global options")]
pub(crate) struct Global {
    /// Folder searched for `package://NAME/...` mesh URIs (repeatable; also CAGE_PACKAGE_PATH).
    #[arg(long = "package-path", global = true, value_name = "DIR")]
    pub package_paths: Vec<PathBuf>,
    /// Output format for results on stdout.
    #[arg(long, global = true, value_enum, default_value_t = Format::Text)]
    pub format: Format,
    /// Print less on stderr.
    #[arg(short, long, global = true, conflicts_with = "verbose")]
    pub quiet: bool,
    /// Print more on stderr: the planner's progress (phases, rounds, counters) as it searches.
    #[arg(short, long, global = true)]
    pub verbose: bool,
}

#[derive(Copy, Clone, PartialEq, Eq, ValueEnum)]
pub(crate) enum Format {
    Text,
    Json,
}

#[derive(Subcommand)]
enum Command {
    /// Load a scene and report on its robot, object, collision setup and seed grasp.
    Check(check::CheckArgs),
    /// Print every link pose of the robot at a configuration.
    Fk(fk::FkArgs),
    /// Inverse kinematics: the arm configuration(s) that put the tip at a pose.
    Ik(ik::IkArgs),
    /// Generate the scene's grasp set (cached beside the scene) and report its counts.
    Grasps(grasps::GraspsArgs),
    /// Plan the task: load or generate the grasp set, plan, validate the plan, summarize.
    /// Exit 0 with a valid plan, 1 when none was found (the reason is printed).
    Plan(plan::PlanArgs),
    /// The whole task: the scene's [[stages]] (open, carry, release, close, move; none:
    /// open the object) from the robot's configuration to home, validated, timed and
    /// validated again; writes the trajectory (-o) and the task (--plan).
    Task(task::TaskArgs),
    /// Run the planners over many base placements: records (streamed, resumable), Tables I
    /// and II, feasibility maps and time distributions, in an output folder.
    Experiment(experiment::ExperimentArgs),
    /// Where should the robot stand? Feasible base placements, the most robust first.
    Place(place::PlaceArgs),
    /// Draw the scene's collision geometry in orthographic views (SVG or PNG).
    Render(render::RenderArgs),
    /// Propose seed grasps around the handle from the hand's and handle's geometry, best
    /// first; `--write` puts the best into the scene's [seed_grasp]. Exit 1 when none.
    Seed(seed::SeedArgs),
    /// Play a plan (or trajectory; none: plan the scene) in physics: does the object reach
    /// its goal? `--base-error`: the base error it survives, open and closed loop, beside
    /// the fixed-grasp plan. Exit 0 when it does, 1 when not.
    Simulate(simulate::SimulateArgs),
    /// Watch the scene (and a plan, grasp set or experiment) in the browser: a viser server
    /// with a time slider and play button. Runs in cage's Python package (`cage[view]`;
    /// the Python is CAGE_PYTHON, else python3).
    View(python::ViewArgs),
    /// Write a plan or trajectory as a rerun recording (.rrd; open it with `rerun`). Runs in
    /// cage's Python package (`cage[view]`).
    Record(python::RecordArgs),
}

/// A scene argument as a file: the path itself, or a bundled scene's name (`manus-door`).
/// A name that is neither is an error listing the bundled scenes.
pub(crate) fn scene_file(scene: &Path) -> Result<PathBuf> {
    Ok(cage_core::scenes::resolve(scene)?)
}

pub(crate) fn load(scene: &Path, g: &Global) -> Result<Scene> {
    let scene = &scene_file(scene)?;
    let s = Scene::load(
        scene,
        &SceneOptions {
            package_paths: g.package_paths.clone(),
        },
    )?;
    if s.seed_proposed && !g.quiet {
        eprintln!(
            "note: {} has no [seed_grasp]; using the proposed seed {} (`cage seed --write` keeps it in the file)",
            scene.display(),
            short_pose(&s.seed_grasp)
        );
    }
    Ok(s)
}

/// A pose for messages: `xyz [x, y, z], quat_wxyz [w, x, y, z]` at 4 decimals.
pub(crate) fn short_pose(p: &cage_core::Pose) -> String {
    let t = p.translation.vector;
    let q = cage_core::math::quat_wxyz(p);
    format!(
        "xyz [{:.4}, {:.4}, {:.4}], quat_wxyz [{:.4}, {:.4}, {:.4}, {:.4}]",
        t.x, t.y, t.z, q[0], q[1], q[2], q[3]
    )
}

fn main() -> ExitCode {
    // The mesh-file library panics on some malformed files; cage catches those and reports
    // an error naming the file, so they need no panic message of their own.
    let default_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        if !cage_core::geometry::in_mesh_reader() {
            default_hook(info);
        }
    }));
    let cli = Cli::parse();
    match run(&cli) {
        Ok(code) => code,
        Err(e) => {
            if let Some(io) = e.downcast_ref::<std::io::Error>()
                && io.kind() == std::io::ErrorKind::BrokenPipe
            {
                return ExitCode::SUCCESS;
            }
            if cli.global.format == Format::Json {
                let kind = e
                    .downcast_ref::<cage_core::Error>()
                    .map(|c| c.kind())
                    .unwrap_or("error");
                let top = e.to_string();
                let msg = e
                    .chain()
                    .skip(1)
                    .map(|c| c.to_string())
                    .filter(|c| !top.contains(c.as_str()))
                    .fold(top.clone(), |m, c| format!("{m}: {c}"));
                println!(
                    "{}",
                    serde_json::json!({ "error": { "kind": kind, "message": msg } })
                );
            }
            let top = e.to_string();
            eprintln!("error: {top}");
            // A cause the message already quotes (an I/O error's) is not repeated.
            for cause in e.chain().skip(1) {
                let c = cause.to_string();
                if !top.contains(&c) {
                    eprintln!("  caused by: {c}");
                }
            }
            ExitCode::from(2)
        }
    }
}

fn run(cli: &Cli) -> Result<ExitCode> {
    let g = &cli.global;
    let mut out = std::io::stdout().lock();
    match &cli.command {
        Command::Check(a) => check::run(a, g, &mut out),
        Command::Fk(a) => fk::run(a, g, &mut out),
        Command::Ik(a) => ik::run(a, g, &mut out),
        Command::Grasps(a) => grasps::run(a, g, &mut out),
        Command::Plan(a) => plan::run(a, &load(a.scene(), g)?, g, &mut out),
        Command::Task(a) => task::run(a, &load(a.scene(), g)?, g, &mut out),
        Command::Experiment(a) => experiment::run(a, &load(a.scene(), g)?, g, &mut out),
        Command::Place(a) => place::run(a, &load(a.scene(), g)?, g, &mut out),
        Command::Render(a) => render::run(a, g, &mut out),
        Command::Seed(a) => seed::run(a, g, &mut out),
        Command::Simulate(a) => simulate::run(a, &load(a.scene(), g)?, g, &mut out),
        Command::View(a) => python::view(a, g),
        Command::Record(a) => python::record(a, g),
    }
}

/// The library's progress reports drawn as an indicatif bar on stderr.
pub(crate) struct Bar {
    bar: Option<indicatif::ProgressBar>,
}

impl Bar {
    pub fn new(quiet: bool) -> Self {
        let bar = (!quiet).then(|| {
            let b = indicatif::ProgressBar::new(0);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "{msg:>18} [{bar:40}] {pos}/{len} {per_sec} eta {eta}",
                )
                .expect("template")
                .progress_chars("=> "),
            );
            b
        });
        Bar { bar }
    }
    pub fn done(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

impl Progress for Bar {
    fn start(&self, phase: &str, total: u64) {
        if let Some(b) = &self.bar {
            b.set_message(phase.to_string());
            b.set_length(total);
            b.set_position(0);
        }
    }
    fn advance(&self, n: u64) {
        if let Some(b) = &self.bar {
            b.inc(n);
        }
    }
}
