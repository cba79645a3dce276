//! The physics world: the robot and the articulated object built from their kinematic trees
//! (one rapier body per link moved by a planned joint, with the links fixed to it — the
//! hand's frozen fingers included — as its colliders; one impulse joint per planned joint),
//! the obstacles as fixed colliders, stiff position servos with the joints' torque limits on
//! the robot, viscous dampers on the object's task joints.
//!
//! Entry point: [`Engine::new`], then [`Engine::step`] with the arm's targets; [`Engine::q`],
//! [`Engine::rho`] and [`Engine::contacts`] read the state back.

use rapier3d_f64::prelude::*;

use super::settings::SimSettings;
use crate::error::{Error, Result};
use crate::math::{Pose, Real};
use crate::model::{JointKind, KinematicTree};
use crate::problem::Problem;

/// What a collider belongs to (its `user_data`).
const ARM: u128 = 0;
const HAND: u128 = 1;
const HANDLE: u128 = 2;
const OBJECT: u128 = 3;
const OBSTACLE: u128 = 4;

const G_ROBOT: Group = Group::GROUP_1;
const G_OBJECT: Group = Group::GROUP_2;
const G_OBSTACLE: Group = Group::GROUP_3;

/// One planned joint in the physics world.
struct Joint {
    handle: ImpulseJointHandle,
    parent: RigidBodyHandle,
    child: RigidBodyHandle,
    /// The joint frames in the parent and child bodies (x along the joint axis).
    frame1: Pose,
    frame2: Pose,
    axis: JointAxis,
    prismatic: bool,
    /// The joint's value when the world was built (the motor's zero).
    q0: Real,
    /// The last value read (continuous joints are unwrapped against it).
    last: Real,
}

/// An articulated body (robot or object).
struct Articulation {
    joints: Vec<Joint>,
    /// Every collider: its link, its handle, its shape's pose in the link frame.
    colliders: Vec<(usize, ColliderHandle, Pose)>,
}

