//! A timed trajectory in the ROS 2 message layout: the arm's samples as the goal of a
//! `control_msgs/action/FollowJointTrajectory` (a `trajectory_msgs/JointTrajectory`), and
//! the hand's as a second such goal for the hand's controller, both from the same start.
//!
//! Entry points: [`Ros2Goal::arm`], [`Ros2Goal::hand`] (from a [`Trajectory`]),
//! [`Ros2Goal::to_yaml`] (flow-style YAML, what `ros2 action send_goal ACTION
//! control_msgs/action/FollowJointTrajectory "$(cat FILE)"` takes), [`Ros2Goal::check`]
//! (the layout against the message definition), [`save_ros2`].

use serde::{Deserialize, Serialize};

use super::trajectory::Trajectory;
use crate::error::{Error, Result};
use crate::math::Real;

/// `builtin_interfaces/Duration`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Duration {
    pub sec: i32,
    pub nanosec: u32,
}

impl Duration {
    /// A time in seconds, rounded to the nanosecond.
    pub fn from_seconds(t: Real) -> Duration {
        let ns = (t * 1e9).round() as i64;
        Duration {
            sec: (ns.div_euclid(1_000_000_000)) as i32,
            nanosec: ns.rem_euclid(1_000_000_000) as u32,
        }
    }

    /// The time in nanoseconds.
    pub fn nanos(&self) -> i64 {
        self.sec as i64 * 1_000_000_000 + self.nanosec as i64
    }
}

/// `trajectory_msgs/JointTrajectoryPoint`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Point {
    pub positions: Vec<Real>,
    pub velocities: Vec<Real>,
    pub accelerations: Vec<Real>,
    pub effort: Vec<Real>,
    pub time_from_start: Duration,
}

/// `std_msgs/Header` (stamp zero: start now; no frame).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Header {
    pub stamp: Duration,
    pub frame_id: String,
}

/// `trajectory_msgs/JointTrajectory`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointTrajectory {
    pub header: Header,
    pub joint_names: Vec<String>,
    pub points: Vec<Point>,
}

/// The goal of a `control_msgs/action/FollowJointTrajectory` (its `trajectory` field; the
/// tolerances are left to the controller's defaults).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Ros2Goal {
    pub trajectory: JointTrajectory,
}

impl Ros2Goal {
    fn of(joint_names: Vec<String>, points: Vec<Point>) -> Ros2Goal {
        Ros2Goal {
            trajectory: JointTrajectory {
                header: Header {
                    stamp: Duration { sec: 0, nanosec: 0 },
                    frame_id: String::new(),
                },
                joint_names,
                points,
            },
        }
    }

    /// The arm: one point per sample, with its positions, velocities and accelerations,
    /// at its time from the start.
    pub fn arm(traj: &Trajectory) -> Ros2Goal {
        let points = traj
            .samples
            .iter()
            .map(|s| Point {
                positions: s.q.clone(),
                velocities: s.qd.clone(),
                accelerations: s.qdd.clone(),
                effort: Vec::new(),
                time_from_start: Duration::from_seconds(s.t),
            })
            .collect();
        Ros2Goal::of(traj.joint_names.clone(), points)
    }

    /// The hand, for a controller of its own: a point at the start and at each sample
    /// where the hand moves (or has just stopped), positions only (its velocities follow
    /// from them). `None` for a hand without joints.
    pub fn hand(traj: &Trajectory) -> Option<Ros2Goal> {
        if traj.hand_joint_names.is_empty() || traj.hand_q.is_empty() {
            return None;
        }
        let n = traj.samples.len();
        let points = (0..n)
            .filter(|&i| {
                i == 0
                    || i + 1 == n
                    || traj.hand_q[i] != traj.hand_q[i - 1]
                    || traj.hand_q.get(i + 1).is_some_and(|h| *h != traj.hand_q[i])
            })
            .map(|i| Point {
                positions: traj.hand_q[i].clone(),
                velocities: Vec::new(),
                accelerations: Vec::new(),
                effort: Vec::new(),
                time_from_start: Duration::from_seconds(traj.samples[i].t),
            })
            .collect();
        Some(Ros2Goal::of(traj.hand_joint_names.clone(), points))
    }

