//! Movable items: a rigid body (a cup) that rests in the world until the hand picks it up,
//! moves with the hand while held, and rests where the hand releases it.
//!
//! Entry points: [`Item`] (shapes in the item's frame, its first resting pose, the grip:
//! where the hand's tip holds it), [`ItemState`] (resting at a pose, or held), and
//! [`crate::problem::Problem::with_items`] (the problem with every item in a given state:
//! resting items are obstacles, the held item is a shape of the hand's tip link).

use crate::collision::Obstacle;
use crate::error::{Error, Result};
use crate::geometry::Collider;
use crate::math::Pose;

/// A movable item.
#[derive(Debug, Clone)]
pub struct Item {
    /// Unique among the items and obstacles (it names the item's obstacle while it rests).
    pub name: String,
    /// Shapes in the item's frame.
    pub colliders: Vec<Collider>,
    /// Where the item rests before anything moves it (its frame in the world).
    pub pose: Pose,
    /// The hand's tip frame in the item's frame while the hand holds it.
    pub grip: Pose,
}

/// Where an item is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ItemState {
    /// At rest, its frame at this world pose.
    Resting(Pose),
    /// In the hand, at its grip.
    Held,
}

impl Item {
    /// An item from an obstacle's shapes (the obstacle's pose is the item's first resting
    /// pose), held at `grip`.
    pub fn new(name: impl Into<String>, obstacle: Obstacle, grip: Pose) -> Result<Self> {
        let name = name.into();
        if obstacle.colliders.is_empty() {
            return Err(Error::Invalid {
                what: format!("item `{name}`"),
                message: "has no shapes".into(),
            });
        }
        if grip.to_homogeneous().iter().any(|v| !v.is_finite()) {
            return Err(Error::Invalid {
                what: format!("item `{name}`.grip"),
                message: "has a non-finite value".into(),
            });
        }
        Ok(Item {
            name,
            colliders: obstacle.colliders,
            pose: obstacle.pose,
            grip,
        })
    }

    /// The item resting at `pose`, as an obstacle named after it.
    pub fn obstacle_at(&self, pose: Pose) -> Obstacle {
        Obstacle {
            name: self.name.clone(),
            pose,
            colliders: self.colliders.clone(),
        }
    }

    /// The item's shapes in the tip frame, held at its grip.
    pub fn held_colliders(&self) -> Vec<Collider> {
        let t = self.grip.inverse();
        self.colliders.iter().map(|c| c.moved(&t)).collect()
    }

    /// The item's pose when the tip is at `tip` (world) and the hand holds it.
    pub fn pose_in_hand(&self, tip: &Pose) -> Pose {
        tip * self.grip.inverse()
    }

    /// The tip pose that holds the item resting at `pose`.
    pub fn tip_at(&self, pose: &Pose) -> Pose {
        pose * self.grip
    }
}
