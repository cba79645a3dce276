//! Inverse kinematics: every solution, the nearest solution, null-space samples.
//!
//! Entry points: [`Ik::new`] (picks the closed form when the arm allows it, else the numeric
//! solver), the [`IkSolver`] trait (`solve_near`, `solve_all`, `sample`), [`IkOptions`] (every
//! default documented), [`IkWorkspace`] (per-thread scratch), [`Solutions`] (a reusable flat
//! buffer of joint vectors), [`collision_free`] (the filter that makes any call
//! collision-aware), [`Reach`] (the ball of reachable tip positions both solvers check first).
//!
//! Targets are tip poses **in the robot's base frame** (world targets: `base.inverse() * T`).
//! An unreachable pose is a result (`IkReport { solved: false, .. }` with the residual), not
//! an error. Seeds outside the joint limits are clamped into them.

mod analytic;
mod numeric;
mod seeds;
pub mod subproblems;

pub use analytic::SphericalWristIk;
pub use numeric::NumericIk;
pub use seeds::SeedTable;

use std::sync::Arc;

use rand_pcg::Pcg64Mcg;
use serde::{Deserialize, Serialize};

use crate::collision::{CollisionData, CollisionWorld};
use crate::error::{Error, Result, check_finite};
use crate::math::{Pose, Real};
use crate::model::{KinData, RobotModel};

/// Which solver [`Ik::new`] builds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SolverKind {
    /// The closed form when the kinematics allow it, else numeric.
    #[default]
    Auto,
    /// Always the numeric solver.
    Numeric,
    /// The closed form, or an error saying why the arm does not allow it.
    Analytic,
}

/// Options of the solvers. Defaults in brackets.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IkOptions {
    /// [auto] Which solver to use.
    pub solver: SolverKind,
    /// [1e-6] Position tolerance (m).
    pub position_tolerance: Real,
    /// [1e-6] Orientation tolerance (rad).
    pub orientation_tolerance: Real,
    /// [60] Iterations of one numeric attempt.
    pub max_iterations: usize,
    /// [100] Numeric attempts after the seed fails: from the [`SeedTable`]'s nearest
    /// entries (up to 8), then from random configurations.
    pub max_restarts: usize,
    /// [none: chosen] Joints held fixed and swept for a redundant arm (names); by default the
    /// one joint whose fixing leaves a closed-form 6R arm, else the third joint.
    pub free_joints: Option<Vec<String>>,
    /// [0.04] Step (rad) at which free joints are swept by `solve_all`.
    pub free_step: Real,
    /// [1e-4] Solutions closer than this (max joint difference, rad) are one solution.
    pub dedup_tolerance: Real,
    /// [0.25] Largest change of a free joint (rad) that `sample` draws around `q_near`.
    pub sample_radius: Real,
    /// [24] Numeric attempts per free-joint value in `solve_all` (6-DOF numeric: 24 × 8).
    pub all_attempts: usize,
    /// [none: the whole range] How far from the seed (rad) `solve_near` sweeps a free joint.
    pub near_window: Option<Real>,
    /// [none] The largest distance ‖q − seed‖ of a solution `solve_near` and `sample` return
    /// (the planners set it to their continuity bound, beyond which no answer is of use).
    pub near_limit: Option<Real>,
    /// [true] A closed-form solver with a swept free joint falls back to the numeric solver
    /// when the sweep finds nothing (a self-motion range narrower than `free_step`).
    pub numeric_fallback: bool,
    /// [16] Free-joint values `sample` draws before it gives up (closed form).
    pub sample_tries: usize,
    /// [true] The numeric `solve_near` restarts first from the [`SeedTable`]'s entries
    /// nearest the target; false: from random configurations only.
    pub seed_table: bool,
}

impl Default for IkOptions {
    fn default() -> Self {
        IkOptions {
            solver: SolverKind::Auto,
            position_tolerance: 1e-6,
            orientation_tolerance: 1e-6,
            max_iterations: 60,
            max_restarts: 100,
            free_joints: None,
            free_step: 0.04,
            dedup_tolerance: 1e-4,
            sample_radius: 0.25,
            all_attempts: 24,
            near_window: None,
            near_limit: None,
            numeric_fallback: true,
            sample_tries: 16,
            seed_table: true,
        }
    }
}

