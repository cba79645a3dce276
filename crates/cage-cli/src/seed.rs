//! `cage seed`: seed grasps proposed from the hand and handle geometry, ranked; `--write`
//! puts the best into the scene file's `[seed_grasp]`, keeping the file's comments.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::Args;

use crate::{Format, Global, load};
use cage_core::math::quat_wxyz;
use cage_core::seed::{SeedCandidate, SeedOptions};

/// Propose seed grasps around the scene's handle: backed off to collision-free, caging at
/// the task's start, middle, waypoints and goal, robust, reachable at the start; best
/// first. With `[robot] preshape_range`, also at a few preshapes across it.
#[derive(Args)]
pub struct SeedArgs {
    /// Scene file (TOML).
    scene: PathBuf,
    /// How many proposals to list.
    #[arg(long, default_value_t = 5)]
    top: usize,
    /// Seed of the robustness draws.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Write the best proposal into the scene file's [seed_grasp], and its preshape into
    /// [robot] preshape when the scene has a preshape_range (the rest of the file,
    /// comments included, is kept; the grasp set cached beside it is then regenerated).
    #[arg(long)]
    write: bool,
    /// Preshapes tried across [robot] preshape_range, besides the scene's own.
    #[arg(long, default_value_t = 4)]
    preshapes: usize,
}

fn toml_of(c: &SeedCandidate) -> String {
    let t = c.grasp.translation.vector;
    let q = quat_wxyz(&c.grasp);
    let mut s = format!(
        "[seed_grasp]\nxyz = [{}, {}, {}]\nquat_wxyz = [{}, {}, {}, {}]\n",
        t.x, t.y, t.z, q[0], q[1], q[2], q[3]
    );
    if !c.preshape.is_empty() {
        let v: Vec<String> = c
            .preshape
            .iter()
            .map(|(k, v)| format!("{k} = {v}"))
            .collect();
        s += &format!("\n# and in [robot]:\npreshape = {{ {} }}\n", v.join(", "));
    }
    s
}

/// Replaces `[seed_grasp]` in the scene file's text by `g` (xyz and quat_wxyz), keeping
/// every other line, and any comment above the table.
fn write_seed(path: &Path, c: &SeedCandidate) -> Result<()> {
    let g = &c.grasp;
    let text = std::fs::read_to_string(path).with_context(|| format!("{}", path.display()))?;
    let mut doc: toml_edit::DocumentMut = text
        .parse()
        .with_context(|| format!("{}: not TOML", path.display()))?;
    let t = g.translation.vector;
    let q = quat_wxyz(g);
    let table = doc
        .entry("seed_grasp")
        .or_insert_with(|| toml_edit::Item::Table(toml_edit::Table::new()));
    let Some(table) = table.as_table_mut() else {
        anyhow::bail!("{}: `seed_grasp` is not a table", path.display());
    };
    table.clear();
    table.insert(
        "xyz",
        toml_edit::value(toml_edit::Array::from_iter([t.x, t.y, t.z])),
    );
    table.insert(
        "quat_wxyz",
        toml_edit::value(toml_edit::Array::from_iter(q)),
    );
    if !c.preshape.is_empty() {
        let Some(robot) = doc.get_mut("robot").and_then(|r| r.as_table_like_mut()) else {
            anyhow::bail!("{}: no [robot] table", path.display());
        };
        let pre = robot
            .entry("preshape")
            .or_insert(toml_edit::value(toml_edit::InlineTable::new()));
        let Some(pre) = pre.as_table_like_mut() else {
            anyhow::bail!("{}: [robot] preshape is not a table", path.display());
        };
        for (k, v) in &c.preshape {
            pre.insert(k, toml_edit::value(*v));
        }
    }
    cage_core::io::write_atomic(path, doc.to_string().as_bytes())?;
    Ok(())
}

pub fn run(a: &SeedArgs, g: &Global, out: &mut impl Write) -> Result<ExitCode> {
    let s = load(&a.scene, g)?;
    let opts = SeedOptions {
        top: a.top,
        seed: a.seed,
        preshapes: a.preshapes,
        ..SeedOptions::default()
    };
    let t0 = std::time::Instant::now();
    let p = s.propose_seeds(&opts)?;
    let secs = t0.elapsed().as_secs_f64();
    if g.format == Format::Json {
        let v = serde_json::json!({ "scene": s.name, "seconds": secs, "proposal": p });
        writeln!(out, "{}", serde_json::to_string_pretty(&v)?)?;
    } else {
        writeln!(
            out,
            "{}: {} hand poses tried, {} backed off from the handle, {} cage at the start, {} along the task and robust, {} the hand gets into, {} reachable ({secs:.2} s)",
            s.name, p.tried, p.backed_off, p.caged, p.robust, p.enterable, p.reachable
        )?;
        for (i, c) in p.candidates.iter().enumerate() {
            let pre: Vec<String> = c
                .preshape
                .iter()
                .map(|(k, v)| format!("  {k} {v:.4}"))
                .collect();
            writeln!(
                out,
                "{:>2}. task coverage {:>5.1}%  robust {}/{}  {}{}",
                i + 1,
                100.0 * c.coverage,
                c.robust,
                opts.robust_copies,
                crate::short_pose(&c.grasp),
                pre.concat()
            )?;
        }
    }
    let Some(best) = p.candidates.first() else {
        eprintln!(
            "no seed grasp found: none of the hand poses around the handle cages along the task, lets the hand open and back off, and is reachable from the nominal base ({} caged at the start, {} robust, {} the hand gets into)",
            p.caged, p.robust, p.enterable
        );
        return Ok(ExitCode::from(1));
    };
    if a.write {
        // Only a file the user named by its path is rewritten: a bundled scene's name
        // resolves to a file inside cage's own assets.
        if !a.scene.exists() {
            bail!(
                "`{}` names a bundled scene ({}); --write rewrites only a scene file given by its path: copy the scene beside its models, or pass that path to change the bundled one",
                a.scene.display(),
                s.path
                    .as_ref()
                    .map_or("?".into(), |p| p.display().to_string())
            );
        }
        let path = s.path.clone().unwrap_or_else(|| a.scene.clone());
        write_seed(&path, best)?;
        if !g.quiet {
            let pre = if best.preshape.is_empty() {
                String::new()
            } else {
                " and its preshape into [robot] preshape".into()
            };
            eprintln!(
                "wrote the best proposal into {}'s [seed_grasp]{pre}; its grasp cache no longer fits (the next `cage grasps` or `cage plan` grows a new one)",
                path.display()
            );
        }
    } else if g.format != Format::Json {
        writeln!(
            out,
            "\nThe best, for the scene's [seed_grasp] (or run with --write):\n"
        )?;
        write!(out, "{}", toml_of(best))?;
    }
    Ok(ExitCode::SUCCESS)
}
