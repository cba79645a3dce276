//! cage ik: the arm configuration(s) that put the tip at a pose.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Result, bail};
use clap::Args;

use crate::{Format, Global, load};
use cage_core::ik::{IkSolver, IkWorkspace, Solutions};

/// Inverse kinematics: the arm configuration(s) that put the tip at a pose.
#[derive(Args)]
pub struct IkArgs {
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
}

pub fn run(a: &IkArgs, g: &Global, out: &mut impl Write) -> Result<ExitCode> {
    let IkArgs {
        scene,
        pose,
        matrix,
        seed_grasp,
        base_frame,
        all,
        near,
        collision_free,
        rho,
    } = a;
    let s = load(scene, g)?;
    let ik = s.ik()?.clone();
    let rho = rho.clone().unwrap_or_else(|| s.start.clone());
    s.object.check_rho(&rho, "--rho")?;
    let target = if let Some(p) = pose {
        cage_core::math::pose_from_xyz_quat_wxyz([p[0], p[1], p[2]], [p[3], p[4], p[5], p[6]])?
    } else if let Some(m) = matrix {
        let mut a = [[0.0; 4]; 4];
        for (i, v) in m.iter().enumerate() {
            a[i / 4][i % 4] = *v;
        }
        cage_core::math::pose_from_matrix(&a)?
    } else if *seed_grasp {
        s.grasp_in_world(&s.seed_grasp, &rho, &mut s.object.data())
    } else {
        bail!("give the target: --pose X Y Z QW QX QY QZ, --matrix (16 numbers), or --seed-grasp");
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
    let mut free_filter = cage_core::ik::collision_free(&s.world, &s.base_pose, &rho, &mut cd);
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