impl IkOptions {
    /// Refuses out-of-range values, naming the allowed range.
    pub fn validate(&self) -> Result<()> {
        let check = |name: &str, v: Real, lo: Real, hi: Real| {
            crate::error::check_range("<ik options>", name, v, lo, hi)
        };
        check("position_tolerance", self.position_tolerance, 1e-12, 1e-2)?;
        check(
            "orientation_tolerance",
            self.orientation_tolerance,
            1e-12,
            1e-1,
        )?;
        check("free_step", self.free_step, 1e-4, 1.0)?;
        check("dedup_tolerance", self.dedup_tolerance, 0.0, 0.1)?;
        check(
            "sample_radius",
            self.sample_radius,
            0.0,
            std::f64::consts::PI,
        )?;
        check("max_iterations", self.max_iterations as Real, 1.0, 1e6)?;
        if let Some(w) = self.near_window {
            check("near_window", w, 0.0, 100.0)?;
        }
        if let Some(w) = self.near_limit {
            check("near_limit", w, 0.0, 100.0)?;
        }
        Ok(())
    }
}

/// What a call found. `solved == false` is "no solution"; the residual is the best attempt's.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct IkReport {
    pub solved: bool,
    /// Number of solutions written (1 for `solve_near`/`sample` when solved).
    pub solutions: usize,
    /// Position error of the returned (or best) configuration (m).
    pub position_error: Real,
    /// Orientation error of the returned (or best) configuration (rad).
    pub orientation_error: Real,
    /// Numeric iterations spent (0 for the closed form).
    pub iterations: usize,
}

impl IkReport {
    fn failed(position_error: Real, orientation_error: Real, iterations: usize) -> Self {
        IkReport {
            solved: false,
            solutions: 0,
            position_error,
            orientation_error,
            iterations,
        }
    }
}

/// Joint vectors in one flat buffer (reused across calls: no allocation once warm).
#[derive(Debug, Clone, Default)]
pub struct Solutions {
    dof: usize,
    data: Vec<Real>,
}

impl Solutions {
    pub fn new(dof: usize) -> Self {
        Solutions {
            dof,
            data: Vec::new(),
        }
    }
    pub fn len(&self) -> usize {
        self.data.len().checked_div(self.dof).unwrap_or(0)
    }
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }
    pub fn clear(&mut self) {
        self.data.clear();
    }
    pub fn get(&self, i: usize) -> &[Real] {
        &self.data[i * self.dof..(i + 1) * self.dof]
    }
    pub fn iter(&self) -> impl Iterator<Item = &[Real]> {
        self.data.chunks(self.dof.max(1))
    }
    /// Adds `q` unless a stored solution is within `tol` in every joint; returns whether added.
    pub fn push_distinct(&mut self, q: &[Real], tol: Real) -> bool {
        if self
            .iter()
            .any(|s| s.iter().zip(q).all(|(a, b)| (a - b).abs() <= tol))
        {
            return false;
        }
        self.data.extend_from_slice(q);
        true
    }
}

/// Per-thread scratch space of the solvers.
#[derive(Debug, Clone)]
pub struct IkWorkspace {
    pub(crate) kin: KinData,
    pub(crate) q: Vec<Real>,
    pub(crate) trial: Vec<Real>,
    pub(crate) best: Vec<Real>,
    pub(crate) scratch: Solutions,
    pub(crate) jac: nalgebra::Matrix6xX<Real>,
}

impl IkWorkspace {
    pub fn new(model: &RobotModel) -> Self {
        let n = model.dof();
        IkWorkspace {
            kin: model.data(),
            q: vec![0.0; n],
            trial: vec![0.0; n],
            best: vec![0.0; n],
            scratch: Solutions::new(n),
            jac: nalgebra::Matrix6xX::zeros(n),
        }
    }
}

/// A filter on solutions (e.g. collision-free); `&mut |_| true` accepts all.
pub type Accept<'a> = dyn FnMut(&[Real]) -> bool + 'a;

/// The solvers' common face.
pub trait IkSolver: Send + Sync {
    /// The robot solved for.
    fn model(&self) -> &RobotModel;

