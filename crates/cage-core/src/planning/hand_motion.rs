//! The hand opening and closing with the arm still: the shapes it passes, each checked
//! against the object and the obstacles (the items among them).
//!
//! Entry points (crate-internal): [`hand_motion`] (the openings of a motion from one
//! opening to another, or the first shape that touches something), [`hand_shape_contact`]
//! (one shape, as the validators check it).

use crate::hand::Hand;
use crate::math::{Pose, Real};
use crate::problem::Problem;

/// What the hand at `opening` touches with the arm at `q` and the object at `rho` in
/// `world` (whose robot holds the preshape; the items where they are): the first pair, as
/// a sentence, or `None` when the hand is clear. The arm's links are not checked (they do
/// not move).
pub(crate) fn hand_shape_contact(
    world: &Problem,
    base: &Pose,
    q: &[Real],
    rho: &[Real],
    opening: Real,
    cd: &mut crate::collision::CollisionData,
) -> Option<String> {
    world.world.place(base, q, rho, cd);
    placed_hand_shape_contact(world, opening, cd)
}

/// As [`hand_shape_contact`] with the arm and the object already placed in `cd`: only the
/// hand's links move to the shape at `opening` (a hand motion places the arm once).
fn placed_hand_shape_contact(
    world: &Problem,
    opening: Real,
    cd: &mut crate::collision::CollisionData,
) -> Option<String> {
    let w = &world.world;
    let tip = cd.robot_poses()[world.robot.tip];
    let offsets = match world.hand.offsets(&world.robot, opening) {
        Ok(o) => o,
        Err(e) => return Some(format!("the hand's shape at opening {opening:.3}: {e}")),
    };
    w.place_hand_shaped(&tip, &offsets, cd);
    if !w.placed_hand_in_collision(true, cd) {
        return None;
    }
    let (a, b, d) = w.placed_hand_contact(cd)?;
    Some(format!(
        "at opening {opening:.3} `{a}` touches `{b}` ({:.2} mm deep)",
        (-d).max(0.0) * 1e3
    ))
}

/// The hand's motion from opening `from` to `to` with the arm at `q` (see [`Hand::sweep`]:
/// no hand joint moves more than [`crate::hand::SWEEP_STEP`] between two shapes): the
/// openings, both ends included, or the first shape that touches something.
pub(crate) fn hand_motion(
    world: &Problem,
    base: &Pose,
    q: &[Real],
    rho: &[Real],
    from: Real,
    to: Real,
) -> std::result::Result<Vec<Real>, String> {
    let hand: &Hand = &world.hand;
    let openings = hand.sweep(from, to);
    let mut cd = world.world.data();
    world.world.place(base, q, rho, &mut cd);
    for &s in &openings {
        if let Some(why) = placed_hand_shape_contact(world, s, &mut cd) {
            let verb = if to > from { "opening" } else { "closing" };
            return Err(format!("the hand {verb}: {why}"));
        }
    }
    Ok(openings)
}
