//! The one error type of cage-core.
//!
//! Every variant names the file (or `<string>` for in-memory input), the element and the
//! offending value, so that a message alone tells the user what to fix. Failure to find a
//! plan is never an error: planners return a status.

use std::path::PathBuf;

/// Result alias used throughout cage-core.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Errors for bad input. Planning failures are statuses, not errors.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A file a key of a scene names is not there (or cannot be read): names the scene file,
    /// the key and the value as written, and the folder it was resolved against.
    #[error(
        "{file}: {entry}: {message} (a path in a scene file is relative to the file's folder, here `{folder}`)"
    )]
    MissingFile {
        file: String,
        /// The key and the value as written: ``[robot] urdf = `../robots/wam/wam.urdf` ``.
        entry: String,
        folder: String,
        message: String,
    },
    /// The URDF text is not valid URDF XML.
    #[error("{file}: malformed URDF: {message}")]
    Urdf { file: String, message: String },
    /// The scene file is not valid TOML or does not match the scene schema.
    #[error("{file}: malformed scene: {message}")]
    Scene { file: String, message: String },
    /// A mesh file could not be found, read or turned into a collision shape.
    #[error("{file}: link `{link}`: mesh `{mesh}`: {message}")]
    Mesh {
        file: String,
        link: String,
        mesh: String,
        message: String,
    },
    /// A `package://` URI whose package is not on the search path.
    #[error(
        "{file}: link `{link}`: cannot resolve `{uri}`: package `{package}` not found in the search path [{searched}] (set `package_paths` in the scene, pass --package-path, or set CAGE_PACKAGE_PATH)"
    )]
    Package {
        file: String,
        link: String,
        uri: String,
        package: String,
        searched: String,
    },
    /// A name (link, joint, ...) that does not exist where it was looked up.
    #[error("{file}: unknown {kind} `{name}`{}", known_hint(.known))]
    UnknownName {
        file: String,
        kind: &'static str,
        name: String,
        known: Vec<String>,
    },
    /// A well-formed model that cage cannot use as asked (a planar joint in the chain, a tip
    /// that is not below the base, a cycle, ...).
    #[error("{file}: {element} `{name}`: {message}")]
    Model {
        file: String,
        element: &'static str,
        name: String,
        message: String,
    },
    /// A number that must be finite is not.
    #[error("{file}: {element}: value {value} is not finite")]
    NonFinite {
        file: String,
        element: String,
        value: f64,
    },
    /// A value outside its allowed range.
    #[error("{file}: {element}: value {value} outside the allowed range [{lower}, {upper}]")]
    OutOfRange {
        file: String,
        element: String,
        value: f64,
        lower: f64,
        upper: f64,
    },
    /// An array of the wrong length or shape.
    #[error("{what}: expected {expected} values, got {got}")]
    Dimension {
        what: String,
        expected: usize,
        got: usize,
    },
    /// A grasp file that is not a grasp file, or one made for other geometry or format.
    #[error("{file}: grasp file: {message}")]
    GraspFile { file: String, message: String },
    /// A plan or trajectory file that is not one, or does not fit the problem.
    #[error("{file}: plan file: {message}")]
    PlanFile { file: String, message: String },
    /// A plan, task or trajectory file made for another scene, or for this scene before its
    /// robot, object, obstacles or task changed: refused before anything runs.
    #[error(
        "{file} was made for {}; pass --force (Python: force=True) to use it anyway",
        made_for_text(.made_for, .scene)
    )]
    WrongScene {
        file: String,
        made_for: String,
        scene: String,
    },
    /// Anything else about an argument (a pose that is not rigid, an empty list, ...).
    #[error("{what}: {message}")]
    Invalid { what: String, message: String },
    /// Stopped from outside (Ctrl-C) before it finished; what was done is kept.
    #[error("interrupted")]
    Interrupted,
}

fn made_for_text(made_for: &str, scene: &str) -> String {
    if made_for == scene {
        format!(
            "`{scene}` as it was then: its robot, object, obstacles or task have changed since (plan again)"
        )
    } else {
        format!("`{made_for}`; this is `{scene}`")
    }
}

fn known_hint(known: &[String]) -> String {
    if known.is_empty() {
        return String::new();
    }
    const SHOW: usize = 12;
    let mut s = String::from(" (known: ");
    s.push_str(
        &known
            .iter()
            .take(SHOW)
            .cloned()
            .collect::<Vec<_>>()
            .join(", "),
    );
    if known.len() > SHOW {
        s.push_str(&format!(", ... {} more", known.len() - SHOW));
    }
    s.push(')');
    s
}

impl Error {
    /// A short machine-readable kind, used by the CLI's JSON output and the Python exception tree.
    pub fn kind(&self) -> &'static str {
        match self {
            Error::Io { .. } | Error::MissingFile { .. } => "io",
            Error::Urdf { .. } => "urdf",
            Error::Scene { .. } => "scene",
            Error::Mesh { .. } | Error::Package { .. } => "mesh",
            Error::UnknownName { .. } => "unknown_name",
            Error::Model { .. } => "model",
            Error::NonFinite { .. } | Error::OutOfRange { .. } | Error::Dimension { .. } => "value",
            Error::Invalid { .. } => "value",
            Error::GraspFile { .. } => "grasp_file",
            Error::PlanFile { .. } | Error::WrongScene { .. } => "plan_file",
            Error::Interrupted => "interrupted",
        }
    }

    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }
}

/// Checks that every value is finite, naming the element on failure.
pub(crate) fn check_finite(file: &str, element: &str, values: &[f64]) -> Result<()> {
    for (i, &v) in values.iter().enumerate() {
        if !v.is_finite() {
            let element = if values.len() > 1 {
                format!("{element}[{i}]")
            } else {
                element.to_string()
            };
            return Err(Error::NonFinite {
                file: file.to_string(),
                element,
                value: v,
            });
        }
    }
    Ok(())
}

/// The one range check: `value` finite and within `[lower, upper]`, or an error naming
/// `file` (a file, or `<... options>` for values built in code) and `element`.
pub fn check_range(file: &str, element: &str, value: f64, lower: f64, upper: f64) -> Result<()> {
    if value.is_finite() && value >= lower && value <= upper {
        Ok(())
    } else {
        Err(Error::OutOfRange {
            file: file.to_string(),
            element: element.to_string(),
            value,
            lower,
            upper,
        })
    }
}

/// The error for a robot whose chain is too short for full-pose (6-D) inverse kinematics.
pub fn needs_six_joints(source: &str, robot: &str, dof: usize) -> Error {
    Error::Model {
        file: source.to_string(),
        element: "chain",
        name: robot.to_string(),
        message: format!(
            "has {dof} planned joints; inverse kinematics for a full 6-D pose needs at least 6"
        ),
    }
}

/// Checks that every value of an argument array is finite (for bindings).
pub fn check_finite_pub(what: &str, values: &[f64]) -> Result<()> {
    check_finite("<argument>", what, values)
}
