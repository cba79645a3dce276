//! Seed grasps proposed from geometry: hand poses around the handle, backed off from the
//! handle to collision-free, kept when they cage along the task, ranked.
//!
//! Entry points: [`SeedOptions`] (defaults in brackets), [`propose`] → [`SeedProposal`]
//! (the ranked [`SeedCandidate`]s and how many poses each stage kept), [`best`] (the one
//! a problem without a hand-written seed uses), [`robustness`] (the ranking's jitter
//! count, for any grasp).
//!
//! The candidates: the handle's shapes give a centre and principal axes (the bar's axis is
//! the longest). The hand is placed on lines through the centre, along directions around
//! the bar axis and along it, in every one of the 24 axis-aligned orientations of the tip
//! frame relative to that direction (so no convention of which tip axis approaches is
//! assumed), at a few slides along the bar. Along each line the hand is stepped through the
//! handle; every collision-free pose next to a colliding one (the hand backed off until it
//! is free) is a candidate. A candidate is kept when it cages at the task's start, middle,
//! waypoints and goal and passes the robustness test, and is reachable collision-free at the start
//! from the nominal base. Kept candidates are ranked by the share of the task's levels (at
//! most 64, evenly spaced) at which the grasp, held fixed on the handle, is reachable collision-free (a quick
//! feasibility pass), then by how many of [`SeedOptions::robust_copies`] copies jittered
//! twice as far as the robustness test does cage, then by the hand's distance from the handle's centre.

use nalgebra::{Matrix3, Point3, Rotation3, SymmetricEigen, Translation3, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::caging::{RobustOptions, cage_test, robust_test};
use crate::error::{Error, Result};
use crate::grasp::GraspOptions;
use crate::ik::{IkSolver, IkWorkspace, collision_free};
use crate::math::{Pose, Real};
use crate::problem::Problem;

/// The most task levels the coverage pass solves IK at (evenly spaced, start and goal
/// included).
const MAX_COVERAGE_LEVELS: usize = 64;

/// How seeds are proposed. Defaults in brackets.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SeedOptions {
    /// [5] Candidates returned, best first.
    pub top: usize,
    /// [8] Directions around the bar axis (plus the two along it).
    pub around: usize,
    /// [3] Positions along the bar (its centre and ± a quarter of its length).
    pub slides: usize,
    /// [0.004] Step of the hand through the handle (m).
    pub step: Real,
    /// [0.12] How far the hand is stepped on each side of the handle's centre (m).
    pub reach: Real,
    /// [24] Jittered copies (at the grasp set's robustness jitter) counted for the ranking.
    pub robust_copies: usize,
    /// [0] Seed of the robustness draws.
    pub seed: u64,
    /// [4] Preshapes tried evenly across a scene's `[robot] preshape_range`, besides its
    /// own preshape (`Scene::propose_seeds`; unused without a range).
    pub preshapes: usize,
    /// [0.08] How far (m) the open hand must back off a proposal clear of everything (the
    /// task's pre-grasp distance; see [`entry`]).
    pub approach: Real,
}

impl Default for SeedOptions {
    fn default() -> Self {
        SeedOptions {
            top: 5,
            around: 8,
            slides: 3,
            step: 0.004,
            reach: 0.12,
            robust_copies: 24,
            seed: 0,
            preshapes: 4,
            approach: 0.08,
        }
    }
}

impl SeedOptions {
    /// Refuses values that make no candidates or unbounded work.
    pub fn validate(&self) -> Result<()> {
        let bad = |what: &str, message: String| {
            Err(Error::Invalid {
                what: format!("seed {what}"),
                message,
            })
        };
        crate::error::check_range("<seed options>", "approach", self.approach, 0.0, 1.0)?;
        for (what, v, lo, hi) in [
            ("top", self.top, 1, 1000),
            ("around", self.around, 1, 360),
            ("slides", self.slides, 1, 101),
            ("robust_copies", self.robust_copies, 1, 10_000),
            ("preshapes", self.preshapes, 0, 64),
        ] {
            if v < lo || v > hi {
                return bad(what, format!("{v}: must be in {lo}..={hi}"));
            }
        }
        if !(self.step.is_finite() && self.step >= 1e-4 && self.step <= 0.1) {
            return bad("step", format!("{}: must be in 0.0001..=0.1 m", self.step));
        }
        if !(self.reach.is_finite() && self.reach >= self.step && self.reach <= 2.0) {
            return bad("reach", format!("{}: must be in step..=2 m", self.reach));
        }
        Ok(())
    }
}