    /// The accepted solution closest to `seed` (in joint space), written into `out`. The
    /// closed form compares every branch; the numeric solver returns the first accepted
    /// solution of its restarts, which start nearest the seed first.
    fn solve_near(
        &self,
        target: &Pose,
        seed: &[Real],
        ws: &mut IkWorkspace,
        accept: &mut Accept<'_>,
        out: &mut [Real],
    ) -> IkReport;

    /// Every distinct accepted solution within the limits (free joints of a redundant arm
    /// swept at `free_step`), appended to `out` after clearing it.
    fn solve_all(
        &self,
        target: &Pose,
        ws: &mut IkWorkspace,
        accept: &mut Accept<'_>,
        out: &mut Solutions,
    ) -> IkReport;

    /// A random accepted solution in the null space near `near` (free joints moved by at most
    /// `sample_radius`), written into `out`.
    fn sample(
        &self,
        target: &Pose,
        near: &[Real],
        rng: &mut Pcg64Mcg,
        ws: &mut IkWorkspace,
        accept: &mut Accept<'_>,
        out: &mut [Real],
    ) -> IkReport;
}

/// A filter accepting configurations in which the robot (at `base`) is collision-free with
/// the object at `rho`.
pub fn collision_free<'a>(
    world: &'a CollisionWorld,
    base: &'a Pose,
    rho: &'a [Real],
    data: &'a mut CollisionData,
) -> impl FnMut(&[Real]) -> bool + 'a {
    move |q| !world.in_collision(base, q, rho, data)
}

/// A ball that holds every tip position the arm can reach (base frame): centred on the first
/// joint's origin, which no joint moves (a revolute joint turns about an axis through its
/// origin), with the sum of the distances between consecutive joint origins and from the
/// last to the tip as its radius. Those distances are fixed by the links between the joints,
/// whatever the joint values; a prismatic joint adds its longest travel. A target outside
/// is a proof that no configuration reaches it, made in a few flops: both solvers check it
/// before anything else.
///
/// A second ball, tighter on most targets, holds the last joint's origin: a revolute joint's
/// origin lies on its axis, so it is fixed in the tip's frame too, and a tip target places
/// it exactly. Its radius leaves out the last joint's distance to the tip, which the first
/// ball has to allow in every direction (the Panda: 0.21 m of 1.09).
#[derive(Debug, Clone, Copy)]
pub struct Reach {
    pub centre: crate::math::Vec3,
    pub radius: Real,
    /// The last joint's origin in the tip's frame and the radius of its ball about `centre`
    /// (none when the last joint is prismatic, whose origin moves in the tip's frame).
    pub last_joint: Option<(crate::math::Vec3, Real)>,
}

impl Reach {
    /// The ball of `model` (its joints at zero, the frozen ones where the model holds them).
    pub fn of(model: &RobotModel) -> Reach {
        let mut kin = model.data();
        let q = vec![0.0; model.dof()];
        let tip = model.tip_kinematics(&q, &Pose::identity(), &mut kin);
        let origins: Vec<crate::math::Vec3> = model
            .tree
            .active
            .iter()
            .map(|j| kin.poses[j.link].translation.vector)
            .chain(std::iter::once(tip.translation.vector))
            .collect();
        let travel: Real = model
            .tree
            .active
            .iter()
            .filter(|j| j.kind == crate::model::JointKind::Prismatic)
            .map(|j| j.lower.abs().max(j.upper.abs()))
            .sum();
        let links: Vec<Real> = origins.windows(2).map(|w| (w[1] - w[0]).norm()).collect();
        let n = links.len();
        let last_joint = model
            .tree
            .active
            .last()
            .filter(|j| j.kind != crate::model::JointKind::Prismatic)
            .map(|_| {
                let local =
                    tip.inverse_transform_vector(&(origins[n - 1] - tip.translation.vector));
                (local, links[..n - 1].iter().sum::<Real>() + travel)
            });
        Reach {
            centre: origins[0],
            radius: links.iter().sum::<Real>() + travel,
            last_joint,
        }
    }

    /// How far beyond the balls a tip target (base frame) lies; positive: out of reach.
    pub fn excess(&self, target: &Pose) -> Real {
        let tip = (target.translation.vector - self.centre).norm() - self.radius;
        match self.last_joint {
            Some((local, radius)) => {
                let o = target.translation.vector + target.rotation * local;
                tip.max((o - self.centre).norm() - radius)
            }
            None => tip,
        }
    }

