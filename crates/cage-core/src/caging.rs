//! The caging tests of a hand pose around the handle: the cage test (R_g), the robustness
//! (jitter) test, and the contact test.
//!
//! Entry points: [`cage_test`] (a [`CageVerdict`]: caged or not, which direction escaped, the
//! blocked interval along each direction), [`robust_test`], [`contact_test`], and their option
//! structs with documented defaults. A grasp `g` is the tip frame's pose in the handle frame;
//! the hand is placed at T_rho·g and held still while the object moves. Only the hand and
//! the object take part: caging is environment independent (the paper's definition). Joint
//! limits do not block either.

use rand::Rng;
use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};

use crate::collision::{CollisionData, CollisionWorld};
use crate::error::Result;
use crate::math::{Pose, Real};

/// Options of the cage test. Defaults in brackets (the reference's).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct CageOptions {
    /// [0.005] Object displacement per step (rad or m).
    pub step: Real,
    /// [0.1] Escape bound: a direction not blocked within this displacement escapes.
    pub bound: Real,
    /// [8] Random unit directions tested in addition to ± each joint (objects with k > 1).
    pub random_directions: usize,
}

impl Default for CageOptions {
    fn default() -> Self {
        CageOptions {
            step: 0.005,
            bound: 0.1,
            random_directions: 8,
        }
    }
}

/// Options of the robustness test.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct RobustOptions {
    /// [9] Jittered copies that must all cage (0 disables the test).
    pub copies: usize,
    /// [0.005] Translation jitter per coordinate (m), uniform in ±.
    pub translation: Real,
    /// [0.035] Jitter per quaternion component, uniform in ± before renormalizing (≈ 8–10°).
    pub quaternion: Real,
    /// [100] Draws per copy until a collision-free one; a copy that finds none fails.
    pub max_tries: usize,
}

impl Default for RobustOptions {
    fn default() -> Self {
        RobustOptions {
            copies: 9,
            translation: 0.005,
            quaternion: 0.035,
            max_tries: 100,
        }
    }
}

/// Options of the contact test.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ContactOptions {
    /// [0.01] Displacement ε (rad or m) that every sign combination must fail to make.
    pub epsilon: Real,
}

impl Default for ContactOptions {
    fn default() -> Self {
        ContactOptions { epsilon: 0.01 }
    }
}

impl CageOptions {
    pub fn validate(&self) -> Result<()> {
        range("cage.step", self.step, 1e-5, 1.0)?;
        range("cage.bound", self.bound, self.step, 10.0)?;
        range(
            "cage.random_directions",
            self.random_directions as Real,
            0.0,
            1000.0,
        )
    }
}

impl RobustOptions {
    pub fn validate(&self) -> Result<()> {
        range("robust.copies", self.copies as Real, 0.0, 1000.0)?;
        range("robust.translation", self.translation, 0.0, 0.1)?;
        range("robust.quaternion", self.quaternion, 0.0, 0.5)?;
        range("robust.max_tries", self.max_tries as Real, 1.0, 1e6)
    }
}

impl ContactOptions {
    pub fn validate(&self) -> Result<()> {
        range("contact.epsilon", self.epsilon, 1e-6, 1.0)
    }
}

/// Checks that the hand has collision geometry: without it nothing cages (grasp sets and
/// seed proposals refuse such a hand, naming its links).
pub fn check_hand_geometry(world: &CollisionWorld) -> Result<()> {
    let r = &world.robot;
    if r.hand
        .iter()
        .any(|&l| !r.tree.links[l].colliders.is_empty())
    {
        return Ok(());
    }
    let names: Vec<&str> = r
        .hand
        .iter()
        .map(|&l| r.tree.links[l].name.as_str())
        .collect();
    Err(crate::error::Error::Model {
        file: r.tree.source.clone(),
        element: "hand",
        name: r.tree.name.clone(),
        message: format!(
            "its links {names:?} have no collision geometry, so nothing can cage the handle: give them <collision> elements, or name the links that have them in `[robot] hand_links`"
        ),
    })
}

pub(crate) fn range(name: &str, v: Real, lo: Real, hi: Real) -> Result<()> {
    crate::error::check_range("<grasp options>", name, v, lo, hi)
}

/// One tested direction of the object's configuration space.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Direction {
    /// Unit vector in R (k entries).
    pub direction: Vec<Real>,
    /// Displacement at which the object first touches the hand; `None`: escaped.
    pub blocked_at: Option<Real>,
}

/// The result of a cage test.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct CageVerdict {
    /// Every direction is blocked within the bound (and the hand starts free).
    pub caged: bool,
    /// The hand already touches the object at rho (then nothing else is tested).
    pub starts_in_collision: bool,
    /// The first direction that escaped, if any.
    pub escaped: Option<Vec<Real>>,
    /// Every direction tested, in order (± each joint, then random ones).
    pub directions: Vec<Direction>,
    /// Per joint, the blocked interval [rho - d−, rho + d+] along that joint (the extent of
    /// R_g); an unblocked side reaches the bound.
    pub extent: Vec<(Real, Real)>,
}

/// Places the hand at T_rho·g; returns false if the hand touches the object at rho.
fn place(world: &CollisionWorld, g: &Pose, rho: &[Real], data: &mut CollisionData) -> bool {
    world.place_object(rho, data);
    let tip = data.object_poses()[world.object.handle] * g;
    world.place_hand(&tip, data);
    !world.placed_hand_in_collision(false, data)
}