/// One proposed seed grasp.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SeedCandidate {
    /// The tip frame's pose in the handle frame (a scene's `[seed_grasp]`).
    #[serde(serialize_with = "crate::math::pose_serde::serialize")]
    pub grasp: Pose,
    /// Share of the task's levels at which the grasp is reachable collision-free.
    pub coverage: Real,
    /// Jittered copies that cage, of [`SeedOptions::robust_copies`] ([`robustness`]).
    pub robust: usize,
    /// Distance from the tip to the handle's centre (m).
    pub offset: Real,
    /// The hand joints' values the grasp was found at, for the joints of a scene's
    /// `[robot] preshape_range` (empty without one).
    pub preshape: std::collections::BTreeMap<String, Real>,
}

/// What [`propose`] found: the ranked candidates, and how many poses each stage kept.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SeedProposal {
    pub candidates: Vec<SeedCandidate>,
    /// Hand poses tried, free of the handle next to a contact, caging at the start, caging
    /// along the task and robust, reachable at the start.
    pub tried: usize,
    pub backed_off: usize,
    pub caged: usize,
    pub robust: usize,
    /// Of the robust ones, those the hand can get into: see [`entry`].
    pub enterable: usize,
    pub reachable: usize,
}

/// How the hand gets into (and out of) grasp `g` at object configuration `rho`, the hand
/// alone (the arm is not checked): an open shape (hand joint values, in
/// [`crate::hand::Hand::joints`] order) and an opening of it ([`crate::hand::OPENINGS`])
/// to which the hand moves from the preshape with every shape on the way clear of the
/// object and the obstacles, and from which it backs off `approach` m straight out along
/// the approach axis (tip −z) clear of them, checked every 5 mm. The hand's own open shape
/// is tried first; when `search` is set and it does not work, shapes with each joint that
/// opens at one of 5 values across its limits (the others at the preshape's). `None`: no
/// way in.
pub fn entry(
    problem: &Problem,
    g: &Pose,
    rho: &[Real],
    approach: Real,
    search: bool,
) -> Option<(Vec<Real>, Real)> {
    let world = &*problem.world;
    let hand = &problem.hand;
    let robot = &problem.robot;
    let mut cd = world.data();
    let tip = problem.object.task_frame(rho, &mut problem.object.data()) * g;
    world.place_object(rho, &mut cd);
    let clear = |values: &[Real], at: &Pose, cd: &mut crate::collision::CollisionData| {
        robot
            .with_hand(&hand.map(values), "the hand's shape")
            .is_ok_and(|r| {
                world.place_hand_shaped(at, &r.hand_offsets, cd);
                !world.placed_hand_in_collision(true, cd)
            })
    };
    if !clear(&hand.preshape, &tip, &mut cd) {
        return None;
    }
    let steps = (approach / 0.005).ceil().max(1.0) as usize;
    let works = |open: &[Real], cd: &mut crate::collision::CollisionData| {
        crate::hand::OPENINGS.iter().copied().find(|&opening| {
            let at = |s: Real| -> Vec<Real> {
                hand.preshape
                    .iter()
                    .zip(open)
                    .map(|(p, o)| p + s * opening * (o - p))
                    .collect()
            };
            let n = 50;
            (0..=n).all(|i| clear(&at(i as Real / n as Real), &tip, cd))
                && crate::hand::back_off_directions(None).iter().any(|dir| {
                    (1..=steps).all(|i| {
                        let d = approach * i as Real / steps as Real;
                        let off = Translation3::new(dir[0] * d, dir[1] * d, dir[2] * d);
                        clear(&at(1.0), &(tip * off), cd)
                    })
                })
        })
    };
    if let Some(o) = works(&hand.open, &mut cd) {
        return Some((hand.open.clone(), o));
    }
    if !search {
        return None;
    }
    // The joints a shape may move: those that open by default (the rest, like the
    // Barrett spread, stay).
    let tree = &robot.tree;
    let moving: Vec<usize> = (0..hand.joints.len())
        .filter(|&k| hand.open_from[k] != crate::hand::OpenFrom::Kept)
        .collect();
    let values: Vec<Vec<Real>> = moving
        .iter()
        .map(|&k| {
            let j = tree.frozen_joint(&hand.joints[k]).expect("a hand joint");
            (0..5)
                .map(|i| j.lower + (j.upper - j.lower) * i as Real / 4.0)
                .collect()
        })
        .collect();
    let total: usize = values.iter().map(Vec::len).product();
    for mut idx in 0..total {
        let mut open = hand.preshape.clone();
        for (m, &k) in moving.iter().enumerate() {
            open[k] = values[m][idx % values[m].len()];
            idx /= values[m].len();
        }
        if let Some(o) = works(&open, &mut cd) {
            return Some((open, o));
        }
    }
    None
}

