//! What the fuzz targets (`fuzz/`, cargo-fuzz on nightly) run, shared with the replay of
//! their corpus and of every crash found so far on stable (`tests/fuzz_replay.rs`). Each
//! entry takes arbitrary bytes and must return, never panic: bad input is an error value.
//! Not part of the API.
//!
//! Entry points: [`run`] (one target by name), [`TARGETS`]: `scene` (scene TOML, placed
//! in the bundled scenes' folder so its URDFs resolve), `urdf` (a robot URDF through
//! cage's loader), `mesh` (the first byte picks STL, OBJ or COLLADA; the rest is the file),
//! `grasps` (a grasp file for the Manus door), `plan` (the first byte picks a plan or a
//! trajectory file).

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use cage_core::grasp::GraspSet;
use cage_core::model::{ActiveSet, KinematicTree, LoadOptions};
use cage_core::planning::{Plan, Trajectory};
use cage_core::scene::{Scene, SceneOptions};

/// Called by each fuzz target before its input: replaces libFuzzer's panic hook (which
/// aborts on every panic, even one caught) with one that aborts on every panic except
/// those of the mesh-file library, which cage catches and reports as errors
/// ([`cage_core::geometry::in_mesh_reader`]).
pub fn init() {
    static HOOK: std::sync::Once = std::sync::Once::new();
    HOOK.call_once(|| {
        std::panic::set_hook(Box::new(|info| {
            if cage_core::geometry::in_mesh_reader() {
                return;
            }
            eprintln!("{info}");
            std::process::abort();
        }));
    });
}

/// The fuzz targets, by name.
pub const TARGETS: [&str; 5] = ["scene", "urdf", "mesh", "grasps", "plan"];

/// The bundled scenes' folder.
pub fn scenes_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes")
}

/// Runs target `name` on `data`. Unknown names are a programming error in the caller.
pub fn run(name: &str, data: &[u8]) {
    match name {
        "scene" => scene(data),
        "urdf" => urdf(data),
        "mesh" => mesh(data),
        "grasps" => grasps(data),
        "plan" => plan(data),
        other => panic!("no fuzz target `{other}`"),
    }
}

fn text(data: &[u8]) -> Option<&str> {
    std::str::from_utf8(data).ok()
}

/// Scene TOML, as a file beside the bundled scenes.
pub fn scene(data: &[u8]) {
    if let Some(t) = text(data) {
        let _ = Scene::from_toml(t, scenes_dir().join("fuzz.toml"), &SceneOptions::default());
    }
}

/// A URDF: compiled with no active joints, and as a chain from its first to its last link.
pub fn urdf(data: &[u8]) {
    let Some(t) = text(data) else { return };
    let opts = LoadOptions::default();
    let _ =
        KinematicTree::from_urdf_str(t, "fuzz.urdf", None, &ActiveSet::Named(vec![]), None, &opts);
    if let Ok(parsed) = urdf_rs::read_from_string(t)
        && let (Some(first), Some(last)) = (parsed.links.first(), parsed.links.last())
    {
        let chain = ActiveSet::Chain {
            base: first.name.clone(),
            tip: last.name.clone(),
        };
        let _ = KinematicTree::from_urdf(&parsed, "fuzz.urdf", None, &chain, None, &opts);
    }
}

/// A mesh file: byte 0 picks the format, the rest is the file; then its convex hull.
pub fn mesh(data: &[u8]) {
    let Some((&kind, rest)) = data.split_first() else {
        return;
    };
    let name = match kind % 3 {
        0 => "fuzz.stl",
        1 => "fuzz.obj",
        _ => "fuzz.dae",
    };
    if let Ok((v, _)) = cage_core::geometry::load_mesh_bytes(rest, Path::new(name), [1.0; 3]) {
        let _ = cage_core::geometry::convex_hull(&v);
    }
}

fn manus() -> Option<&'static Scene> {
    static SCENE: OnceLock<Option<Scene>> = OnceLock::new();
    SCENE
        .get_or_init(|| {
            Scene::load(
                scenes_dir().join("manus-door.toml"),
                &SceneOptions::default(),
            )
            .ok()
        })
        .as_ref()
}

/// A grasp file for the Manus door scene.
pub fn grasps(data: &[u8]) {
    if let (Some(t), Some(s)) = (text(data), manus()) {
        let _ = GraspSet::from_json(s, t, "fuzz.grasps.json");
    }
}

/// Byte 0 even: a plan file; odd: a trajectory file.
pub fn plan(data: &[u8]) {
    let Some((&kind, rest)) = data.split_first() else {
        return;
    };
    let Some(t) = text(rest) else { return };
    if kind % 2 == 0 {
        let _ = Plan::from_json(t, "fuzz.plan.json");
    } else {
        let _ = Trajectory::from_json(t, "fuzz.traj.json");
    }
}