    /// The failure report for a target beyond the ball by more than `tolerance`, if it is.
    pub(crate) fn refuse(&self, target: &Pose, tolerance: Real) -> Option<IkReport> {
        let e = self.excess(target);
        (e > tolerance + 1e-9).then(|| IkReport::failed(e, Real::INFINITY, 0))
    }
}

/// The solver chosen for a robot: closed form when possible (and asked), else numeric.
pub enum Ik {
    Analytic(Box<SphericalWristIk>),
    Numeric(Box<NumericIk>),
}

impl Ik {
    /// Builds the solver that `opts.solver` asks for.
    pub fn new(model: Arc<RobotModel>, opts: &IkOptions) -> Result<Self> {
        opts.validate()?;
        if model.dof() < 6 {
            return Err(crate::error::needs_six_joints(
                &model.tree.source,
                &model.tree.name,
                model.dof(),
            ));
        }
        let free = free_joint_indices(&model, opts)?;
        // Numeric default for a redundant arm: the third joint onwards (dof - 6 of them).
        let numeric_free = || -> Vec<usize> { (2..2 + model.dof() - 6).collect() };
        match opts.solver {
            SolverKind::Numeric => Ok(Ik::Numeric(Box::new(NumericIk::new(
                model.clone(),
                opts.clone(),
                free.unwrap_or_else(numeric_free),
            )))),
            SolverKind::Analytic => {
                let free =
                    free.unwrap_or_else(|| analytic::choose_free(&model).unwrap_or_default());
                SphericalWristIk::new(model.clone(), opts.clone(), free)
                    .map(|s| Ik::Analytic(Box::new(s)))
                    .map_err(|why| Error::Model {
                        file: model.tree.source.clone(),
                        element: "chain",
                        name: model.tree.name.clone(),
                        message: format!("has no closed-form solver: {why}"),
                    })
            }
            SolverKind::Auto => {
                let chosen = free.clone().or_else(|| analytic::choose_free(&model));
                if let Some(f) = chosen
                    && let Ok(s) = SphericalWristIk::new(model.clone(), opts.clone(), f)
                {
                    return Ok(Ik::Analytic(Box::new(s)));
                }
                Ok(Ik::Numeric(Box::new(NumericIk::new(
                    model.clone(),
                    opts.clone(),
                    free.unwrap_or_else(numeric_free),
                ))))
            }
        }
    }

    /// "analytic" or "numeric".
    pub fn kind(&self) -> &'static str {
        match self {
            Ik::Analytic(_) => "analytic",
            Ik::Numeric(_) => "numeric",
        }
    }

    /// The free joints (indices into q).
    pub fn free_joints(&self) -> &[usize] {
        match self {
            Ik::Analytic(s) => s.free(),
            Ik::Numeric(s) => s.free(),
        }
    }

    fn inner(&self) -> &dyn IkSolver {
        match self {
            Ik::Analytic(s) => s.as_ref(),
            Ik::Numeric(s) => s.as_ref(),
        }
    }
}

impl std::fmt::Debug for Ik {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Ik")
            .field("kind", &self.kind())
            .field("free_joints", &self.free_joints())
            .finish()
    }
}

impl IkSolver for Ik {
    fn model(&self) -> &RobotModel {
        self.inner().model()
    }
    fn solve_near(
        &self,
        target: &Pose,
        seed: &[Real],
        ws: &mut IkWorkspace,
        accept: &mut Accept<'_>,
        out: &mut [Real],
    ) -> IkReport {
        self.inner().solve_near(target, seed, ws, accept, out)
    }
    fn solve_all(
        &self,
        target: &Pose,
        ws: &mut IkWorkspace,
        accept: &mut Accept<'_>,
        out: &mut Solutions,
    ) -> IkReport {
        self.inner().solve_all(target, ws, accept, out)
    }
    fn sample(
        &self,
        target: &Pose,
        near: &[Real],
        rng: &mut Pcg64Mcg,
        ws: &mut IkWorkspace,
        accept: &mut Accept<'_>,
        out: &mut [Real],
    ) -> IkReport {
        self.inner().sample(target, near, rng, ws, accept, out)
    }
}