/// Points of the handle link's shapes in the handle frame (corners, rims, hull vertices).
fn handle_points(problem: &Problem) -> Result<Vec<Point3<Real>>> {
    use parry3d_f64::shape::TypedShape;
    let link = &problem.object.tree.links[problem.object.handle];
    let mut pts = Vec::new();
    for c in &link.colliders {
        let l = &c.local;
        let mut push = |p: Point3<Real>| pts.push(l * p);
        let ring = |h: Real, r: Real, push: &mut dyn FnMut(Point3<Real>)| {
            for k in 0..8 {
                let a = k as Real * std::f64::consts::TAU / 8.0;
                for y in [-h, h] {
                    push(Point3::new(r * a.cos(), y, r * a.sin()));
                }
            }
        };
        match c.shape.as_typed_shape() {
            TypedShape::Cuboid(b) => {
                let h = b.half_extents;
                for i in 0..8 {
                    let s = |bit: usize| if i >> bit & 1 == 1 { 1.0 } else { -1.0 };
                    push(Point3::new(s(0) * h.x, s(1) * h.y, s(2) * h.z));
                }
            }
            TypedShape::Cylinder(y) => ring(y.half_height, y.radius, &mut push),
            TypedShape::Capsule(y) => ring(y.half_height(), y.radius, &mut push),
            TypedShape::Ball(b) => {
                for k in 0..3 {
                    for s in [-1.0, 1.0] {
                        let mut v = Vector3::zeros();
                        v[k] = s * b.radius;
                        push(Point3::from(v));
                    }
                }
            }
            TypedShape::ConvexPolyhedron(p) => p.points().iter().for_each(|q| push(*q)),
            TypedShape::TriMesh(m) => m.vertices().iter().for_each(|q| push(*q)),
            _ => push(Point3::origin()),
        }
    }
    if pts.is_empty() {
        return Err(Error::Invalid {
            what: format!("object handle link `{}`", link.name),
            message: "has no collision geometry: a seed grasp is proposed around the handle's shapes; give the link a <collision> element".into(),
        });
    }
    Ok(pts)
}

/// `g` with its translation rounded to 1e-9 m and its quaternion's components to 1e-12.
fn snap(g: &Pose) -> Pose {
    let r = |v: Real, per: Real| (v * per).round() / per + 0.0;
    let t = g.translation.vector;
    let q = g.rotation.quaternion();
    Pose::from_parts(
        Translation3::new(r(t.x, 1e9), r(t.y, 1e9), r(t.z, 1e9)),
        UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            r(q.w, 1e12),
            r(q.i, 1e12),
            r(q.j, 1e12),
            r(q.k, 1e12),
        )),
    )
}

