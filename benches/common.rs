//! What the benches share: the bundled scenes, loaded with their grasp sets.
#![allow(dead_code)]

use std::path::PathBuf;

use cage::grasp::GraspSet;
use cage::scene::{Scene, SceneOptions};

pub const SCENES: [&str; 5] = [
    "wam-easy",
    "wam-harder",
    "puma-cupboard",
    "manus-door",
    "panda-drawer",
];

/// A bundled scene and its bundled grasp set.
pub fn scene_and_grasps(name: &str) -> (Scene, GraspSet) {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("assets/scenes")
        .join(format!("{name}.toml"));
    let s = Scene::load(p, &SceneOptions::default()).unwrap();
    let g = GraspSet::load(&s, &s.grasp_cache_path().unwrap()).unwrap();
    (s, g)
}