    /// Flow-style YAML (JSON, which YAML parsers read), after a comment line naming the
    /// action type.
    pub fn to_yaml(&self) -> String {
        format!(
            "# control_msgs/action/FollowJointTrajectory goal, written by cage {}\n{}\n",
            env!("CARGO_PKG_VERSION"),
            serde_json::to_string_pretty(self).expect("serializable")
        )
    }

    /// Reads [`Ros2Goal::to_yaml`]'s text back (comment lines skipped).
    pub fn from_yaml(text: &str, file: &str) -> Result<Ros2Goal> {
        let body: String = text
            .lines()
            .filter(|l| !l.trim_start().starts_with('#'))
            .collect::<Vec<_>>()
            .join("\n");
        let g: Ros2Goal = serde_json::from_str(&body).map_err(|e| Error::PlanFile {
            file: file.into(),
            message: format!("not a FollowJointTrajectory goal written by cage: {e}"),
        })?;
        g.check().map_err(|message| Error::PlanFile {
            file: file.into(),
            message,
        })?;
        Ok(g)
    }

    /// The layout a `trajectory_msgs/JointTrajectory` controller accepts: joint names
    /// distinct and not empty; every point with one position per joint, velocities and
    /// accelerations either empty or one per joint, finite values; `time_from_start`
    /// strictly increasing with `nanosec` below 10⁹.
    pub fn check(&self) -> std::result::Result<(), String> {
        let t = &self.trajectory;
        let n = t.joint_names.len();
        if n == 0 {
            return Err("no joint names".into());
        }
        let mut names = t.joint_names.clone();
        names.sort();
        names.dedup();
        if names.len() != n {
            return Err("a joint is named twice".into());
        }
        let mut last: Option<i64> = None;
        for (i, p) in t.points.iter().enumerate() {
            if p.positions.len() != n {
                return Err(format!(
                    "point {i}: {} positions for {n} joints",
                    p.positions.len()
                ));
            }
            for (what, v) in [
                ("velocities", &p.velocities),
                ("accelerations", &p.accelerations),
            ] {
                if !v.is_empty() && v.len() != n {
                    return Err(format!("point {i}: {} {what} for {n} joints", v.len()));
                }
            }
            if p.positions
                .iter()
                .chain(&p.velocities)
                .chain(&p.accelerations)
                .any(|v| !v.is_finite())
            {
                return Err(format!("point {i}: a value is not finite"));
            }
            if p.time_from_start.nanosec >= 1_000_000_000 || p.time_from_start.sec < 0 {
                return Err(format!("point {i}: time_from_start out of range"));
            }
            let now = p.time_from_start.nanos();
            if last.is_some_and(|l| now <= l) {
                return Err(format!(
                    "point {i}: time_from_start {} ns does not increase",
                    now
                ));
            }
            last = Some(now);
        }
        Ok(())
    }
}

/// Writes the arm's goal to `path` and, for a hand with joints, the hand's goal beside it
/// (`NAME.hand.yaml` for `NAME.yaml`), each atomically; returns the paths written.
pub fn save_ros2(traj: &Trajectory, path: &std::path::Path) -> Result<Vec<std::path::PathBuf>> {
    let arm = Ros2Goal::arm(traj);
    arm.check().map_err(|message| Error::Invalid {
        what: "ROS 2 trajectory".into(),
        message,
    })?;
    crate::io::write_atomic(path, arm.to_yaml().as_bytes())?;
    let mut out = vec![path.to_path_buf()];
    if let Some(hand) = Ros2Goal::hand(traj) {
        let stem = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let hand_path = path.with_file_name(format!("{stem}.hand.yaml"));
        crate::io::write_atomic(&hand_path, hand.to_yaml().as_bytes())?;
        out.push(hand_path);
    }
    Ok(out)
}