impl Articulation {
    /// Bodies, colliders and impulse joints for `tree` with its model frame at `base` and
    /// its joints at `q0`. `tag(link)` says what each link's colliders are; `motor` sets up
    /// each joint's motor (given the planned joint's index).
    #[allow(clippy::too_many_arguments)]
    fn build(
        tree: &KinematicTree,
        base: &Pose,
        q0: &[Real],
        density: Real,
        friction: Real,
        groups: InteractionGroups,
        tag: impl Fn(usize) -> u128,
        gravity_scale: Real,
        motor: impl Fn(usize, JointAxis, GenericJointBuilder) -> GenericJointBuilder,
        w: &mut Sets,
    ) -> Articulation {
        let n = tree.links.len();
        let mut poses = vec![Pose::identity(); n];
        tree.forward(q0, base, &mut poses);
        let root = w.bodies.insert(RigidBodyBuilder::fixed().build());
        // Body of each rigid group: the root's for links not moved by any planned joint.
        let mut body_of: Vec<Option<RigidBodyHandle>> = vec![None; n];
        let mut joints = Vec::new();
        for l in 0..n {
            if !tree.is_moving(l) {
                continue;
            }
            let body = w.bodies.insert(
                RigidBodyBuilder::dynamic()
                    .can_sleep(false)
                    .gravity_scale(gravity_scale)
                    .pose(poses[l])
                    // A body without shapes still needs mass for the joint solver.
                    .additional_mass_properties(MassProperties::new(
                        Point::origin(),
                        0.05,
                        Vector::repeat(1e-4),
                    ))
                    .build(),
            );
            body_of[l] = Some(body);
            let (parent, parent_pose) = match tree.links[l].parent.and_then(|p| tree.rigid_group(p))
            {
                Some(g) => (body_of[g].expect("parents come first"), poses[g]),
                None => (root, Pose::identity()),
            };
            let a = tree
                .active
                .iter()
                .position(|j| j.link == l)
                .expect("a moving link has a planned joint");
            let axis = nalgebra::Unit::new_normalize(tree.joint_axis(l));
            // A right-handed frame with x along the joint axis.
            let x_to_axis = nalgebra::UnitQuaternion::rotation_between(&Vector::x(), &axis)
                .unwrap_or_else(|| {
                    nalgebra::UnitQuaternion::from_axis_angle(
                        &Vector::z_axis(),
                        std::f64::consts::PI,
                    )
                });
            let align = Pose::from_parts(nalgebra::Translation3::identity(), x_to_axis);
            let frame1 = parent_pose.inv_mul(&poses[l]) * align;
            let frame2 = align;
            let j = &tree.active[a];
            let prismatic = j.kind == JointKind::Prismatic;
            let (locked, axis) = if prismatic {
                (JointAxesMask::LOCKED_PRISMATIC_AXES, JointAxis::LinX)
            } else {
                (JointAxesMask::LOCKED_REVOLUTE_AXES, JointAxis::AngX)
            };
            let mut b = GenericJointBuilder::new(locked)
                .local_frame1(frame1)
                .local_frame2(frame2)
                .contacts_enabled(false);
            // rapier measures a revolute joint's angle in (-π, π]: limits farther than that
            // from where the joint starts cannot be expressed, and the servo (which follows
            // targets within the limits) is left to keep the joint in range.
            let (lo, hi) = (j.lower - q0[a], j.upper - q0[a]);
            let expressible = prismatic || (lo > -3.0 && hi < 3.0);
            if j.kind != JointKind::Continuous && expressible {
                b = b.limits(axis, [lo, hi]);
            }
            let b = motor(a, axis, b);
            let handle = w.impulse.insert(parent, body, b.build(), true);
            joints.push((
                a,
                Joint {
                    handle,
                    parent,
                    child: body,
                    frame1,
                    frame2,
                    axis,
                    prismatic,
                    q0: q0[a],
                    last: 0.0,
                },
            ));
        }
        let mut colliders = Vec::new();
        for l in 0..n {
            let (body, body_pose) = match tree.rigid_group(l) {
                Some(g) => (body_of[g].expect("built above"), poses[g]),
                None => (root, Pose::identity()),
            };
            for c in &tree.links[l].colliders {
                let local = body_pose.inv_mul(&(poses[l] * c.local));
                let collider = ColliderBuilder::new(c.shape.clone())
                    .position(local)
                    .density(density)
                    .friction(friction)
                    .restitution(0.0)
                    .collision_groups(groups)
                    .user_data(tag(l))
                    .build();
                let h = w
                    .colliders
                    .insert_with_parent(collider, body, &mut w.bodies);
                w.tagged.push((tag(l), h));
                colliders.push((l, h, c.local));
            }
        }
        joints.sort_by_key(|(a, _)| *a);
        Articulation {
            joints: joints.into_iter().map(|(_, j)| j).collect(),
            colliders,
        }
    }

    /// The joint values now, from the bodies' poses.
    fn read(&mut self, bodies: &RigidBodySet, out: &mut [Real]) {
        for (j, o) in self.joints.iter_mut().zip(out.iter_mut()) {
            let p = bodies[j.parent].position();
            let c = bodies[j.child].position();
            let rel = (p * j.frame1).inv_mul(&(c * j.frame2));
            let v = if j.prismatic {
                rel.translation.vector.x
            } else {
                let r = rel.rotation;
                let mut a = 2.0 * r.i.atan2(r.w);
                // Unwrap against the last reading (quaternion double cover, continuous joints).
                while a - j.last > std::f64::consts::PI {
                    a -= std::f64::consts::TAU;
                }
                while a - j.last < -std::f64::consts::PI {
                    a += std::f64::consts::TAU;
                }
                a
            };
            j.last = v;
            *o = j.q0 + v;
        }
    }
}

/// rapier's sets and pipeline.
struct Sets {
    bodies: RigidBodySet,
    colliders: ColliderSet,
    impulse: ImpulseJointSet,
    multibody: MultibodyJointSet,
    /// Every articulation collider with its tag.
    tagged: Vec<(u128, ColliderHandle)>,
}

/// Contacts of one step.
#[derive(Debug, Clone, Copy, Default)]
pub struct StepContacts {
    /// Normal force between the hand and the object (the handle, or the panel beside it) (N).
    pub hand_object_force: Real,
    /// Deepest penetration of the robot into anything (m).
    pub penetration: Real,
    /// Normal force between the arm (not the hand) and the object or an obstacle (N).
    pub arm_force: Real,
}