/// The 24 rotations that map the coordinate axes onto themselves.
fn cube_rotations() -> Vec<Matrix3<Real>> {
    let mut out = Vec::with_capacity(24);
    let axes: Vec<Vector3<Real>> = (0..3)
        .flat_map(|k| {
            [1.0, -1.0].map(|s| {
                let mut v = Vector3::zeros();
                v[k] = s;
                v
            })
        })
        .collect();
    for x in &axes {
        for y in &axes {
            if x.dot(y).abs() < 0.5 {
                out.push(Matrix3::from_columns(&[*x, *y, x.cross(y)]));
            }
        }
    }
    out
}

/// The best proposal at the default options: the seed a problem without a hand-written one
/// uses (a scene file without `[seed_grasp]`, Python's `Scene.from_models` without
/// `seed_grasp`). An error says how far the search got when nothing passes.
pub fn best(problem: &Problem, grasps: &GraspOptions) -> Result<Pose> {
    let p = propose(
        problem,
        grasps,
        &SeedOptions {
            top: 1,
            ..SeedOptions::default()
        },
    )?;
    p.candidates.first().map(|c| c.grasp).ok_or_else(|| Error::Invalid {
        what: "seed grasp".into(),
        message: format!(
            "none given, and none could be proposed: of {} hand poses backed off from the handle, {} cage at the start, {} along the task and robustly, {} are reachable from the base; give one",
            p.backed_off, p.caged, p.robust, p.reachable
        ),
    })
}

/// The ranking of proposals, best first: task coverage, then robustness, then the distance
/// from the handle's centre.
pub fn rank(a: &SeedCandidate, b: &SeedCandidate) -> std::cmp::Ordering {
    b.coverage
        .total_cmp(&a.coverage)
        .then(b.robust.cmp(&a.robust))
        .then(a.offset.total_cmp(&b.offset))
}

/// How many of `copies` copies of `g`, jittered twice as far as the grasp set's robustness
/// test jitters (so that grasps that all pass it still rank), cage at the task's start.
/// The same measure ranks the proposals and compares them with a hand-written seed.
pub fn robustness(
    problem: &Problem,
    g: &Pose,
    grasps: &GraspOptions,
    copies: usize,
    seed: u64,
) -> usize {
    let wide = RobustOptions {
        copies: 1,
        translation: 2.0 * grasps.robust.translation,
        quaternion: 2.0 * grasps.robust.quaternion,
        ..grasps.robust.clone()
    };
    let mut rng = Pcg64Mcg::seed_from_u64(seed ^ 0x5EED);
    let mut cd = problem.world.data();
    (0..copies)
        .filter(|_| {
            robust_test(
                &problem.world,
                g,
                &problem.start,
                &grasps.cage,
                &wide,
                &mut rng,
                &mut cd,
            )
        })
        .count()
}

