//! Plan files: versioned JSON (everything needed to replay and re-validate a plan) and CSV
//! (one row per step, a header naming every column).

use serde::{Deserialize, Serialize};

use super::{Plan, PlanStats, PlanStatus, Step};
use crate::error::{Error, Result};
use crate::math::{Real, pose_from_xyz_quat_wxyz, quat_wxyz};

const FORMAT: &str = "cage-plan";
const VERSION: u32 = 1;

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct PlanFile {
    format: String,
    version: u32,
    cage_version: String,
    /// The scene it was planned for.
    #[serde(default)]
    scene: String,
    /// A hash of the robot, object, obstacles and task it was planned for
    /// ([`crate::problem::Problem::fingerprint`]).
    #[serde(default, skip_serializing_if = "String::is_empty")]
    fingerprint: String,
    planner: String,
    seed: u64,
    /// {"status": "solved"} or {"status": "no_solution", "reason": "..."} (also timeout,
    /// invalid_start).
    result: PlanStatus,
    stats: PlanStats,
    /// The base link's pose in the world: [x, y, z, qw, qx, qy, qz].
    base: [Real; 7],
    joint_names: Vec<String>,
    /// n × dof
    q: Vec<Vec<Real>>,
    /// n × k
    rho: Vec<Vec<Real>>,
    /// Index into the grasp set, per step.
    grasp: Vec<usize>,
}

impl Plan {
    /// The versioned JSON text.
    pub fn to_json(&self) -> String {
        let t = self.base.translation.vector;
        let q = quat_wxyz(&self.base);
        let f = PlanFile {
            format: FORMAT.into(),
            version: VERSION,
            cage_version: env!("CARGO_PKG_VERSION").into(),
            scene: self.scene.clone(),
            fingerprint: self.fingerprint.clone(),
            planner: self.planner.clone(),
            seed: self.seed,
            result: self.status.clone(),
            stats: self.stats.clone(),
            base: [t.x, t.y, t.z, q[0], q[1], q[2], q[3]],
            joint_names: self.joint_names.clone(),
            q: self.steps.iter().map(|s| s.q.clone()).collect(),
            rho: self.steps.iter().map(|s| s.rho.clone()).collect(),
            grasp: self.steps.iter().map(|s| s.grasp).collect(),
        };
        serde_json::to_string_pretty(&f).expect("serializable") + "\n"
    }

    /// Reads the JSON text of [`Plan::to_json`]; `file` names it in errors.
    pub fn from_json(text: &str, file: &str) -> Result<Plan> {
        let bad = |message: String| Error::PlanFile {
            file: file.into(),
            message,
        };
        let f: PlanFile =
            serde_json::from_str(text).map_err(|e| bad(format!("not a plan file: {e}")))?;
        if f.format != FORMAT || f.version != VERSION {
            return Err(bad(format!(
                "format `{}` version {} (this cage reads `{FORMAT}` version {VERSION})",
                f.format, f.version
            )));
        }
        if f.q.len() != f.rho.len() || f.q.len() != f.grasp.len() {
            return Err(bad(format!(
                "{} q rows, {} rho rows, {} grasp indices",
                f.q.len(),
                f.rho.len(),
                f.grasp.len()
            )));
        }
        let b = f.base;
        let base = pose_from_xyz_quat_wxyz([b[0], b[1], b[2]], [b[3], b[4], b[5], b[6]])
            .map_err(|e| bad(format!("base: {e}")))?;
        let steps =
            f.q.into_iter()
                .zip(f.rho)
                .zip(f.grasp)
                .map(|((q, rho), grasp)| Step { rho, q, grasp })
                .collect();
        Ok(Plan {
            scene: f.scene,
            fingerprint: f.fingerprint,
            status: f.result,
            steps,
            base,
            joint_names: f.joint_names,
            planner: f.planner,
            seed: f.seed,
            stats: f.stats,
        })
    }

    /// Writes the plan made for `problem` to `path`, atomically: CSV when the name ends in
    /// `.csv` (the object's joint names as columns), else JSON recording the problem's name
    /// and [`crate::problem::Problem::fingerprint`].
    pub fn save(&self, problem: &crate::problem::Problem, path: &std::path::Path) -> Result<()> {
        let stamped = Plan {
            scene: problem.name.clone(),
            fingerprint: problem.fingerprint(),
            ..self.clone()
        };
        let joints = problem.object.tree.joint_names();
        crate::io::write_json_or_csv(path, || stamped.to_json(), || stamped.to_csv(&joints))
    }