/// The physics world of a problem (see the module doc).
pub struct Engine {
    sets: Sets,
    pipeline: PhysicsPipeline,
    params: IntegrationParameters,
    islands: IslandManager,
    broad: BroadPhaseBvh,
    narrow: NarrowPhase,
    ccd: CCDSolver,
    gravity: Vector<Real>,
    robot: Articulation,
    object: Articulation,
    stiffness: Real,
    damping: Real,
    /// The robot (for the hand's shapes), the hand's colliders (index into `robot.hand`,
    /// handle, shape pose in the link frame), the tip's pose in the body the hand rides on,
    /// and the hand's opening now.
    model: std::sync::Arc<crate::model::RobotModel>,
    hand: std::sync::Arc<crate::hand::Hand>,
    fingers: Vec<(usize, ColliderHandle, Pose)>,
    tip_in_body: Pose,
    opening: Real,
    /// Simulated time (s).
    pub t: Real,
}

impl Engine {
    /// The robot at `base` (where it really stands) with its joints at `q0`, the object
    /// with its task joints at `rho0`, the problem's static obstacles. Items (a cup the
    /// hand carries) are not simulated.
    pub fn new(
        problem: &Problem,
        base: &Pose,
        q0: &[Real],
        rho0: &[Real],
        settings: &SimSettings,
    ) -> Result<Engine> {
        settings.validate(problem)?;
        problem.robot.tree.check_q(q0, "simulation start")?;
        problem.object.check_rho(rho0, "simulation start")?;
        let mut sets = Sets {
            bodies: RigidBodySet::new(),
            colliders: ColliderSet::new(),
            impulse: ImpulseJointSet::new(),
            multibody: MultibodyJointSet::new(),
            tagged: Vec::new(),
        };
        let efforts = settings.efforts(problem);
        let stiffness = settings.stiffness;
        let damping = 2.0 * stiffness.sqrt();
        let robot_groups = InteractionGroups::new(G_ROBOT, G_OBJECT | G_OBSTACLE);
        let hand = &problem.robot.hand;
        let mut robot = Articulation::build(
            &problem.robot.tree,
            base,
            q0,
            settings.robot_density,
            settings.friction,
            robot_groups,
            |l| if hand.contains(&l) { HAND } else { ARM },
            // The arm's controller compensates its weight (as arm controllers do).
            0.0,
            |a, axis, b| {
                b.motor_model(axis, MotorModel::AccelerationBased)
                    .set_motor(axis, 0.0, 0.0, stiffness, damping)
                    .motor_max_force(axis, efforts[a])
            },
            &mut sets,
        );
        let handle = problem.object.handle;
        let mut object = Articulation::build(
            &problem.object.tree,
            &problem.object.pose,
            rho0,
            settings.object_density,
            settings.friction,
            InteractionGroups::new(G_OBJECT, G_ROBOT),
            |l| if l == handle { HANDLE } else { OBJECT },
            1.0,
            |_, axis, b| {
                b.motor_model(axis, MotorModel::ForceBased).motor_velocity(
                    axis,
                    0.0,
                    settings.damping,
                )
            },
            &mut sets,
        );
        let fixed = sets.bodies.insert(RigidBodyBuilder::fixed().build());
        for o in problem.fixed_obstacles() {
            for c in &o.colliders {
                let collider = ColliderBuilder::new(c.shape.clone())
                    .position(o.pose * c.local)
                    .friction(settings.friction)
                    .collision_groups(InteractionGroups::new(G_OBSTACLE, G_ROBOT))
                    .user_data(OBSTACLE)
                    .build();
                sets.colliders
                    .insert_with_parent(collider, fixed, &mut sets.bodies);
            }
        }
        // The hand's colliders ride on the tip's body; the fingers move with the hand's
        // opening (ideal position servos: [`Engine::set_hand`]).
        let tree = &problem.robot.tree;
        let mut poses = vec![Pose::identity(); tree.links.len()];
        tree.forward(q0, base, &mut poses);
        let tip = problem.robot.tip;
        let body_pose = tree.rigid_group(tip).map_or(*base, |g| poses[g]);
        let tip_in_body = body_pose.inv_mul(&poses[tip]);
        let fingers = robot
            .colliders
            .iter()
            .filter_map(|(l, h, local)| {
                let i = problem.robot.hand.iter().position(|x| x == l)?;
                Some((i, *h, *local))
            })
            .collect();
        let mut q = vec![0.0; q0.len()];
        robot.read(&sets.bodies, &mut q);
        let mut r = vec![0.0; rho0.len()];
        object.read(&sets.bodies, &mut r);
        let params = IntegrationParameters {
            dt: settings.dt,
            num_solver_iterations: 4,
            ..IntegrationParameters::default()
        };
        let gravity = if settings.gravity {
            Vector::new(0.0, 0.0, -9.81)
        } else {
            Vector::zeros()
        };
        if q.iter().zip(q0).any(|(a, b)| (a - b).abs() > 1e-6) {
            return Err(Error::Invalid {
                what: "simulation".into(),
                message: format!("the physics robot reads {q:?} at build, not {q0:?}"),
            });
        }
        Ok(Engine {
            sets,
            pipeline: PhysicsPipeline::new(),
            params,
            islands: IslandManager::new(),
            broad: BroadPhaseBvh::new(),
            narrow: NarrowPhase::new(),
            ccd: CCDSolver::new(),
            gravity,
            robot,
            object,
            stiffness,
            damping,
            model: problem.robot.clone(),
            hand: problem.hand.clone(),
            fingers,
            tip_in_body,
            opening: 0.0,
            t: 0.0,
        })
    }

