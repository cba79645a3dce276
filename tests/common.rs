//! Helpers shared by the end-to-end tests and the benches (`#[path]`-included there).
#![allow(dead_code)]

use std::path::PathBuf;

use cage::model::RobotModel;
use cage::{Pose, Real};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

pub const SCENES: [&str; 6] = [
    "wam-easy",
    "wam-harder",
    "puma-cupboard",
    "manus-door",
    "panda-drawer",
    "panda-lever-door",
];

pub fn scene_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("assets/scenes")
        .join(format!("{name}.toml"))
}

/// A bundled scene, loaded with the default options.
pub fn scene(name: &str) -> cage::scene::Scene {
    cage::scene::Scene::load(scene_path(name), &Default::default()).unwrap()
}

/// A bundled scene and its bundled grasp set.
pub fn scene_and_grasps(name: &str) -> (cage::scene::Scene, cage::grasp::GraspSet) {
    let s = scene(name);
    let g = cage::grasp::GraspSet::load(&s, &s.grasp_cache_path().unwrap()).unwrap();
    (s, g)
}

pub fn random_q(model: &RobotModel, rng: &mut Pcg64Mcg) -> Vec<Real> {
    model
        .tree
        .limits()
        .iter()
        .map(|(lo, hi)| rng.random_range(*lo..=*hi))
        .collect()
}

/// A plain damped-least-squares pose solver with random restarts, for checking that scenes
/// are reachable. (The product's IK lives in cage-core; this one is deliberately separate.)
pub fn reach(
    model: &RobotModel,
    base: &Pose,
    target: &Pose,
    seed: u64,
    mut accept: impl FnMut(&[Real]) -> bool,
) -> Option<Vec<Real>> {
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    let mut data = model.data();
    let limits = model.tree.limits();
    for _ in 0..400 {
        let mut q = random_q(model, &mut rng);
        for _ in 0..200 {
            let tip = model.forward_kinematics(&q, base, &mut data);
            let dp = target.translation.vector - tip.translation.vector;
            let dr = (target.rotation * tip.rotation.inverse()).scaled_axis();
            let err = nalgebra::Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z);
            if dp.norm() < 1e-6 && dr.norm() < 1e-6 {
                if accept(&q) {
                    return Some(q);
                }
                break;
            }
            model.tip_jacobian(&mut data);
            let j = &data.jacobian;
            let lambda = 1e-3;
            let jjt = j * j.transpose() + nalgebra::Matrix6::identity() * lambda;
            let step = j.transpose() * jjt.try_inverse()? * err;
            for (k, v) in q.iter_mut().enumerate() {
                *v = (*v + step[k].clamp(-0.3, 0.3)).clamp(limits[k].0, limits[k].1);
            }
        }
    }
    None
}