    /// Reads a plan file written by [`Plan::save`] (JSON).
    pub fn load(path: &std::path::Path) -> Result<Plan> {
        let text = crate::io::read_text(path, crate::io::MAX_DATA_FILE_BYTES)?;
        Plan::from_json(&text, &path.display().to_string())
    }

    /// CSV: `step, <object joints>, <arm joints>, grasp`, one row per step.
    pub fn to_csv(&self, object_joints: &[String]) -> String {
        let mut s = csv_header("step", object_joints, &self.joint_names);
        for (i, st) in self.steps.iter().enumerate() {
            s.push_str(&i.to_string());
            for v in st.rho.iter().chain(&st.q) {
                s.push(',');
                s.push_str(&v.to_string());
            }
            s.push_str(&format!(",{}\n", st.grasp));
        }
        s
    }
}

/// A CSV header: `first`, the object's joints, the arm's joints, `grasp`.
pub(crate) fn csv_header(first: &str, object_joints: &[String], joint_names: &[String]) -> String {
    let mut s = String::from(first);
    for n in object_joints.iter().chain(joint_names) {
        s.push(',');
        s.push_str(n);
    }
    s.push_str(",grasp\n");
    s
}

/// A motion file as a user hands it over: a plan or a timed trajectory
/// ([`MotionFile::load_for`]).
#[derive(Debug, Clone)]
pub enum MotionFile {
    Plan(Plan),
    Trajectory(super::Trajectory),
}

impl MotionFile {
    /// Reads a `cage-plan` or `cage-trajectory` JSON file (by its `format`) and refuses one
    /// made for another scene than `problem`, or for it before it changed
    /// ([`check_made_for`]), unless `force`; a task file is refused with what to pass
    /// instead. What a forced file holds is still checked by the validators.
    pub fn load_for(
        problem: &crate::problem::Problem,
        path: &std::path::Path,
        force: bool,
    ) -> Result<Self> {
        let text = crate::io::read_text(path, crate::io::MAX_DATA_FILE_BYTES)?;
        let file = path.display().to_string();
        let bad = |message: String| Error::PlanFile {
            file: file.clone(),
            message,
        };
        let v: serde_json::Value = serde_json::from_str(&text)
            .map_err(|e| bad(format!("not JSON (a plan or trajectory .json file): {e}")))?;
        let out = match v.get("format").and_then(|f| f.as_str()) {
            Some("cage-plan") => MotionFile::Plan(Plan::from_json(&text, &file)?),
            Some("cage-trajectory") => {
                MotionFile::Trajectory(super::Trajectory::from_json(&text, &file)?)
            }
            Some("cage-task") => {
                return Err(Error::Invalid {
                    what: file.clone(),
                    message: "a task file: pass its timed trajectory instead (`cage task -o traj.json`, `cage plan --trajectory traj.json`, or the dict cage.task returns)".into(),
                });
            }
            other => {
                return Err(bad(format!(
                    "format {other:?} is neither `cage-plan` nor `cage-trajectory`"
                )));
            }
        };
        if !force {
            let (scene, fingerprint) = out.made_for();
            check_made_for(scene, fingerprint, problem, &file)?;
        }
        Ok(out)
    }

    /// The scene the file says it was made for and its fingerprint (empty: not said).
    pub fn made_for(&self) -> (&str, &str) {
        match self {
            MotionFile::Plan(p) => (&p.scene, &p.fingerprint),
            MotionFile::Trajectory(t) => (&t.scene, &t.fingerprint),
        }
    }
}

/// Refuses a file made for another scene than `problem` ([`Error::WrongScene`], naming
/// both), or for it before its robot, object, obstacles or task changed (the file's
/// `fingerprint` is not [`crate::problem::Problem::fingerprint`]). A file that does not say
/// (empty `made_for` or `fingerprint`, from before cage recorded them) is let through to the
/// validators.
pub fn check_made_for(
    made_for: &str,
    fingerprint: &str,
    problem: &crate::problem::Problem,
    file: &str,
) -> Result<()> {
    let other = !made_for.is_empty() && made_for != problem.name;
    if other || (!fingerprint.is_empty() && fingerprint != problem.fingerprint()) {
        return Err(Error::WrongScene {
            file: file.into(),
            made_for: if made_for.is_empty() {
                problem.name.clone()
            } else {
                made_for.into()
            },
            scene: problem.name.clone(),
        });
    }
    Ok(())
}
