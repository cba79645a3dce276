//! cage-core: robot models, kinematics, collision and caging-grasp planning.
//!
//! Modules: [`caging`] (the cage, robustness and contact tests), [`math`] (poses, conventions), [`error`], [`grasp`] (grasp sets: generation, files), [`geometry`] (shapes, meshes,
//! `package://`), [`model`] (URDF → kinematic trees, robots, FK, Jacobians), [`object`]
//! (articulated objects), [`planning`] (plans, the validator, plan files), [`ik`] (inverse kinematics), [`collision`] (the collision world and its queries), [`scene`]
//! (scene files), [`render`] (orthographic pictures).
pub mod caging;
pub mod collision;
pub mod error;
pub mod experiment;
pub mod figures;
pub mod geometry;
pub mod grasp;
pub mod ik;
pub mod math;
pub mod model;
pub mod object;
pub mod planning;
pub mod render;
pub mod scene;

pub use error::{Error, Result};
pub use math::{Pose, Real};
pub use model::{KinData, KinematicTree, RobotModel, RobotOptions};