/// Proposes seed grasps for the problem's hand and handle (see the module docs). The
/// cage and robustness tests are `grasps`'s, so a proposed seed passes the filters its
/// grasp set is grown with.
pub fn propose(
    problem: &Problem,
    grasps: &GraspOptions,
    opts: &SeedOptions,
) -> Result<SeedProposal> {
    opts.validate()?;
    grasps.validate()?;
    crate::caging::check_hand_geometry(&problem.world)?;
    let pts = handle_points(problem)?;
    let n = pts.len() as Real;
    let c = pts.iter().fold(Point3::origin(), |s, p| s + p.coords / n);
    let cov = pts.iter().fold(Matrix3::zeros(), |m, p| {
        let d = p - c;
        m + d * d.transpose()
    });
    let eig = SymmetricEigen::new(cov);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&i, &j| eig.eigenvalues[j].total_cmp(&eig.eigenvalues[i]));
    let axis = |k: usize| eig.eigenvectors.column(order[k]).normalize();
    let (bar, e1) = (axis(0), axis(1));
    let length = pts
        .iter()
        .map(|p| (p - c).dot(&bar))
        .fold((Real::MAX, Real::MIN), |(a, b), t| (a.min(t), b.max(t)));
    let length = length.1 - length.0;
    // Directions from the handle to the hand: around the bar, and along it both ways.
    let mut dirs: Vec<Vector3<Real>> = (0..opts.around)
        .map(|k| {
            let a = k as Real * std::f64::consts::TAU / opts.around as Real;
            e1 * a.cos() + bar.cross(&e1) * a.sin()
        })
        .collect();
    dirs.extend([bar, -bar]);
    let slides: Vec<Real> = (0..opts.slides)
        .map(|i| {
            if opts.slides == 1 {
                0.0
            } else {
                (i as Real / (opts.slides - 1) as Real - 0.5) * 0.5 * length
            }
        })
        .collect();
    // Where the lines pass: the handle's centre slid along the bar, and, for a handle of
    // several shapes, each shape's centre (a lever's return, a knob's neck: where fingers
    // fit between the handle's parts).
    let mut anchors: Vec<Point3<Real>> = slides.iter().map(|&s| c + bar * s).collect();
    let link = &problem.object.tree.links[problem.object.handle];
    if link.colliders.len() > 1 {
        for col in &link.colliders {
            let p = Point3::from(col.local.translation.vector);
            if !anchors.iter().any(|a| (a - p).norm() < 0.005) {
                anchors.push(p);
            }
        }
    }
    let e2 = bar.cross(&e1);
    let across: Vec<Vector3<Real>> = [e1, e2]
        .iter()
        .flat_map(|e| {
            let (lo, hi) = pts
                .iter()
                .map(|p| (p - c).dot(e))
                .fold((Real::MAX, Real::MIN), |(a, b), t| (a.min(t), b.max(t)));
            let q = 0.25 * (hi - lo);
            [e * q, -e * q]
        })
        .collect();
    let cube = cube_rotations();
    let mut lines = Vec::new();
    for (di, d) in dirs.iter().enumerate() {
        // A frame whose x is the direction and whose y is the bar (or e1 along the bar).
        let second = if di >= opts.around { e1 } else { bar };
        let f = Matrix3::from_columns(&[*d, second, d.cross(&second)]);
        for r in &cube {
            for a in &anchors {
                lines.push((*d, f * r, *a));
                // Along the bar, also beside each anchor: a quarter of the handle's
                // extent across the bar each way (a finger between a lever and the door).
                if di >= opts.around {
                    for off in &across {
                        lines.push((*d, f * r, a + off));
                    }
                }
            }
        }
    }
    let steps = (opts.reach / opts.step).round() as i64;
    let world = &*problem.world;
    let start = problem.start.clone();
    // Where a proposal must cage besides the start: the middle of the path (by arc length),
    // every waypoint and the goal.
    let path = problem.path();
    let mut checkpoints = vec![path.at_fraction(0.5)];
    checkpoints.extend(path.points()[1..].iter().cloned());
    let task_start = problem
        .object
        .task_frame(&start, &mut problem.object.data());
    // Stage 1 (per line, in parallel): back off to free, cage at the start.
    let found: Vec<(usize, usize, Vec<Pose>)> = lines
        .par_iter()
        .map(|(d, rot, anchor)| {
            let mut cd = world.data();
            let mut rng = Pcg64Mcg::seed_from_u64(opts.seed);
            let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*rot));
            let at = |t: Real| {
                let p = anchor + d * t;
                Pose::from_parts(Translation3::from(p.coords), q)
            };
            let mut hit_prev: Option<bool> = None;
            let (mut tried, mut backed) = (0usize, 0usize);
            let mut caged = Vec::new();
            // From the far side through the handle: a free pose right after a contact,
            // and a free pose right before one, are both backed off from the handle.
            let mut prev: Option<Pose> = None;
            for i in -steps..=steps {
                let g = at(i as Real * opts.step);
                tried += 1;
                let hit = world.hand_in_collision(&(task_start * g), &start, false, &mut cd);
                let mut test = |g: &Pose| {
                    backed += 1;
                    if cage_test(world, g, &start, &grasps.cage, &mut rng, &mut cd).caged {
                        caged.push(*g);
                    }
                };
                match (hit_prev, hit) {
                    (Some(true), false) => test(&g),
                    (Some(false), true) => {
                        if let Some(p) = prev {
                            test(&p)
                        }
                    }
                    _ => {}
                }
                hit_prev = Some(hit);
                prev = Some(g);
            }
            (tried, backed, caged)
        })
        .collect();
    let tried = found.iter().map(|f| f.0).sum();
    let backed_off = found.iter().map(|f| f.1).sum();
    // Rounded (1 nm, 1e-12 per quaternion component) so that a written seed reads back
    // as the pose tested below; the start is tested again with it.
    let mut caged: Vec<Pose> = found
        .into_iter()
        .flat_map(|f| f.2)
        .map(|g| snap(&g))
        .collect();
    // Near-duplicates (5 mm, 0.1 rad) count once.
    let mut distinct: Vec<Pose> = Vec::new();
    caged.sort_by(|a, b| {
        (a.translation.vector - c.coords)
            .norm()
            .total_cmp(&(b.translation.vector - c.coords).norm())
    });
    for g in caged {
        if !distinct.iter().any(|h| {
            (h.translation.vector - g.translation.vector).norm() < 0.005
                && h.rotation.angle_to(&g.rotation) < 0.1
        }) {
            distinct.push(g);
        }
    }
    let n_caged = distinct.len();
    // Stage 2: cages at the middle, every waypoint and the goal; robust.
    let robust: Vec<Pose> = distinct
        .par_iter()
        .filter(|g| {
            let mut cd = world.data();
            let mut rng = Pcg64Mcg::seed_from_u64(opts.seed);
            checkpoints
                .iter()
                .all(|rho| cage_test(world, g, rho, &grasps.cage, &mut rng, &mut cd).caged)
                && robust_test(
                    world,
                    g,
                    &start,
                    &grasps.cage,
                    &grasps.robust,
                    &mut rng,
                    &mut cd,
                )
        })
        .copied()
        .collect();
    let n_robust = robust.len();
    // Stage 2b: the hand gets in (opens at the grasp and backs off with the open hand).
    let robust: Vec<Pose> = robust
        .into_par_iter()
        .filter(|g| entry(problem, g, &start, opts.approach, false).is_some())
        .collect();
    let n_enterable = robust.len();
    // Stage 3: reachable at the start; coverage of the levels; robustness count.
    let ik = problem.ik()?;
    // At most 64 levels, evenly spaced: a fine task step must not make the proposal (run
    // at load for a scene without a seed) cost one IK solve per level per candidate.
    let levels = {
        let all = problem.levels();
        let n = all.len();
        if n <= MAX_COVERAGE_LEVELS {
            all
        } else {
            (0..MAX_COVERAGE_LEVELS)
                .map(|i| all[i * (n - 1) / (MAX_COVERAGE_LEVELS - 1)].clone())
                .collect()
        }
    };
    let base = problem.base_pose;
    let mut ranked: Vec<SeedCandidate> = robust
        .par_iter()
        .filter_map(|g| {
            let mut ws = IkWorkspace::new(&problem.robot);
            let mut kd = problem.object.data();
            let mut cd = world.data();
            let mut out = vec![0.0; problem.robot.dof()];
            let mut near = problem.home.clone();
            let mut reached = 0usize;
            for (i, rho) in levels.iter().enumerate() {
                let target = base.inverse() * problem.grasp_in_world(g, rho, &mut kd);
                let mut accept = collision_free(world, &base, rho, &mut cd);
                let ok = ik
                    .solve_near(&target, &near, &mut ws, &mut accept, &mut out)
                    .solved;
                if i == 0 && !ok {
                    return None;
                }
                if ok {
                    reached += 1;
                    near.copy_from_slice(&out);
                }
            }
            let robust = robustness(problem, g, grasps, opts.robust_copies, opts.seed);
            Some(SeedCandidate {
                grasp: *g,
                coverage: reached as Real / levels.len() as Real,
                robust,
                offset: (g.translation.vector - c.coords).norm(),
                preshape: Default::default(),
            })
        })
        .collect();
    let reachable = ranked.len();
    ranked.sort_by(rank);
    ranked.truncate(opts.top);
    Ok(SeedProposal {
        candidates: ranked,
        tried,
        backed_off,
        caged: n_caged,
        robust: n_robust,
        enterable: n_enterable,
        reachable,
    })
}
