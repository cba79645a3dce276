//! cage grasps: generate (or reuse) the scene's grasp set under the core's cache policy, and draw it.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Result, bail};
use clap::Args;

use crate::{Bar, Format, Global, load};
use cage_core::grasp::{CacheState, GraspSet};
use cage_core::render::{View, grasp_picture, write_image};

/// Generate the scene's grasp set (cached beside the scene) and report its counts.
#[derive(Args)]
pub struct GraspsArgs {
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
}

pub fn run(a: &GraspsArgs, g: &Global, out: &mut impl Write) -> Result<ExitCode> {
    let GraspsArgs {
        scene,
        output,
        seed,
        size,
        contact_size,
        threads,
        image,
        force,
    } = a;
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
    let state = GraspSet::cache_state(&s, &s.seed_grasp, &opts, *seed, &path);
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
                    "{} is up to date (same geometry, options, seed and seed grasp)",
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
            let (set, _) = pool
                .install(|| GraspSet::cached(&s, &s.seed_grasp, &opts, *seed, &path, true, &bar))?;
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
        let mid = s.path().at_fraction(0.5);
        write_image(&grasp_picture(&s, &s.seed_grasp, &set, &mid, &views)?, img)?;
        if !g.quiet {
            eprintln!("wrote {}", img.display());
        }
    }
    Ok(ExitCode::SUCCESS)
}
