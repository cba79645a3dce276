//! cage fk: every link pose of the robot at a configuration.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::Args;

use crate::{Format, Global, load};
use cage_core::math::{pose_to_matrix, quat_wxyz};

/// Print every link pose of the robot at a configuration.
#[derive(Args)]
pub struct FkArgs {
    scene: PathBuf,
    /// Joint values (radians / metres), one per planned joint; default: home.
    #[arg(long, num_args = 1.., allow_negative_numbers = true, value_delimiter = ',')]
    q: Option<Vec<f64>>,
}

pub fn run(a: &FkArgs, g: &Global, out: &mut impl Write) -> Result<ExitCode> {
    let FkArgs { scene, q } = a;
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