fn free_joint_indices(model: &RobotModel, opts: &IkOptions) -> Result<Option<Vec<usize>>> {
    let Some(names) = &opts.free_joints else {
        return Ok(None);
    };
    let joints = model.tree.joint_names();
    let mut out = Vec::new();
    for n in names {
        let i = joints
            .iter()
            .position(|j| j == n)
            .ok_or_else(|| Error::UnknownName {
                file: model.tree.source.clone(),
                kind: "planned joint (ik free joint)",
                name: n.clone(),
                known: joints.clone(),
            })?;
        out.push(i);
    }
    if model.dof() - out.len() != 6 {
        return Err(Error::Invalid {
            what: "ik.free_joints".into(),
            message: format!(
                "{} planned joints minus {} free joints leaves {}; it must leave 6",
                model.dof(),
                out.len(),
                model.dof() - out.len()
            ),
        });
    }
    Ok(Some(out))
}

/// Checks a target pose and a seed before solving.
pub fn check_inputs(model: &RobotModel, target: &Pose, seed: Option<&[Real]>) -> Result<()> {
    let t = target.translation.vector;
    let q = target.rotation.coords;
    check_finite(
        "<argument>",
        "ik target",
        &[t.x, t.y, t.z, q.x, q.y, q.z, q.w],
    )?;
    if let Some(s) = seed {
        model.tree.check_q(s, "ik seed")?;
    }
    Ok(())
}

/// Position and orientation error between the tip at `q` and `target` (base frame).
pub(crate) fn pose_error(
    model: &RobotModel,
    q: &[Real],
    target: &Pose,
    kin: &mut KinData,
) -> (Real, Real) {
    let tip = model.tip_kinematics(q, &Pose::identity(), kin);
    let dp = (target.translation.vector - tip.translation.vector).norm();
    let dr = (target.rotation * tip.rotation.inverse()).angle();
    (dp, dr)
}

/// Clamps `q` into the limits (continuous joints: wrapped into [-π, π]).
pub(crate) fn clamp_into_limits(model: &RobotModel, q: &mut [Real]) {
    for (v, j) in q.iter_mut().zip(&model.tree.active) {
        if j.kind == crate::model::JointKind::Continuous {
            *v = wrap_pi(*v);
        } else {
            *v = v.clamp(j.lower, j.upper);
        }
    }
}

pub(crate) fn wrap_pi(a: Real) -> Real {
    let t = std::f64::consts::TAU;
    let y = a + std::f64::consts::PI;
    // `rem_euclid` returns a value already in [0, 2π) unchanged: skip its division (the
    // result is bit for bit the same).
    let r = if (0.0..t).contains(&y) {
        y
    } else {
        y.rem_euclid(t)
    };
    let mut x = r - std::f64::consts::PI;
    if x <= -std::f64::consts::PI {
        x += t;
    }
    x
}

/// Squared joint-space distance.
pub(crate) fn dist2(a: &[Real], b: &[Real]) -> Real {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The shortcut in `wrap_pi` gives the same bits as the plain formula, in range and out.
    #[test]
    fn wrap_pi_is_the_plain_formula_bit_for_bit() {
        let plain = |a: Real| {
            let t = std::f64::consts::TAU;
            let mut x = (a + std::f64::consts::PI).rem_euclid(t) - std::f64::consts::PI;
            if x <= -std::f64::consts::PI {
                x += t;
            }
            x
        };
        let pi = std::f64::consts::PI;
        let mut values = vec![
            0.0,
            -0.0,
            pi,
            -pi,
            2.0 * pi,
            -2.0 * pi,
            1e-300,
            -1e-300,
            40.0,
        ];
        for k in -3000..=3000 {
            let a = k as Real * 0.00731;
            values.extend([a, a.next_up(), a.next_down()]);
        }
        for e in [pi, -pi, 3.0 * pi, -3.0 * pi] {
            values.extend([e.next_up(), e.next_down()]);
        }
        for a in values {
            assert_eq!(wrap_pi(a).to_bits(), plain(a).to_bits(), "{a:e}");
        }
        assert!(wrap_pi(Real::NAN).is_nan());
    }
}
