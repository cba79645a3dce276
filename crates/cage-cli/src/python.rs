//! `cage view` and `cage record`: handed over to cage's Python package (`python -m cage`),
//! where the viewer (viser) and the recorder (rerun) live. The Python is `CAGE_PYTHON`, else
//! `python3`; a missing package, extra or version mismatch is a clear error (exit 2). On Unix
//! the Python replaces the `cage` process (exec), so signals sent to `cage view` reach the
//! viewer and no child outlives it.

use std::ffi::OsString;
use std::path::PathBuf;
use std::process::{Command, ExitCode};

use anyhow::{Result, bail};
use clap::Args;

use crate::Global;

#[derive(Args)]
pub(crate) struct ViewArgs {
    /// Scene file (TOML).
    pub scene: PathBuf,
    /// A plan or trajectory file to play (`cage plan -o`, `--trajectory`).
    #[arg(long, value_name = "FILE")]
    pub plan: Option<PathBuf>,
    /// A grasp file to draw around the handle (contact grasps coloured).
    #[arg(long, value_name = "FILE")]
    pub grasps: Option<PathBuf>,
    /// An experiment folder (`cage experiment -o`): its placements as floor markers.
    #[arg(long, value_name = "DIR")]
    pub experiment: Option<PathBuf>,
    /// Port to serve on (0: any free port; a port in use is an error).
    #[arg(long, default_value_t = 8080)]
    pub port: u16,
    /// Address to serve on (0.0.0.0 to reach it from other machines).
    #[arg(long, default_value = "127.0.0.1")]
    pub host: String,
    /// Play a plan file made for another scene (or for this one before it changed).
    #[arg(long)]
    pub force: bool,
}

#[derive(Args)]
pub(crate) struct RecordArgs {
    /// Scene file (TOML).
    pub scene: PathBuf,
    /// The plan or trajectory file to record.
    pub plan: PathBuf,
    /// The recording to write (.rrd).
    #[arg(short, long, default_value = "plan.rrd")]
    pub output: PathBuf,
    /// A grasp file to draw around the handle.
    #[arg(long, value_name = "FILE")]
    pub grasps: Option<PathBuf>,
    /// Replace an existing recording; record a plan file made for another scene.
    #[arg(long)]
    pub force: bool,
}

fn python() -> OsString {
    std::env::var_os("CAGE_PYTHON").unwrap_or_else(|| "python3".into())
}

/// Runs `python -m cage ARGS` after checking that it imports the same version of cage.
fn hand_over(what: &str, args: Vec<OsString>) -> Result<ExitCode> {
    let py = python();
    let shown = py.to_string_lossy().into_owned();
    let install = "install the wheel with its extra (scripts/build-wheel, then pip install 'dist/cage-*.whl[view]'), or set CAGE_PYTHON to a Python that has it";
    let probe = Command::new(&py)
        .args(["-c", "import cage, sys; sys.stdout.write(cage.__version__)"])
        .output();
    let out = match probe {
        Err(e) => bail!(
            "`cage {what}` runs in cage's Python package, and `{shown}` cannot be started ({e}); {install}"
        ),
        Ok(o) => o,
    };
    if !out.status.success() {
        let err = String::from_utf8_lossy(&out.stderr);
        let last = err.lines().last().unwrap_or("").trim();
        bail!(
            "`cage {what}` runs in cage's Python package, which `{shown}` cannot import ({last}); {install}"
        );
    }
    let version = String::from_utf8_lossy(&out.stdout).trim().to_string();
    if version != env!("CARGO_PKG_VERSION") {
        bail!(
            "`{shown}` has cage {version}, this binary is cage {}; install the matching wheel or set CAGE_PYTHON",
            env!("CARGO_PKG_VERSION")
        );
    }
    let mut child = Command::new(&py);
    child.args(["-m", "cage"]).args(args);
    run_in_place(child)
}

/// Runs the Python in this process's place (Unix `exec`): it keeps this process's id, so a
/// signal sent to `cage view` (SIGTERM from a supervisor, SIGINT from the terminal) reaches
/// the viewer itself and nothing is left running when it ends. Elsewhere, waits for it.
#[cfg(unix)]
fn run_in_place(mut child: Command) -> Result<ExitCode> {
    use std::io::Write;
    use std::os::unix::process::CommandExt;
    std::io::stdout().flush().ok();
    std::io::stderr().flush().ok();
    let e = child.exec();
    bail!(
        "cannot start `{}`: {e}",
        child.get_program().to_string_lossy()
    )
}

#[cfg(not(unix))]
fn run_in_place(mut child: Command) -> Result<ExitCode> {
    let status = child.status()?;
    Ok(ExitCode::from(
        status.code().unwrap_or(130).clamp(0, 255) as u8
    ))
}

fn package_paths(g: &Global) -> Vec<OsString> {
    g.package_paths
        .iter()
        .flat_map(|p| ["--package-path".into(), p.clone().into_os_string()])
        .collect()
}

pub(crate) fn view(a: &ViewArgs, g: &Global) -> Result<ExitCode> {
    crate::load(&a.scene, g)?;
    let scene = crate::scene_file(&a.scene)?;
    let mut args = package_paths(g);
    args.extend(["view".into(), scene.into_os_string()]);
    for (flag, v) in [
        ("--plan", &a.plan),
        ("--grasps", &a.grasps),
        ("--experiment", &a.experiment),
    ] {
        if let Some(p) = v {
            if !p.exists() {
                bail!("{flag} {}: no such file or folder", p.display());
            }
            args.extend([flag.into(), p.clone().into()]);
        }
    }
    args.extend([
        "--port".into(),
        a.port.to_string().into(),
        "--host".into(),
        a.host.clone().into(),
    ]);
    if a.force {
        args.push("--force".into());
    }
    hand_over("view", args)
}

pub(crate) fn record(a: &RecordArgs, g: &Global) -> Result<ExitCode> {
    crate::load(&a.scene, g)?;
    let scene = crate::scene_file(&a.scene)?;
    if !a.plan.exists() {
        bail!("{}: no such plan or trajectory file", a.plan.display());
    }
    if a.output.exists() && !a.force {
        bail!("{} exists; --force replaces it", a.output.display());
    }
    let mut args = package_paths(g);
    args.extend([
        "record".into(),
        scene.into_os_string(),
        a.plan.clone().into_os_string(),
        "-o".into(),
        a.output.clone().into_os_string(),
    ]);
    if let Some(p) = &a.grasps {
        args.extend(["--grasps".into(), p.clone().into()]);
    }
    if a.force {
        args.push("--force".into());
    }
    hand_over("record", args)
}
