//! `cage`: plan how a robot arm opens doors and drawers with caging grasps.
//!
//! Exit codes: 0 success, 1 negative result (e.g. the home configuration collides),
//! 2 bad input. Data goes to stdout (`--format json` for machines), logs to stderr.

mod experiment;
mod plan;

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use cage_core::grasp::{CacheState, GraspSet, Progress};
use cage_core::ik::{IkSolver, IkWorkspace, Solutions};
use cage_core::math::{pose_to_matrix, quat_wxyz};
use cage_core::render::{PictureOptions, View, grasp_picture, scene_picture, write_image};
use cage_core::scene::{CheckReport, Scene, SceneOptions};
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
    #[arg(short, long, global = true)]
    pub quiet: bool,
}

#[derive(Copy, Clone, PartialEq, Eq, ValueEnum)]
pub(crate) enum Format {
    Text,
    Json,
}

#[derive(Subcommand)]
enum Command {
    /// Load a scene and report on its robot, object, collision setup and seed grasp.
    Check {
        /// Scene file (TOML).
        scene: PathBuf,
    },
    /// Print every link pose of the robot at a configuration.
    Fk {
        scene: PathBuf,
        /// Joint values (radians / metres), one per planned joint; default: home.
        #[arg(long, num_args = 1.., allow_negative_numbers = true, value_delimiter = ',')]
        q: Option<Vec<f64>>,
    },
    /// Inverse kinematics: the arm configuration(s) that put the tip at a pose.
    Ik {
        scene: PathBuf,
        /// Tip pose in the world: X Y Z QW QX QY QZ (quaternion w first).
        #[arg(long, num_args = 7, allow_negative_numbers = true, value_names = ["X", "Y", "Z", "QW", "QX", "QY", "QZ"], conflicts_with_all = ["matrix", "seed_grasp"])]
        pose: Option<Vec<f64>>,
        /// Tip pose in the world as a 4x4 matrix, 16 numbers row by row.
        #[arg(
            long,
            num_args = 16,
            allow_negative_numbers = true,
            conflicts_with = "seed_grasp"
        )]
        matrix: Option<Vec<f64>>,
        /// Solve for the scene's seed grasp at the object configuration --rho.
        #[arg(long)]
        seed_grasp: bool,
        /// The pose is in the robot's base frame instead of the world.
        #[arg(long)]
        base_frame: bool,
        /// Every distinct solution (redundant arms: free joints swept) instead of the nearest.
        #[arg(long)]
        all: bool,
        /// Configuration to stay near (default: home).
        #[arg(long = "near", num_args = 1.., allow_negative_numbers = true, value_delimiter = ',')]
        near: Option<Vec<f64>>,
        /// Keep only solutions free of collision with the obstacles, the object at --rho, and itself.
        #[arg(long)]
        collision_free: bool,
        /// Object configuration (default: the task start).
        #[arg(long, num_args = 1.., allow_negative_numbers = true, value_delimiter = ',')]
        rho: Option<Vec<f64>>,
    },
    /// Generate the scene's grasp set (cached beside the scene) and report its counts.
    Grasps {
        scene: PathBuf,
        /// Output file (default: <scene>.grasps.json beside the scene). An up-to-date file is reused.
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// RNG seed; the same seed gives the same file on any number of threads.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Size of the spanning subset (default: the scene's [grasps] size).
        #[arg(long)]
        size: Option<usize>,
        /// Size of the contact subset (default: the scene's [grasps] contact_size).
        #[arg(long)]
        contact_size: Option<usize>,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Also draw the set around the handle (.png or .svg).
        #[arg(long)]
        image: Option<PathBuf>,
        /// Regenerate and overwrite an existing file that differs.
        #[arg(long)]
        force: bool,
    },
    /// Plan the task: load or generate the grasp set, plan, validate the plan, summarize.
    /// Exit 0 with a valid plan, 1 when none was found (the reason is printed).
    Plan(plan::PlanArgs),
    /// Run the planners over many base placements: records (streamed, resumable), Tables I
    /// and II, feasibility maps and time distributions, in an output folder.
    Experiment(experiment::ExperimentArgs),
    /// Where should the robot stand? Feasible base placements, the most robust first.
    Place(experiment::PlaceArgs),
    /// Draw the scene's collision geometry in orthographic views (SVG or PNG).
    Render {
        scene: PathBuf,
        /// Joint values; default: home.
        #[arg(long, num_args = 1.., allow_negative_numbers = true, value_delimiter = ',')]
        q: Option<Vec<f64>>,
        /// Object configuration; default: the task start.
        #[arg(long, num_args = 1.., allow_negative_numbers = true, value_delimiter = ',')]
        rho: Option<Vec<f64>>,
        /// Output image (.svg or .png).
        #[arg(short, long, default_value = "scene.png")]
        output: PathBuf,
        /// front, side, top or all.
        #[arg(long, default_value = "all")]
        view: String,
        /// Also draw the hand alone at the seed grasp (translucent blue).
        #[arg(long)]
        seed: bool,
        /// Draw only the hand and the object (hide the arm and obstacles).
        #[arg(long)]
        hand_only: bool,
        /// Overwrite an existing output file.
        #[arg(long)]
        force: bool,
    },
}

