//! cage render: the scene's collision geometry in orthographic views.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::Args;

use crate::{Global, load};
use cage_core::render::{PictureOptions, View, scene_picture, write_image};

/// Draw the scene's collision geometry in orthographic views (SVG or PNG).
#[derive(Args)]
pub struct RenderArgs {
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
}

pub fn run(a: &RenderArgs, g: &Global, _out: &mut impl Write) -> Result<ExitCode> {
    let RenderArgs {
        scene,
        q,
        rho,
        output,
        view,
        seed,
        hand_only,
        force,
    } = a;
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