    /// Puts the hand at `opening` (0: the caging preshape, 1: open; see
    /// [`crate::hand::Hand`]): each finger's colliders move to where its links are at that
    /// shape, relative to the body the hand rides on (the fingers as ideal position servos:
    /// they take the commanded shape whatever pushes on them). Every contact stays on.
    pub fn set_hand(&mut self, opening: Real) -> Result<()> {
        if opening == self.opening || !self.hand.opens() {
            self.opening = opening;
            return Ok(());
        }
        let offsets = self.hand.offsets(&self.model, opening)?;
        for (i, h, local) in &self.fingers {
            if let Some(c) = self.sets.colliders.get_mut(*h) {
                c.set_position_wrt_parent(self.tip_in_body * offsets[*i] * local);
            }
        }
        self.opening = opening;
        Ok(())
    }

    /// One time step with the arm's joint servos aimed at `q` moving at `qd`.
    pub fn step(&mut self, q: &[Real], qd: &[Real]) -> StepContacts {
        for ((j, &q), &qd) in self.robot.joints.iter().zip(q).zip(qd) {
            let joint = self
                .sets
                .impulse
                .get_mut(j.handle, false)
                .expect("inserted");
            joint
                .data
                .set_motor(j.axis, q - j.q0, qd, self.stiffness, self.damping);
        }
        self.pipeline.step(
            &self.gravity,
            &self.params,
            &mut self.islands,
            &mut self.broad,
            &mut self.narrow,
            &mut self.sets.bodies,
            &mut self.sets.colliders,
            &mut self.sets.impulse,
            &mut self.sets.multibody,
            &mut self.ccd,
            &(),
            &(),
        );
        self.t += self.params.dt;
        self.contacts()
    }

    /// The contacts after the last step.
    pub fn contacts(&self) -> StepContacts {
        let mut out = StepContacts::default();
        let dt = self.params.dt;
        for pair in self.narrow.contact_pairs() {
            if !pair.has_any_active_contact {
                continue;
            }
            let a = self.sets.colliders[pair.collider1].user_data;
            let b = self.sets.colliders[pair.collider2].user_data;
            let (r, other) = match (a, b) {
                (ARM | HAND, o) => (a, o),
                (o, ARM | HAND) => (b, o),
                _ => continue,
            };
            let force = pair.total_impulse_magnitude() / dt;
            for m in &pair.manifolds {
                for c in &m.points {
                    out.penetration = out.penetration.max(-c.dist);
                }
            }
            if r == HAND && (other == HANDLE || other == OBJECT) {
                out.hand_object_force += force;
            } else if r == ARM {
                out.arm_force += force;
            }
        }
        out
    }

    /// The arm's joint values now.
    pub fn q(&mut self, out: &mut [Real]) {
        self.robot.read(&self.sets.bodies, out);
    }

    /// The object's task joint values now.
    pub fn rho(&mut self, out: &mut [Real]) {
        self.object.read(&self.sets.bodies, out);
    }
}

impl Engine {
    /// Every collider's world pose with its tag (for tests: the physics world must put each
    /// shape where the kinematics does).
    #[doc(hidden)]
    pub fn collider_poses(&self) -> Vec<(u128, Pose)> {
        self.sets
            .colliders
            .iter()
            .map(|(_, c)| (c.user_data, *c.position()))
            .collect()
    }
}