/// Steps the object from rho along `dir`; the displacement of the first contact.
fn first_contact(
    world: &CollisionWorld,
    rho: &[Real],
    dir: &[Real],
    opts: &CageOptions,
    data: &mut CollisionData,
    moved: &mut [Real],
) -> Option<Real> {
    let n = (opts.bound / opts.step).ceil() as usize;
    for i in 1..=n {
        let d = (i as Real * opts.step).min(opts.bound);
        for ((m, r), u) in moved.iter_mut().zip(rho).zip(dir) {
            *m = r + d * u;
        }
        world.place_object(moved, data);
        // The hand started free of the whole object; only moving links can touch it now.
        if world.placed_hand_hits_moving_object(data) {
            return Some(d);
        }
    }
    None
}

/// The cage test of grasp `g` at object configuration `rho`. `rng` draws the random
/// directions of objects with more than one joint (unused for k = 1).
pub fn cage_test(
    world: &CollisionWorld,
    g: &Pose,
    rho: &[Real],
    opts: &CageOptions,
    rng: &mut Pcg64Mcg,
    data: &mut CollisionData,
) -> CageVerdict {
    let k = rho.len();
    if !place(world, g, rho, data) {
        return CageVerdict {
            caged: false,
            starts_in_collision: true,
            escaped: None,
            directions: vec![],
            extent: vec![],
        };
    }
    let mut dirs: Vec<Vec<Real>> = Vec::with_capacity(2 * k + opts.random_directions);
    for j in 0..k {
        for s in [1.0, -1.0] {
            let mut d = vec![0.0; k];
            d[j] = s;
            dirs.push(d);
        }
    }
    if k > 1 {
        for _ in 0..opts.random_directions {
            let mut d: Vec<Real> = (0..k).map(|_| rng.random_range(-1.0..1.0)).collect();
            let n = d.iter().map(|x| x * x).sum::<Real>().sqrt().max(1e-12);
            d.iter_mut().for_each(|x| *x /= n);
            dirs.push(d);
        }
    }
    let mut moved = vec![0.0; k];
    let mut out = Vec::with_capacity(dirs.len());
    let mut escaped = None;
    for d in dirs {
        let b = first_contact(world, rho, &d, opts, data, &mut moved);
        if b.is_none() && escaped.is_none() {
            escaped = Some(d.clone());
        }
        out.push(Direction {
            direction: d,
            blocked_at: b,
        });
        if escaped.is_some() {
            break; // one escape decides; the rest need not be stepped
        }
    }
    let extent = (0..k)
        .map(|j| {
            let side = |s: Real| {
                out.iter()
                    .find(|d| d.direction[j] == s)
                    .and_then(|d| d.blocked_at)
                    .unwrap_or(opts.bound)
            };
            (rho[j] - side(-1.0), rho[j] + side(1.0))
        })
        .collect();
    CageVerdict {
        caged: escaped.is_none(),
        starts_in_collision: false,
        escaped,
        directions: out,
        extent,
    }
}

/// Whether the grasp cages: [`cage_test`]'s verdict alone (it stops at the first escape).
pub fn cages(
    world: &CollisionWorld,
    g: &Pose,
    rho: &[Real],
    opts: &CageOptions,
    rng: &mut Pcg64Mcg,
    data: &mut CollisionData,
) -> bool {
    cage_test(world, g, rho, opts, rng, data).caged
}

/// A jittered copy of `g`: translation ± `translation` per coordinate, each quaternion
/// component ± `quaternion`, renormalized.
pub fn jitter(g: &Pose, opts: &RobustOptions, rng: &mut Pcg64Mcg) -> Pose {
    let t = g.translation.vector;
    let q = g.rotation.quaternion().coords;
    let j = |r: &mut Pcg64Mcg, a: Real| if a > 0.0 { r.random_range(-a..=a) } else { 0.0 };
    let t2 = [
        t.x + j(rng, opts.translation),
        t.y + j(rng, opts.translation),
        t.z + j(rng, opts.translation),
    ];
    let q2 = nalgebra::Quaternion::new(
        q.w + j(rng, opts.quaternion),
        q.x + j(rng, opts.quaternion),
        q.y + j(rng, opts.quaternion),
        q.z + j(rng, opts.quaternion),
    );
    Pose::from_parts(
        nalgebra::Translation3::new(t2[0], t2[1], t2[2]),
        nalgebra::UnitQuaternion::from_quaternion(q2),
    )
}

/// The robustness test: `copies` jittered copies of `g`, each redrawn until it is free of
/// the object (at most `max_tries`), must all cage.
pub fn robust_test(
    world: &CollisionWorld,
    g: &Pose,
    rho: &[Real],
    cage: &CageOptions,
    opts: &RobustOptions,
    rng: &mut Pcg64Mcg,
    data: &mut CollisionData,
) -> bool {
    for _ in 0..opts.copies {
        let mut found = None;
        for _ in 0..opts.max_tries {
            let c = jitter(g, opts, rng);
            if place(world, &c, rho, data) {
                found = Some(c);
                break;
            }
        }
        match found {
            Some(c) if cages(world, &c, rho, cage, rng, data) => {}
            _ => return false,
        }
    }
    true
}

/// The contact test: every sign combination of ±ε on the object's k joints makes the object
/// touch the hand (the cage is nearly form closure). False when the hand starts in collision.
pub fn contact_test(
    world: &CollisionWorld,
    g: &Pose,
    rho: &[Real],
    opts: &ContactOptions,
    data: &mut CollisionData,
) -> bool {
    let k = rho.len();
    if !place(world, g, rho, data) {
        return false;
    }
    let mut moved = vec![0.0; k];
    for combo in 0..(1u32 << k) {
        for (j, m) in moved.iter_mut().enumerate() {
            let s = if combo & (1 << j) != 0 { -1.0 } else { 1.0 };
            *m = rho[j] + s * opts.epsilon;
        }
        world.place_object(&moved, data);
        if !world.placed_hand_hits_moving_object(data) {
            return false;
        }
    }
    true
}
