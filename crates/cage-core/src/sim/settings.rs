//! The simulation's settings (a scene's `[sim]` table), always compiled so that scene files
//! parse the same with or without the `sim` feature.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result, check_range};
use crate::math::Real;
use crate::problem::Problem;

/// How a plan is played in physics. Defaults in brackets.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimSettings {
    /// [0.004] Physics time step (s).
    pub dt: Real,
    /// [false] Gravity (-9.81 m/s² along world z) on the object; the arm's servos compensate
    /// the arm's own weight, as arm controllers do (not counted against the torque limits).
    /// Off: the paper's quasi-static setting.
    pub gravity: bool,
    /// [2.0] Viscous damping of the object's task joints (N·m·s/rad or N·s/m).
    pub damping: Real,
    /// [0.3] Coulomb friction coefficient of every contact.
    pub friction: Real,
    /// Torque (force) limit per planned joint, by joint name, overriding the URDF's `effort`.
    pub effort: BTreeMap<String, Real>,
    /// [50.0] The limit of a joint whose URDF gives no `effort` (N·m or N).
    pub default_effort: Real,
    /// [1e5] The joint position servos' stiffness (1/s², per unit of joint inertia: about
    /// 50 Hz); their damping is critical (2·√stiffness). Their torque is limited by the
    /// joint's effort.
    pub stiffness: Real,
    /// [1000.0] Density of the robot's links (kg/m³; the URDFs carry no inertias we use).
    pub robot_density: Real,
    /// [500.0] Density of the object's links (kg/m³).
    pub object_density: Real,
    /// [0.5] Time the last targets are held after the trajectory ends (s).
    pub settle: Real,
    /// [5°] Success: a revolute task joint within this of its goal (rad).
    pub angle_tolerance: Real,
    /// [0.02] Success: a prismatic task joint within this of its goal (m).
    pub distance_tolerance: Real,
}

impl Default for SimSettings {
    fn default() -> Self {
        SimSettings {
            dt: 0.004,
            gravity: false,
            damping: 2.0,
            friction: 0.3,
            effort: BTreeMap::new(),
            default_effort: 50.0,
            stiffness: 1e5,
            robot_density: 1000.0,
            object_density: 500.0,
            settle: 0.5,
            angle_tolerance: 5.0_f64.to_radians(),
            distance_tolerance: 0.02,
        }
    }
}

impl SimSettings {
    /// Refuses out-of-range values and efforts for joints the robot does not have.
    pub fn validate(&self, problem: &Problem) -> Result<()> {
        let f = "[sim]";
        check_range(f, "dt", self.dt, 1e-5, 0.02)?;
        check_range(f, "damping", self.damping, 0.0, 1e6)?;
        check_range(f, "friction", self.friction, 0.0, 10.0)?;
        check_range(f, "default_effort", self.default_effort, 1e-6, 1e7)?;
        check_range(f, "stiffness", self.stiffness, 1.0, 1e7)?;
        check_range(f, "robot_density", self.robot_density, 1.0, 1e5)?;
        check_range(f, "object_density", self.object_density, 1.0, 1e5)?;
        check_range(f, "settle", self.settle, 0.0, 60.0)?;
        check_range(f, "angle_tolerance", self.angle_tolerance, 1e-6, 3.2)?;
        check_range(f, "distance_tolerance", self.distance_tolerance, 1e-6, 10.0)?;
        let names = problem.robot.tree.joint_names();
        for (name, &v) in &self.effort {
            if !names.contains(name) {
                return Err(Error::Invalid {
                    what: format!("[sim] effort.{name}"),
                    message: format!("the robot has no planned joint `{name}` (joints: {names:?})"),
                });
            }
            check_range(f, &format!("effort.{name}"), v, 1e-6, 1e7)?;
        }
        Ok(())
    }

    /// The torque (force) limit of every planned joint, in order.
    pub fn efforts(&self, problem: &Problem) -> Vec<Real> {
        problem
            .robot
            .tree
            .active
            .iter()
            .map(|j| {
                self.effort
                    .get(&j.name)
                    .copied()
                    .or(j.effort)
                    .unwrap_or(self.default_effort)
            })
            .collect()
    }
}
