//! A controller loop driven by a cage trajectory file: read the trajectory (`cage task ... -o
//! traj.json`), then at the controller's own rate (1 kHz here) command each joint's position
//! and velocity, interpolated between the file's samples, and check the commands stay
//! within the file's limits.
//!
//! ```text
//! cargo run --release --example controller -- traj.json
//! cargo run --release --example controller          # plans wam-cabinet-cup first
//! ```

use std::path::PathBuf;

use cage::planning::{
    End, PlanRequest, TaskRequest, TaskSettings, Termination, Trajectory, plan_task, time_task,
};
use cage::scene::{Scene, SceneOptions};

/// The commands at time `t`: positions and velocities interpolated linearly between the two
/// samples around `t` (the file's period is 4 ms; a 1 kHz loop falls between them).
fn command(traj: &Trajectory, t: f64, q: &mut [f64], qd: &mut [f64]) -> usize {
    let s = &traj.samples;
    let i = s.partition_point(|x| x.t <= t).clamp(1, s.len() - 1);
    let (a, b) = (&s[i - 1], &s[i]);
    let w = if b.t > a.t {
        ((t - a.t) / (b.t - a.t)).clamp(0.0, 1.0)
    } else {
        1.0
    };
    for j in 0..q.len() {
        q[j] = a.q[j] + w * (b.q[j] - a.q[j]);
        qd[j] = a.qd[j] + w * (b.qd[j] - a.qd[j]);
    }
    a.stage
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // A trajectory written here (no file given) is removed once read.
    let (path, written) = match std::env::args().nth(1) {
        Some(p) => (PathBuf::from(p), false),
        None => {
            // No file given: plan the bundled Fig. 8 task and write its trajectory.
            let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
            let scene = Scene::load(
                root.join("assets/scenes/wam-cabinet-cup.toml"),
                &SceneOptions::default(),
            )?;
            let (grasps, _) = scene.grasp_set(0, false, &cage::grasp::NoProgress)?;
            let req = TaskRequest {
                plan: PlanRequest::new(scene.planner.planner, &scene.planner),
                q_start: Some(scene.home.clone()),
                stages: scene.stages.clone(),
                end: End::Stay,
                settings: TaskSettings::default(),
            };
            let task = plan_task(&scene, &grasps, &req, &Termination::new(None, None))?;
            if !task.status.is_solved() {
                return Err(format!("no plan: {}", task.status.reason()).into());
            }
            let traj = time_task(&scene, &task, &scene.limits)?;
            let p =
                std::env::temp_dir().join(format!("cage-controller-{}.json", std::process::id()));
            traj.save(&p)?;
            (p, true)
        }
    };
    let text = std::fs::read_to_string(&path)?;
    if written {
        std::fs::remove_file(&path)?;
    }
    let traj = Trajectory::from_json(&text, &path.display().to_string())?;
    let dof = traj.joint_names.len();
    let (mut q, mut qd) = (vec![0.0; dof], vec![0.0; dof]);
    let rate = 1000.0;
    let ticks = (traj.duration() * rate).ceil() as usize;
    let mut stage = usize::MAX;
    let mut worst: f64 = 0.0;
    for tick in 0..=ticks {
        let t = tick as f64 / rate;
        let s = command(&traj, t, &mut q, &mut qd);
        if s != stage {
            stage = s;
            println!(
                "t = {t:7.3} s  stage {}: {}",
                s,
                traj.stages.get(s).map_or("", |n| n.as_str())
            );
        }
        // Here a real controller sends (q, qd) to the drives and waits for the next tick.
        for (v, lim) in qd.iter().zip(&traj.velocity) {
            worst = worst.max(v.abs() / lim);
        }
    }
    println!(
        "{} ticks at {rate} Hz over {:.2} s; {} joints; peak velocity {:.0}% of its limit",
        ticks + 1,
        traj.duration(),
        dof,
        worst * 100.0
    );
    if worst > 1.0 + 1e-6 {
        return Err("a command exceeds its velocity limit".into());
    }
    Ok(())
}