fn load(scene: &PathBuf, g: &Global) -> Result<Scene> {
    Ok(Scene::load(
        scene,
        &SceneOptions {
            package_paths: g.package_paths.clone(),
        },
    )?)
}

fn main() -> ExitCode {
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
                let msg = format!("{e:#}");
                println!(
                    "{}",
                    serde_json::json!({ "error": { "kind": kind, "message": msg } })
                );
            }
            eprintln!("error: {e}");
            for cause in e.chain().skip(1) {
                eprintln!("  caused by: {cause}");
            }
            ExitCode::from(2)
        }
    }
}

fn run(cli: &Cli) -> Result<ExitCode> {
    let g = &cli.global;
    let mut out = std::io::stdout().lock();
    match &cli.command {
        Command::Check { scene } => {
            let s = load(scene, g)?;
            let r = s.check();
            if g.format == Format::Json {
                writeln!(out, "{}", serde_json::to_string_pretty(&r)?)?;
            } else {
                print_check(&mut out, &r)?;
            }
            Ok(
                if r.home.in_collision
                    || r.task.collision.is_some()
                    || r.seed_grasp.clearance < 0.0
                    || r.seed_grasp.reach_q.is_none()
                {
                    ExitCode::from(1)
                } else {
                    ExitCode::SUCCESS
                },
            )
        }
        Command::Fk { scene, q } => {
            let s = load(scene, g)?;
            let q = q.clone().unwrap_or_else(|| s.home.clone());
            s.robot.tree.check_q(&q, "--q")?;
            let mut data = s.robot.data();
            let tip = s.robot.forward_kinematics(&q, &s.base_pose, &mut data);
            let names = s.robot.tree.link_names();
            if g.format == Format::Json {
                let links: Vec<_> = names
                    .iter()
                    .zip(&data.poses)
                    .map(|(n, p)| serde_json::json!({ "link": n, "matrix": pose_to_matrix(p) }))
                    .collect();
                let v = serde_json::json!({ "joint_names": s.robot.tree.joint_names(), "q": q, "tip": pose_to_matrix(&tip), "links": links });
                writeln!(out, "{}", serde_json::to_string_pretty(&v)?)?;
            } else {
                writeln!(
                    out,
                    "{:<28} {:>10} {:>10} {:>10}   quaternion (w, x, y, z)",
                    "link", "x", "y", "z"
                )?;
                for (n, p) in names.iter().zip(&data.poses) {
                    let t = p.translation.vector;
                    let qw = quat_wxyz(p);
                    writeln!(
                        out,
                        "{n:<28} {:>10.5} {:>10.5} {:>10.5}   ({:.5}, {:.5}, {:.5}, {:.5})",
                        t.x, t.y, t.z, qw[0], qw[1], qw[2], qw[3]
                    )?;
                }
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Ik {
            scene,
            pose,
            matrix,
            seed_grasp,
            base_frame,
            all,
            near,
            collision_free,
            rho,
        } => {
            let s = load(scene, g)?;
            let ik = s.ik()?.clone();
            let rho = rho.clone().unwrap_or_else(|| s.start.clone());
            s.object.check_rho(&rho, "--rho")?;
            let target = if let Some(p) = pose {
                cage_core::math::pose_from_xyz_quat_wxyz(
                    [p[0], p[1], p[2]],
                    [p[3], p[4], p[5], p[6]],
                )?
            } else if let Some(m) = matrix {
                let mut a = [[0.0; 4]; 4];
                for (i, v) in m.iter().enumerate() {
                    a[i / 4][i % 4] = *v;
                }
                cage_core::math::pose_from_matrix(&a)?
            } else if *seed_grasp {
                s.grasp_in_world(&s.seed_grasp, &rho, &mut s.object.data())
            } else {
                bail!(
                    "give the target: --pose X Y Z QW QX QY QZ, --matrix (16 numbers), or --seed-grasp"
                );
            };
            let in_base = if *base_frame && !*seed_grasp {
                target
            } else {
                s.base_pose.inverse() * target
            };
            cage_core::ik::check_inputs(&s.robot, &in_base, None)?;
            let near = near.clone().unwrap_or_else(|| s.home.clone());
            s.robot.tree.check_q(&near, "--near")?;
            let mut ws = IkWorkspace::new(&s.robot);
            let mut cd = s.world.data();
            let mut free_filter =
                cage_core::ik::collision_free(&s.world, &s.base_pose, &rho, &mut cd);
            let mut all_pass = |_: &[f64]| true;
            let accept: &mut cage_core::ik::Accept<'_> = if *collision_free {
                &mut free_filter
            } else {
                &mut all_pass
            };
            let (report, sols) = if *all {
                let mut sols = Solutions::new(s.robot.dof());
                let r = ik.solve_all(&in_base, &mut ws, accept, &mut sols);
                (r, sols.iter().map(|q| q.to_vec()).collect::<Vec<_>>())
            } else {
                let mut q = vec![0.0; s.robot.dof()];
                let r = ik.solve_near(&in_base, &near, &mut ws, accept, &mut q);
                (r, if r.solved { vec![q] } else { vec![] })
            };
            if g.format == Format::Json {
                let v = serde_json::json!({
                    "solver": ik.kind(), "joint_names": s.robot.tree.joint_names(), "report": report, "solutions": sols,
                });
                writeln!(out, "{}", serde_json::to_string_pretty(&v)?)?;
            } else if report.solved {
                writeln!(
                    out,
                    "{} solution(s) ({} solver), joints {}:",
                    sols.len(),
                    ik.kind(),
                    s.robot.tree.joint_names().join(", ")
                )?;
                for q in &sols {
                    writeln!(
                        out,
                        "  [{}]",
                        q.iter()
                            .map(|v| format!("{v:.6}"))
                            .collect::<Vec<_>>()
                            .join(", ")
                    )?;
                }
            } else {
                writeln!(
                    out,
                    "no solution{} (best residual {:.3e} m, {:.3e} rad)",
                    if *collision_free {
                        " free of collision"
                    } else {
                        ""
                    },
                    report.position_error,
                    report.orientation_error
                )?;
            }
            Ok(if report.solved {
                ExitCode::SUCCESS
            } else {
                ExitCode::from(1)
            })
        }
        Command::Grasps {
            scene,
            output,
            seed,
            size,
            contact_size,
            threads,
            image,
            force,
        } => {
            let s = load(scene, g)?;
            let mut opts = s.grasps.clone();
            if let Some(n) = size {
                opts.size = *n;
            }
            if let Some(n) = contact_size {
                opts.contact_size = *n;
            }
            let Some(path) = output.clone().or_else(|| s.grasp_cache_path()) else {
                bail!("the scene has no file to cache its grasp set beside; give -o");
            };
            let state = GraspSet::cache_state(&s, &opts, *seed, &path);
            if let CacheState::Stale(reason) = &state
                && !force
            {
                bail!(
                    "{} exists and does not fit ({reason}); pass --force to regenerate it, or -o to write elsewhere",
                    path.display()
                );
            }
            let t0 = std::time::Instant::now();
            let (set, reuse) = match state {
                CacheState::Fits(set) if !force => {
                    if !g.quiet {
                        eprintln!(
                            "{} is up to date (same geometry, options and seed)",
                            path.display()
                        );
                    }
                    (*set, true)
                }
                _ => {
                    let bar = Bar::new(g.quiet);
                    let pool = rayon::ThreadPoolBuilder::new()
                        .num_threads(threads.unwrap_or(0))
                        .build()?;
                    let (set, _) = pool.install(|| {
                        GraspSet::cached(&s, &s.seed_grasp, &opts, *seed, &path, true, &bar)
                    })?;
                    bar.done();
                    (set, false)
                }
            };
            let secs = t0.elapsed().as_secs_f64();
            let st = &set.stats;
            if g.format == Format::Json {
                let v = serde_json::json!({ "file": path, "stats": st, "seconds": secs, "reused": reuse, "seed": seed });
                writeln!(out, "{}", serde_json::to_string_pretty(&v)?)?;
            } else {
                writeln!(
                    out,
                    "{}: explored {}, caging {}, robust {} of {} tested, kept {}, contact {} ({} contact candidates){}",
                    path.display(),
                    st.explored,
                    st.caging,
                    st.robust,
                    st.robust_tested,
                    st.kept,
                    st.contact,
                    st.contact_candidates,
                    if reuse {
                        String::new()
                    } else {
                        format!(", in {secs:.2} s")
                    }
                )?;
            }
            if let Some(img) = image {
                if img.exists() && !force {
                    bail!("{} exists; pass --force to overwrite it", img.display());
                }
                let views = [View::Side, View::Top];
                let mid: Vec<f64> = s
                    .start
                    .iter()
                    .zip(&s.goal)
                    .map(|(a, b)| (a + b) / 2.0)
                    .collect();
                write_image(&grasp_picture(&s, &s.seed_grasp, &set, &mid, &views)?, img)?;
                if !g.quiet {
                    eprintln!("wrote {}", img.display());
                }
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Experiment(a) => {
            let s = load(a.scene(), g)?;
            experiment::run_experiment(a, &s, g, &mut out)
        }
        Command::Place(a) => {
            let s = load(a.scene(), g)?;
            experiment::run_place(a, &s, g, &mut out)
        }
        Command::Plan(a) => {
            let s = load(a.scene(), g)?;
            plan::run(a, &s, g, &mut out)
        }
        Command::Render {
            scene,
            q,
            rho,
            output,
            view,
            seed,
            hand_only,
            force,
        } => {
            let s = load(scene, g)?;
            let views = View::parse_list(view)?;
            let q = q.clone().unwrap_or_else(|| s.home.clone());
            let rho = rho.clone().unwrap_or_else(|| s.start.clone());
            if output.exists() && !force {
                bail!("{} exists; pass --force to overwrite it", output.display());
            }
            let svg = scene_picture(
                &s,
                &q,
                &rho,
                &PictureOptions {
                    views,
                    ghost: seed.then_some(s.seed_grasp),
                    hand_only: *hand_only,
                },
            )?;
            write_image(&svg, output).with_context(|| format!("writing {}", output.display()))?;
            if !g.quiet {
                eprintln!("wrote {}", output.display());
            }
            Ok(ExitCode::SUCCESS)
        }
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

fn print_check(out: &mut impl Write, r: &CheckReport) -> std::io::Result<()> {
    writeln!(out, "scene {} ({})", r.scene, r.file)?;
    let rb = &r.robot;
    writeln!(
        out,
        "robot {} from {}: {} DOF, chain {} -> {}, {} links, {} collision shapes",
        rb.name, rb.urdf, rb.dof, rb.base_link, rb.tip_link, rb.links, rb.collision_shapes
    )?;
    for j in &rb.joints {
        writeln!(
            out,
            "  {:<24} {:<10} [{:>8.4}, {:>8.4}]",
            j.name, j.kind, j.lower, j.upper
        )?;
    }
    writeln!(out, "  hand links: {}", rb.hand_links.join(", "))?;
    if !rb.frozen_joints.is_empty() {
        let f: Vec<String> = rb
            .frozen_joints
            .iter()
            .map(|(n, v)| format!("{n}={v:.4}"))
            .collect();
        writeln!(out, "  frozen joints: {}", f.join(", "))?;
    }
    let ob = &r.object;
    writeln!(
        out,
        "object {} from {}: {} links, {} collision shapes, handle {}",
        ob.name, ob.urdf, ob.links, ob.collision_shapes, ob.handle_link
    )?;
    for j in &ob.joints {
        writeln!(
            out,
            "  {:<24} {:<10} range [{:.4}, {:.4}]",
            j.name, j.kind, j.lower, j.upper
        )?;
    }
    writeln!(
        out,
        "obstacles: {} ({} shapes)",
        r.obstacles, r.obstacle_shapes
    )?;
    writeln!(
        out,
        "task: rho {:?} -> {:?}, step {}",
        r.task.start, r.task.goal, r.task.step
    )?;
    match &r.task.collision {
        Some(c) => writeln!(out, "task: INVALID: {c}")?,
        None => writeln!(
            out,
            "task: the object moves freely ({} object–obstacle pairs checked along the path)",
            r.task.object_environment_pairs_checked
        )?,
    }
    let c = &r.collision;
    writeln!(
        out,
        "collision: margin {} m; pairs checked: {} self, {} environment, {} object; {} allowed self pairs",
        c.margin,
        c.self_pairs_checked,
        c.environment_pairs_checked,
        c.object_pairs_checked,
        c.allowed.len()
    )?;
    for a in &c.allowed {
        writeln!(out, "  allowed {:<22} {:<22} ({:?})", a.a, a.b, a.reason)?;
    }
    if r.home.in_collision {
        writeln!(out, "home {:?}: IN COLLISION", r.home.q)?;
        for k in &r.home.contacts {
            writeln!(
                out,
                "  {} ({:?}) x {} ({:?}): distance {:.4} m",
                k.a, k.a_group, k.b, k.b_group, k.distance
            )?;
        }
    } else {
        writeln!(out, "home {:?}: collision-free", r.home.q)?;
    }
    let s = &r.seed_grasp;
    match &s.reach_q {
        Some(q) => writeln!(
            out,
            "seed grasp reachable collision-free at the start ({} IK): q = [{}]",
            s.ik_solver,
            q.iter()
                .map(|v| format!("{v:.4}"))
                .collect::<Vec<_>>()
                .join(", ")
        )?,
        None => writeln!(
            out,
            "seed grasp: NOT REACHABLE collision-free at the start ({} IK)",
            s.ik_solver
        )?,
    }
    writeln!(
        out,
        "seed grasp: hand-object clearance {:.4} m ({} to {}){}; {:.3} m from the first joint (chain length {:.3} m)",
        s.clearance,
        s.closest_hand_link,
        s.closest_object_link,
        if s.hits_environment {
            ", HITS THE ENVIRONMENT"
        } else {
            ""
        },
        s.distance_from_first_joint,
        s.chain_length
    )?;
    Ok(())
}
