//! cage-core: robot models, kinematics, collision and caging-grasp planning.
//!
//! Modules, in dependency order (see `docs/architecture.md`): [`math`] (poses,
//! conventions), [`error`], [`rng`] (named random streams), [`io`] (atomic file writes),
//! [`geometry`] (shapes, meshes, `package://`), [`narrow`] (the narrow phase's fast paths: bounding
//! capsules, hill-climbing hull support), [`model`] (URDF → kinematic trees, robots,
//! FK, Jacobians), [`object`] (articulated objects), [`path`] (the object path: waypoints), [`selfmap`] (self pairs' joint-space cells proven to collide), [`collision`] (the collision world and
//! its queries), [`item`] (movable items: a cup the hand carries), [`hand`] (the hand's preshape, open shape and the openings between), [`ik`] (inverse kinematics), [`problem`] (robot + object + obstacles +
//! task: what every algorithm takes), [`caging`] (the cage, robustness and contact
//! tests), [`grasp`] (grasp sets: generation, files, the cache policy), [`planning`] (the
//! planners, plans, the validator, plan files), [`experiment`] (many base placements,
//! Tables I/II, records), [`sim`] (physics execution: does the door open; the base error a
//! plan survives), [`seed`] (seed grasps proposed from the hand and handle geometry). At
//! the edge: [`scene`] (scene files → a problem and settings),
//! and with the `render` feature (default) [`render`] (orthographic pictures) and
//! [`figures`] (feasibility maps, time histograms).
pub mod caging;
pub mod collision;
pub mod error;
pub mod experiment;
#[cfg(feature = "render")]
pub mod figures;
pub mod geometry;
pub mod gjk;
pub mod grasp;
pub mod hand;
pub mod ik;
pub mod io;
pub mod item;
pub mod math;
pub mod model;
pub mod narrow;
pub mod object;
pub mod path;
pub mod planning;
pub mod problem;
#[cfg(feature = "render")]
pub mod render;
pub mod rng;
pub mod scene;
pub mod scenes;
pub mod seed;
pub mod selfmap;
pub mod sim;
pub mod tip_fixed;

pub use error::{Error, Result};
pub use math::{Pose, Real};
pub use model::{KinData, KinematicTree, RobotModel, RobotOptions};
pub use problem::Problem;
