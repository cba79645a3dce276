//! cage check: load a scene and report on its robot, object, task, collision setup and seed grasp.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::Args;

use crate::{Format, Global, load};
use cage_core::scene::CheckReport;

/// Load a scene and report on its robot, object, collision setup and seed grasp.
#[derive(Args)]
pub struct CheckArgs {
    /// Scene file (TOML).
    scene: PathBuf,
}

pub fn run(a: &CheckArgs, g: &Global, out: &mut impl Write) -> Result<ExitCode> {
    let CheckArgs { scene } = a;
    let s = load(scene, g)?;
    let r = s.check();
    if g.format == Format::Json {
        writeln!(out, "{}", serde_json::to_string_pretty(&r)?)?;
    } else {
        print_check(out, &r)?;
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
    if !rb.hand_joints.is_empty() {
        let h: Vec<String> = rb
            .hand_joints
            .iter()
            .map(|j| {
                format!(
                    "{} {:.4} -> {:.4} ({})",
                    j.name,
                    j.preshape,
                    j.open,
                    j.open_from.name()
                )
            })
            .collect();
        writeln!(out, "  hand joints, preshape -> open: {}", h.join(", "))?;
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
    if r.task.via.is_empty() {
        writeln!(
            out,
            "task: rho {:?} -> {:?}, step {}",
            r.task.start, r.task.goal, r.task.step
        )?;
    } else {
        let via: Vec<String> = r.task.via.iter().map(|v| format!("{v:?}")).collect();
        writeln!(
            out,
            "task: rho {:?} -> {} -> {:?} (waypoints), step {}",
            r.task.start,
            via.join(" -> "),
            r.task.goal,
            r.task.step
        )?;
    }
    match &r.task.collision {
        Some(c) => writeln!(out, "task: INVALID: {c}")?,
        None => writeln!(
            out,
            "task: the object moves freely ({} object–obstacle pairs checked along the path)",
            r.task.object_environment_pairs_checked
        )?,
    }
    if !r.task.stages.is_empty() {
        writeln!(out, "stages (cage task): {}", r.task.stages.join(", "))?;
    }
    if !r.task.items.is_empty() {
        writeln!(out, "items: {}", r.task.items.join(", "))?;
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
    if s.proposed {
        writeln!(
            out,
            "seed grasp: none in the file; proposed from the geometry (`cage seed`)"
        )?;
    }
    let clearance = if s.clearance.is_finite() {
        format!(
            "hand-object clearance {:.4} m ({} to {})",
            s.clearance, s.closest_hand_link, s.closest_object_link
        )
    } else {
        "the hand or the handle has no collision geometry (nothing can cage)".to_string()
    };
    writeln!(
        out,
        "seed grasp: {clearance}{}; {:.3} m from the first joint (chain length {:.3} m)",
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
