//! Kinematic models built from URDF: the generic tree, the robot arm, and its options.
//!
//! Entry points: [`KinematicTree::from_urdf_str`] (any URDF with chosen active joints),
//! [`RobotModel::from_urdf_file`] / [`RobotModel::from_urdf_str`] with [`RobotOptions`],
//! [`RobotModel::data`] for per-thread scratch space, [`RobotModel::forward_kinematics`],
//! [`RobotModel::tip_jacobian`].
//!
//! A tree is compiled once into a flat list of links in topological order; each link keeps
//! its parent, a constant offset, and (for active joints) an axis and an index into `q`.
//! Joints that are not active are frozen (hand joints at the preshape, mimic joints from
//! their leader) and folded into the constant offsets. Models are immutable and
//! `Send + Sync`; FK writes into caller-owned [`KinData`] and never allocates.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use nalgebra::{Matrix6xX, Quaternion, Translation3, Unit, UnitQuaternion};

use crate::error::{Error, Result, check_finite};
use crate::geometry::{Collider, MeshMode, ShapeKind, ShapeSpec, mesh_shape, resolve_uri};
use crate::math::{Pose, Real, Vec3, pose_from_xyz_rpy};

/// The kind of an active (planned) joint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    Revolute,
    /// A revolute joint without limits; its range is reported as [-π, π].
    Continuous,
    Prismatic,
}

impl JointKind {
    pub fn name(self) -> &'static str {
        match self {
            JointKind::Revolute => "revolute",
            JointKind::Continuous => "continuous",
            JointKind::Prismatic => "prismatic",
        }
    }
}

/// An active joint: one coordinate of the configuration vector.
#[derive(Debug, Clone)]
pub struct ActiveJoint {
    pub name: String,
    pub kind: JointKind,
    pub lower: Real,
    pub upper: Real,
    /// The URDF's velocity limit (rad/s or m/s); `None` when it gives none (or 0).
    pub velocity: Option<Real>,
    /// The URDF's effort limit (N·m or N); `None` when it gives none (or 0).
    pub effort: Option<Real>,
    /// The link this joint moves (its child).
    pub link: usize,
}

#[derive(Debug, Clone, Copy)]
enum Motion {
    Fixed,
    Revolute(Unit<Vec3>),
    Prismatic(Unit<Vec3>),
}

/// One link of a compiled tree.
#[derive(Debug, Clone)]
pub struct Link {
    pub name: String,
    /// Parent link index (links are in topological order: parent < child).
    pub parent: Option<usize>,
    /// The joint from the parent, if any.
    pub joint: Option<String>,
    /// Collision geometry in the link frame.
    pub colliders: Vec<Collider>,
    offset: Pose,
    motion: Motion,
    q_index: usize,
    /// A revolute joint's offset rotation (w, v) against its axis a: (w·a + v × a, v·a), so
    /// that the offset's rotation turned by θ is (c·w − s·v·a, c·v + s·(w·a + v × a)) with c,
    /// s of θ/2: one product fewer than composing the two quaternions.
    turn: (Vec3, Real),
}

impl Link {
    #[inline]
    fn pose_from(&self, parent: &Pose, q: &[Real]) -> Pose {
        match self.motion {
            Motion::Fixed => parent * self.offset,
            Motion::Revolute(_) => {
                let (s, c) = (0.5 * q[self.q_index]).sin_cos();
                let r = self.offset.rotation.quaternion();
                let (u, k) = &self.turn;
                let turned = UnitQuaternion::new_unchecked(Quaternion::from_parts(
                    c * r.w - s * k,
                    r.imag() * c + u * s,
                ));
                parent * Pose::from_parts(self.offset.translation, turned)
            }
            Motion::Prismatic(axis) => {
                parent * self.offset * Translation3::from(axis.into_inner() * q[self.q_index])
            }
        }
    }
}

/// Which joints of a URDF are planned.
#[derive(Debug, Clone)]
pub enum ActiveSet {
    /// The movable joints on the path from `base` to `tip`, in that order.
    Chain { base: String, tip: String },
    /// The named joints, in the given order.
    Named(Vec<String>),
}

/// Options for loading geometry and freezing joints.
#[derive(Debug, Clone, Default)]
pub struct LoadOptions {
    /// Values for joints that are not planned (e.g. the hand's preshape), by joint name.
    /// Joints not listed stay at 0 (clamped into their limits) or follow their mimic leader.
    pub frozen: HashMap<String, Real>,
    /// Folders searched for `package://NAME/...` (each holds NAME/ or is NAME).
    pub package_paths: Vec<PathBuf>,
    /// Mesh representation (default: convex hull).
    pub mesh_mode: MeshMode,
}

/// A movable joint that is not planned (a hand joint, or one that mimics it), as the URDF
/// gives it: what [`KinematicTree::refrozen`] needs to freeze it at another value.
#[derive(Debug, Clone)]
pub struct FrozenJoint {
    pub name: String,
    /// The link it moves (its child).
    pub link: usize,
    pub lower: Real,
    pub upper: Real,
    pub prismatic: bool,
    /// The URDF's velocity limit (rad/s or m/s); `None` when it gives none (or 0).
    pub velocity: Option<Real>,
    /// The URDF's effort limit (N·m or N); `None` when it gives none (or 0).
    pub effort: Option<Real>,
    /// `(leader, multiplier, offset)` when it mimics another joint.
    pub mimic: Option<(String, Real, Real)>,
    origin: Pose,
    motion: Motion,
}

/// A URDF compiled into a flat list of links with a set of active joints.
#[derive(Debug, Clone)]
pub struct KinematicTree {
    /// The file the model came from, or `<string>`.
    pub source: String,
    /// The `<robot name=...>`.
    pub name: String,
    pub links: Vec<Link>,
    pub active: Vec<ActiveJoint>,
    /// Every frozen movable joint and the value it was frozen at (sorted by name).
    pub frozen: Vec<(String, Real)>,
    /// Every frozen movable joint as the URDF gives it (in link order).
    pub frozen_joints: Vec<FrozenJoint>,
    /// Pose of the URDF root in the reference link's frame (constant).
    root_offset: Pose,
    /// Index of the reference link (whose frame is the model frame).
    pub reference: usize,
    by_name: HashMap<String, usize>,
}

fn urdf_pose(p: &urdf_rs::Pose) -> Pose {
    pose_from_xyz_rpy(p.xyz.0, p.rpy.0)
}

impl KinematicTree {
    /// Feeds what the tree is (links, their placement and motion, shapes, joints and
    /// limits, frozen joints) into `h`, not where it was read from: the part of
    /// [`crate::problem::Problem::fingerprint`] a model contributes.
    pub fn fingerprint_into(&self, h: &mut dyn FnMut(&str)) {
        h(&format!("tree {} reference {}", self.name, self.reference));
        for l in &self.links {
            h(&format!(
                "link {} {:?} {:?} {:?} {:?} {}",
                l.name, l.parent, l.joint, l.offset, l.motion, l.q_index
            ));
            for c in &l.colliders {
                h(&format!("{:?} {:?}", c.spec.kind, c.spec.origin));
            }
        }
        for j in &self.active {
            h(&format!("{j:?}"));
        }
        h(&format!(
            "frozen {:?} root {:?}",
            self.frozen, self.root_offset
        ));
    }

    /// Compiles a URDF string. `source` names it in errors; `base_dir` resolves relative
    /// mesh paths; `reference` is the link whose frame is the model frame (default: root).
    pub fn from_urdf_str(
        text: &str,
        source: &str,
        base_dir: Option<&Path>,
        active: &ActiveSet,
        reference: Option<&str>,
        opts: &LoadOptions,
    ) -> Result<Self> {
        let urdf = urdf_rs::read_from_string(text).map_err(|e| Error::Urdf {
            file: source.to_string(),
            message: e.to_string(),
        })?;
        Self::from_urdf(&urdf, source, base_dir, active, reference, opts)
    }

    /// Compiles a parsed URDF (see [`KinematicTree::from_urdf_str`]).
    pub fn from_urdf(
        urdf: &urdf_rs::Robot,
        source: &str,
        base_dir: Option<&Path>,
        active: &ActiveSet,
        reference: Option<&str>,
        opts: &LoadOptions,
    ) -> Result<Self> {
        let file = source.to_string();
        let model_err = |element: &'static str, name: &str, message: String| Error::Model {
            file: file.clone(),
            element,
            name: name.to_string(),
            message,
        };
        if urdf.links.is_empty() {
            return Err(model_err("robot", &urdf.name, "has no links".into()));
        }
        let mut link_idx: HashMap<&str, usize> = HashMap::new();
        for (i, l) in urdf.links.iter().enumerate() {
            if link_idx.insert(l.name.as_str(), i).is_some() {
                return Err(model_err("link", &l.name, "is defined twice".into()));
            }
        }
        let link_names: Vec<String> = urdf.links.iter().map(|l| l.name.clone()).collect();
        let unknown_link = |name: &str| Error::UnknownName {
            file: file.clone(),
            kind: "link",
            name: name.to_string(),
            known: link_names.clone(),
        };
        let mut joint_idx: HashMap<&str, usize> = HashMap::new();
        // parent_joint[link] = joint index
        let mut parent_joint: Vec<Option<usize>> = vec![None; urdf.links.len()];
        for (j, joint) in urdf.joints.iter().enumerate() {
            if joint_idx.insert(joint.name.as_str(), j).is_some() {
                return Err(model_err("joint", &joint.name, "is defined twice".into()));
            }
            let p = *link_idx
                .get(joint.parent.link.as_str())
                .ok_or_else(|| unknown_link(&joint.parent.link))?;
            let c = *link_idx
                .get(joint.child.link.as_str())
                .ok_or_else(|| unknown_link(&joint.child.link))?;
            if p == c {
                return Err(model_err(
                    "joint",
                    &joint.name,
                    format!("connects link `{}` to itself", joint.parent.link),
                ));
            }
            if let Some(other) = parent_joint[c] {
                return Err(model_err(
                    "link",
                    &joint.child.link,
                    format!(
                        "has two parent joints (`{}` and `{}`)",
                        urdf.joints[other].name, joint.name
                    ),
                ));
            }
            match joint.joint_type {
                urdf_rs::JointType::Floating
                | urdf_rs::JointType::Planar
                | urdf_rs::JointType::Spherical => {
                    return Err(model_err(
                        "joint",
                        &joint.name,
                        format!("type {:?} is not supported (revolute, continuous, prismatic and fixed are)", joint.joint_type)
                            .to_lowercase(),
                    ));
                }
                _ => {}
            }
            let mut values = joint.origin.xyz.0.to_vec();
            values.extend(joint.origin.rpy.0);
            values.extend(joint.axis.xyz.0);
            check_finite(
                source,
                &format!("joint `{}` origin/axis", joint.name),
                &values,
            )?;
            parent_joint[c] = Some(j);
            if let Some(m) = &joint.mimic
                && !joint_idx.contains_key(m.joint.as_str())
                && !urdf.joints.iter().any(|o| o.name == m.joint)
            {
                return Err(Error::UnknownName {
                    file: file.clone(),
                    kind: "joint (mimic leader)",
                    name: m.joint.clone(),
                    known: urdf.joints.iter().map(|j| j.name.clone()).collect(),
                });
            }
        }
        let roots: Vec<usize> = (0..urdf.links.len())
            .filter(|&i| parent_joint[i].is_none())
            .collect();
        if roots.len() != 1 {
            let names: Vec<&str> = roots.iter().map(|&i| urdf.links[i].name.as_str()).collect();
            return Err(model_err(
                "robot",
                &urdf.name,
                format!(
                    "must have exactly one root link, found {}: {:?}",
                    names.len(),
                    names
                ),
            ));
        }
        // Topological order (BFS from the root).
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); urdf.links.len()];
        for (c, pj) in parent_joint.iter().enumerate() {
            if let Some(j) = pj {
                children[link_idx[urdf.joints[*j].parent.link.as_str()]].push(c);
            }
        }
        let mut order = vec![roots[0]];
        let mut k = 0;
        while k < order.len() {
            let l = order[k];
            order.extend(children[l].iter().copied());
            k += 1;
        }
        if order.len() != urdf.links.len() {
            return Err(model_err(
                "robot",
                &urdf.name,
                "the joints form a cycle".into(),
            ));
        }
        let parent_link =
            |l: usize| parent_joint[l].map(|j| link_idx[urdf.joints[j].parent.link.as_str()]);

        // Active joints.
        let joint_names: Vec<String> = urdf.joints.iter().map(|j| j.name.clone()).collect();
        let active_joints: Vec<usize> = match active {
            ActiveSet::Chain { base, tip } => {
                let b = *link_idx
                    .get(base.as_str())
                    .ok_or_else(|| unknown_link(base))?;
                let t = *link_idx
                    .get(tip.as_str())
                    .ok_or_else(|| unknown_link(tip))?;
                let mut path = Vec::new();
                let mut cur = t;
                while cur != b {
                    match parent_joint[cur] {
                        Some(j) => {
                            path.push(j);
                            cur = parent_link(cur).expect("joint has a parent");
                        }
                        None => {
                            return Err(model_err(
                                "link",
                                tip,
                                format!("tip link is not below base link `{base}` in the tree"),
                            ));
                        }
                    }
                }
                path.reverse();
                path.into_iter()
                    .filter(|&j| !matches!(urdf.joints[j].joint_type, urdf_rs::JointType::Fixed))
                    .collect()
            }
            ActiveSet::Named(names) => {
                let mut v = Vec::new();
                for n in names {
                    let j = *joint_idx
                        .get(n.as_str())
                        .ok_or_else(|| Error::UnknownName {
                            file: file.clone(),
                            kind: "joint",
                            name: n.clone(),
                            known: joint_names.clone(),
                        })?;
                    if matches!(urdf.joints[j].joint_type, urdf_rs::JointType::Fixed) {
                        return Err(model_err(
                            "joint",
                            n,
                            "is fixed; an actuated joint must be revolute, continuous or prismatic"
                                .into(),
                        ));
                    }
                    if v.contains(&j) {
                        return Err(model_err("joint", n, "is listed twice".into()));
                    }
                    v.push(j);
                }
                v
            }
        };
        let mut q_of_joint: HashMap<usize, usize> = HashMap::new();
        for (qi, &j) in active_joints.iter().enumerate() {
            q_of_joint.insert(j, qi);
        }
        for name in opts.frozen.keys() {
            match joint_idx.get(name.as_str()) {
                None => {
                    return Err(Error::UnknownName {
                        file: file.clone(),
                        kind: "joint (in the preshape)",
                        name: name.clone(),
                        known: joint_names.clone(),
                    });
                }
                Some(j) if q_of_joint.contains_key(j) => {
                    return Err(model_err(
                        "joint",
                        name,
                        "is planned (in the arm chain) and cannot be frozen by the preshape".into(),
                    ));
                }
                _ => {}
            }
        }

        // Frozen values: explicit, else mimic, else 0 clamped into the limits.
        let mut freezer = Freezer {
            urdf,
            opts,
            q_of_joint: &q_of_joint,
            joint_idx: &joint_idx,
            file: source,
            memo: HashMap::new(),
        };
        for (j, joint) in urdf.joints.iter().enumerate() {
            if matches!(joint.joint_type, urdf_rs::JointType::Fixed) || q_of_joint.contains_key(&j)
            {
                continue;
            }
            let v = freezer.value(j, 0)?;
            let (lo, hi) = limits_of(joint);
            if v < lo - 1e-9 || v > hi + 1e-9 {
                return Err(Error::OutOfRange {
                    file: file.clone(),
                    element: format!("frozen value of joint `{}`", joint.name),
                    value: v,
                    lower: lo,
                    upper: hi,
                });
            }
        }

        // Compile links in topological order.
        let frozen_val = freezer.memo;
        let mut new_index = vec![usize::MAX; urdf.links.len()];
        for (n, &l) in order.iter().enumerate() {
            new_index[l] = n;
        }
        let mut links = Vec::with_capacity(order.len());
        let mut frozen_joints = Vec::new();
        for &l in &order {
            let ul = &urdf.links[l];
            let (parent, joint, offset, motion, q_index) = match parent_joint[l] {
                None => (None, None, Pose::identity(), Motion::Fixed, usize::MAX),
                Some(j) => {
                    let joint = &urdf.joints[j];
                    let origin = urdf_pose(&joint.origin);
                    let axis_v = Vec3::from(joint.axis.xyz.0);
                    let axis = if matches!(joint.joint_type, urdf_rs::JointType::Fixed) {
                        Vec3::z_axis()
                    } else {
                        Unit::try_new(axis_v, 1e-12).ok_or_else(|| {
                            model_err(
                                "joint",
                                &joint.name,
                                format!("axis {:?} has zero length", joint.axis.xyz.0),
                            )
                        })?
                    };
                    let p = Some(new_index[parent_link(l).unwrap()]);
                    if let Some(&qi) = q_of_joint.get(&j) {
                        let m = match joint.joint_type {
                            urdf_rs::JointType::Prismatic => Motion::Prismatic(axis),
                            _ => Motion::Revolute(axis),
                        };
                        (p, Some(joint.name.clone()), origin, m, qi)
                    } else {
                        let v = frozen_val.get(&j).copied().unwrap_or(0.0);
                        let motion = joint_motion(&joint.joint_type, axis);
                        let offset = origin * motion_pose(&motion, v);
                        if !matches!(motion, Motion::Fixed) {
                            let (lower, upper) = limits_of(joint);
                            let positive = |v: f64| (v.is_finite() && v > 0.0).then_some(v);
                            frozen_joints.push(FrozenJoint {
                                name: joint.name.clone(),
                                link: links.len(),
                                lower,
                                upper,
                                prismatic: matches!(motion, Motion::Prismatic(_)),
                                velocity: positive(joint.limit.velocity),
                                effort: positive(joint.limit.effort),
                                mimic: joint.mimic.as_ref().map(|m| {
                                    (
                                        m.joint.clone(),
                                        m.multiplier.unwrap_or(1.0),
                                        m.offset.unwrap_or(0.0),
                                    )
                                }),
                                origin,
                                motion,
                            });
                        }
                        (
                            p,
                            Some(joint.name.clone()),
                            offset,
                            Motion::Fixed,
                            usize::MAX,
                        )
                    }
                }
            };
            let mut colliders = Vec::new();
            for (ci, c) in ul.collision.iter().enumerate() {
                let spec = shape_spec(c, &ul.name, source, base_dir, opts)?;
                let what = format!("{source}: link `{}` collision #{ci}", ul.name);
                colliders.push(Collider::new(spec, &what)?);
            }
            let turn = match motion {
                Motion::Revolute(a) => {
                    let r = offset.rotation.quaternion();
                    let v = r.imag();
                    (a.into_inner() * r.w + v.cross(&a), v.dot(&a))
                }
                _ => (Vec3::zeros(), 0.0),
            };
            links.push(Link {
                name: ul.name.clone(),
                parent,
                joint,
                colliders,
                offset,
                motion,
                q_index,
                turn,
            });
        }
        let mut active_out = Vec::new();
        for &j in &active_joints {
            let joint = &urdf.joints[j];
            let kind = match joint.joint_type {
                urdf_rs::JointType::Revolute => JointKind::Revolute,
                urdf_rs::JointType::Continuous => JointKind::Continuous,
                urdf_rs::JointType::Prismatic => JointKind::Prismatic,
                _ => unreachable!("filtered above"),
            };
            let (lower, upper) = limits_of(joint);
            if kind != JointKind::Continuous
                && !(lower.is_finite() && upper.is_finite() && lower <= upper)
            {
                return Err(model_err(
                    "joint",
                    &joint.name,
                    format!("needs finite limits with lower ≤ upper, got [{lower}, {upper}]"),
                ));
            }
            let positive = |v: f64| (v.is_finite() && v > 0.0).then_some(v);
            active_out.push(ActiveJoint {
                name: joint.name.clone(),
                kind,
                lower,
                upper,
                velocity: positive(joint.limit.velocity),
                effort: positive(joint.limit.effort),
                link: new_index[link_idx[joint.child.link.as_str()]],
            });
        }
        let by_name: HashMap<String, usize> = links
            .iter()
            .enumerate()
            .map(|(i, l)| (l.name.clone(), i))
            .collect();
        let reference = match reference {
            None => 0,
            Some(r) => *by_name.get(r).ok_or_else(|| unknown_link(r))?,
        };
        let mut frozen: Vec<(String, Real)> = frozen_val
            .iter()
            .map(|(j, v)| (urdf.joints[*j].name.clone(), *v))
            .collect();
        frozen.sort_by(|a, b| a.0.cmp(&b.0));
        let mut tree = KinematicTree {
            source: file,
            name: urdf.name.clone(),
            links,
            active: active_out,
            frozen,
            frozen_joints,
            root_offset: Pose::identity(),
            reference,
            by_name,
        };
        // The reference link must not move with an active joint; its pose in the root frame
        // is then constant and gives the root's pose in the model frame.
        let mut cur = Some(reference);
        while let Some(c) = cur {
            if !matches!(tree.links[c].motion, Motion::Fixed) {
                return Err(Error::Model {
                    file: tree.source.clone(),
                    element: "link",
                    name: tree.links[reference].name.clone(),
                    message: format!(
                        "moves with planned joint `{}`; it cannot be the base",
                        tree.links[c].joint.clone().unwrap_or_default()
                    ),
                });
            }
            cur = tree.links[c].parent;
        }
        let zeros = vec![0.0; tree.dof()];
        let mut poses = vec![Pose::identity(); tree.links.len()];
        tree.forward(&zeros, &Pose::identity(), &mut poses);
        tree.root_offset = poses[reference].inverse();
        Ok(tree)
    }

    /// Number of active joints.
    pub fn dof(&self) -> usize {
        self.active.len()
    }

    /// A frozen movable joint by name.
    pub fn frozen_joint(&self, name: &str) -> Option<&FrozenJoint> {
        self.frozen_joints.iter().find(|j| j.name == name)
    }

    /// The value a frozen joint is held at.
    pub fn frozen_value(&self, name: &str) -> Option<Real> {
        self.frozen.iter().find(|(n, _)| n == name).map(|(_, v)| *v)
    }

    /// The same tree with the frozen joints named in `values` held there instead (a hand
    /// opened or closed); joints that mimic one of them follow it, the rest stay. Refuses
    /// a name that is not a frozen joint, a joint that mimics another, and a value (given or
    /// followed) outside the joint's limits, naming `what`, the joint and the value.
    pub fn refrozen(&self, values: &HashMap<String, Real>, what: &str) -> Result<KinematicTree> {
        let names: Vec<String> = self.frozen_joints.iter().map(|j| j.name.clone()).collect();
        for (name, v) in values {
            let Some(j) = self.frozen_joint(name) else {
                return Err(Error::UnknownName {
                    file: self.source.clone(),
                    kind: "hand joint",
                    name: format!("{what}.{name}"),
                    known: names,
                });
            };
            if let Some((leader, ..)) = &j.mimic {
                return Err(Error::Model {
                    file: self.source.clone(),
                    element: "joint",
                    name: name.clone(),
                    message: format!("in {what}: it mimics `{leader}`; give `{leader}` instead"),
                });
            }
            check_finite(&self.source, &format!("{what}.{name}"), &[*v])?;
        }
        // Values in link order: a leader's link comes before its followers' only when it is
        // their ancestor, so resolve followers by lookup, leaders first.
        let mut now: HashMap<String, Real> = self.frozen.iter().cloned().collect();
        for (name, v) in values {
            now.insert(name.clone(), *v);
        }
        for _ in 0..self.frozen_joints.len() {
            let mut changed = false;
            for j in &self.frozen_joints {
                if let Some((leader, m, o)) = &j.mimic
                    && let Some(lv) = now.get(leader).copied()
                {
                    let v = m * lv + o;
                    if now.get(&j.name).is_none_or(|old| (old - v).abs() > 0.0) {
                        now.insert(j.name.clone(), v);
                        changed = true;
                    }
                }
            }
            if !changed {
                break;
            }
        }
        let mut tree = self.clone();
        for j in &self.frozen_joints {
            let v = now.get(&j.name).copied().unwrap_or(0.0);
            if v < j.lower - 1e-9 || v > j.upper + 1e-9 {
                return Err(Error::OutOfRange {
                    file: self.source.clone(),
                    element: format!("{what}: joint `{}`", j.name),
                    value: v,
                    lower: j.lower,
                    upper: j.upper,
                });
            }
            tree.links[j.link].offset = j.origin * motion_pose(&j.motion, v);
        }
        for f in tree.frozen.iter_mut() {
            if let Some(v) = now.get(&f.0) {
                f.1 = *v;
            }
        }
        let zeros = vec![0.0; tree.dof()];
        let mut poses = vec![Pose::identity(); tree.links.len()];
        tree.root_offset = Pose::identity();
        tree.forward(&zeros, &Pose::identity(), &mut poses);
        tree.root_offset = poses[tree.reference].inverse();
        Ok(tree)
    }

    /// The index of a link by name.
    pub fn link_index(&self, name: &str) -> Result<usize> {
        self.by_name
            .get(name)
            .copied()
            .ok_or_else(|| Error::UnknownName {
                file: self.source.clone(),
                kind: "link",
                name: name.to_string(),
                known: self.links.iter().map(|l| l.name.clone()).collect(),
            })
    }

    /// Link names in model order.
    pub fn link_names(&self) -> Vec<String> {
        self.links.iter().map(|l| l.name.clone()).collect()
    }

    /// Active joint names in `q` order.
    pub fn joint_names(&self) -> Vec<String> {
        self.active.iter().map(|j| j.name.clone()).collect()
    }

    /// `(lower, upper)` per active joint.
    pub fn limits(&self) -> Vec<(Real, Real)> {
        self.active.iter().map(|j| (j.lower, j.upper)).collect()
    }

    /// Whether `a` is `b` or one of its ancestors.
    pub fn is_ancestor(&self, a: usize, mut b: usize) -> bool {
        loop {
            if a == b {
                return true;
            }
            match self.links[b].parent {
                Some(p) => b = p,
                None => return false,
            }
        }
    }

    /// The rigid body link `l` belongs to: its nearest ancestor-or-self moved by a planned
    /// joint (`None`: the base's body). Links with equal groups never move relative to each other.
    pub fn rigid_group(&self, mut l: usize) -> Option<usize> {
        loop {
            if self.is_moving(l) {
                return Some(l);
            }
            l = self.links[l].parent?;
        }
    }

    /// The axis of the joint that moves link `l`, in the link's frame (z for fixed links).
    pub fn joint_axis(&self, l: usize) -> Vec3 {
        match self.links[l].motion {
            Motion::Revolute(a) | Motion::Prismatic(a) => a.into_inner(),
            Motion::Fixed => Vec3::z(),
        }
    }

    /// The planned joints between links `a` and `b`, each as (its index in `q`, a bound on
    /// how far (m) one unit of it (rad or m) moves either link relative to the other), or
    /// `None` when a prismatic joint lies on the path below another joint (its travel would
    /// enter the lever arm). `ra` and `rb` bound the distance of the links' geometry from
    /// their frames' origins. A revolute joint turns the side of the path away from the
    /// links' common ancestor about an axis through its child's origin: every point of that
    /// side's link lies within the sum of the path's offsets below the joint, plus the
    /// link's own radius, of the axis.
    pub fn joints_between(
        &self,
        a: usize,
        b: usize,
        ra: Real,
        rb: Real,
    ) -> Option<Vec<(usize, Real)>> {
        let mut out = Vec::new();
        for (end, r_end) in [(a, ra), (b, rb)] {
            let other = if end == a { b } else { a };
            // From `end` up to (not including) the common ancestor: the lever arm grows
            // by each link's offset on the way up.
            let (mut l, mut arm, mut prismatic_below) = (end, r_end, false);
            while !self.is_ancestor(l, other) {
                let link = &self.links[l];
                match link.motion {
                    Motion::Fixed => {}
                    Motion::Revolute(_) => {
                        if prismatic_below {
                            return None;
                        }
                        out.push((link.q_index, arm));
                    }
                    Motion::Prismatic(_) => {
                        out.push((link.q_index, 1.0));
                        prismatic_below = true;
                    }
                }
                arm += link.offset.translation.vector.norm();
                l = link.parent?;
            }
        }
        Some(out)
    }

    /// Whether link `l` moves relative to its parent (an active joint).
    pub fn is_moving(&self, l: usize) -> bool {
        !matches!(self.links[l].motion, Motion::Fixed)
    }

    /// Every link pose in the world, with the model frame (the reference link) at `base`.
    /// `q` must have `dof()` entries and `poses` one per link; nothing is allocated.
    pub fn forward(&self, q: &[Real], base: &Pose, poses: &mut [Pose]) {
        debug_assert_eq!(q.len(), self.dof());
        debug_assert_eq!(poses.len(), self.links.len());
        let root = base * self.root_offset;
        for i in 0..self.links.len() {
            let link = &self.links[i];
            let parent = match link.parent {
                Some(p) => poses[p],
                None => root,
            };
            poses[i] = link.pose_from(&parent, q);
        }
    }

    /// As [`KinematicTree::forward`], for the listed links only (each listed after its
    /// parent, every ancestor listed).
    pub fn forward_subset(&self, q: &[Real], base: &Pose, links: &[usize], poses: &mut [Pose]) {
        let root = base * self.root_offset;
        for &i in links {
            let link = &self.links[i];
            let parent = match link.parent {
                Some(p) => poses[p],
                None => root,
            };
            poses[i] = link.pose_from(&parent, q);
        }
    }

    /// Checks a configuration's length and finiteness.
    pub fn check_q(&self, q: &[Real], what: &str) -> Result<()> {
        if q.len() != self.dof() {
            return Err(Error::Dimension {
                what: format!(
                    "{what} for `{}` (joints {:?})",
                    self.name,
                    self.joint_names()
                ),
                expected: self.dof(),
                got: q.len(),
            });
        }
        check_finite("<argument>", what, q)
    }

    /// Whether `q` lies within the joint limits (continuous joints always do).
    pub fn within_limits(&self, q: &[Real]) -> bool {
        self.active
            .iter()
            .zip(q)
            .all(|(j, &v)| j.kind == JointKind::Continuous || (v >= j.lower && v <= j.upper))
    }
}

/// The pose of each of `hand` in the tip's frame.
fn hand_offsets(tree: &KinematicTree, tip: usize, hand: &[usize]) -> Vec<Pose> {
    let mut poses = vec![Pose::identity(); tree.links.len()];
    tree.forward(&vec![0.0; tree.dof()], &Pose::identity(), &mut poses);
    let tip_inv = poses[tip].inverse();
    hand.iter().map(|&l| tip_inv * poses[l]).collect()
}

/// Resolves the value of every joint that is not planned: the preshape, else the mimic
/// leader's value times the multiplier plus the offset, else 0 clamped into the limits.
struct Freezer<'a> {
    urdf: &'a urdf_rs::Robot,
    opts: &'a LoadOptions,
    q_of_joint: &'a HashMap<usize, usize>,
    joint_idx: &'a HashMap<&'a str, usize>,
    file: &'a str,
    memo: HashMap<usize, Real>,
}

impl Freezer<'_> {
    fn value(&mut self, j: usize, depth: usize) -> Result<Real> {
        if let Some(v) = self.memo.get(&j) {
            return Ok(*v);
        }
        let joint = &self.urdf.joints[j];
        let model_err = |message: String| Error::Model {
            file: self.file.to_string(),
            element: "joint",
            name: joint.name.clone(),
            message,
        };
        let v = if let Some(v) = self.opts.frozen.get(&joint.name) {
            check_finite(
                self.file,
                &format!("preshape value of joint `{}`", joint.name),
                &[*v],
            )?;
            *v
        } else if let Some(m) = &joint.mimic {
            let leader = self.joint_idx[m.joint.as_str()];
            if self.q_of_joint.contains_key(&leader) {
                return Err(model_err(format!(
                    "mimics planned joint `{}`; mimic of an arm joint is not supported",
                    m.joint
                )));
            }
            if depth > self.urdf.joints.len() {
                return Err(model_err("mimic joints form a cycle".into()));
            }
            m.multiplier.unwrap_or(1.0) * self.value(leader, depth + 1)? + m.offset.unwrap_or(0.0)
        } else {
            let (lo, hi) = limits_of(joint);
            // Checked before the clamp, which panics on lower > upper or NaN.
            if lo.is_nan() || hi.is_nan() || lo > hi {
                return Err(model_err(format!(
                    "limits [{lo}, {hi}]: lower exceeds upper (a frozen joint rests at 0 clamped into its limits; fix its <limit> or give it a preshape value)"
                )));
            }
            0.0_f64.clamp(lo, hi)
        };
        self.memo.insert(j, v);
        Ok(v)
    }
}

fn limits_of(joint: &urdf_rs::Joint) -> (Real, Real) {
    match joint.joint_type {
        urdf_rs::JointType::Continuous => (-std::f64::consts::PI, std::f64::consts::PI),
        _ => (joint.limit.lower, joint.limit.upper),
    }
}

fn joint_motion(t: &urdf_rs::JointType, axis: Unit<Vec3>) -> Motion {
    match t {
        urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => Motion::Revolute(axis),
        urdf_rs::JointType::Prismatic => Motion::Prismatic(axis),
        _ => Motion::Fixed,
    }
}

fn motion_pose(m: &Motion, v: Real) -> Pose {
    match m {
        Motion::Fixed => Pose::identity(),
        Motion::Revolute(a) => Pose::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_axis_angle(a, v),
        ),
        Motion::Prismatic(a) => Pose::from_parts(
            Translation3::from(a.into_inner() * v),
            UnitQuaternion::identity(),
        ),
    }
}

fn shape_spec(
    c: &urdf_rs::Collision,
    link: &str,
    source: &str,
    base_dir: Option<&Path>,
    opts: &LoadOptions,
) -> Result<ShapeSpec> {
    let mut values = c.origin.xyz.0.to_vec();
    values.extend(c.origin.rpy.0);
    check_finite(source, &format!("link `{link}` collision origin"), &values)?;
    let origin = urdf_pose(&c.origin);
    let kind = match &c.geometry {
        urdf_rs::Geometry::Box { size } => {
            check_finite(source, &format!("link `{link}` box size"), &size.0)?;
            ShapeKind::Box {
                half_extents: [size[0] / 2.0, size[1] / 2.0, size[2] / 2.0],
            }
        }
        urdf_rs::Geometry::Cylinder { radius, length } => {
            check_finite(
                source,
                &format!("link `{link}` cylinder"),
                &[*radius, *length],
            )?;
            ShapeKind::Cylinder {
                radius: *radius,
                length: *length,
            }
        }
        urdf_rs::Geometry::Capsule { radius, length } => {
            check_finite(
                source,
                &format!("link `{link}` capsule"),
                &[*radius, *length],
            )?;
            ShapeKind::Capsule {
                radius: *radius,
                length: *length,
            }
        }
        urdf_rs::Geometry::Sphere { radius } => {
            check_finite(source, &format!("link `{link}` sphere"), &[*radius])?;
            ShapeKind::Sphere { radius: *radius }
        }
        urdf_rs::Geometry::Mesh { filename, scale } => {
            let scale = scale.as_ref().map(|s| s.0).unwrap_or([1.0; 3]);
            check_finite(source, &format!("link `{link}` mesh scale"), &scale)?;
            let path = resolve_uri(filename, base_dir, &opts.package_paths).map_err(
                |(package, searched)| Error::Package {
                    file: source.to_string(),
                    link: link.to_string(),
                    uri: filename.clone(),
                    package,
                    searched,
                },
            )?;
            let mesh_err = |message| Error::Mesh {
                file: source.to_string(),
                link: link.to_string(),
                mesh: filename.clone(),
                message,
            };
            let here = match base_dir {
                Some(d) => d.to_path_buf(),
                None => std::env::current_dir().unwrap_or_default(),
            };
            let mut roots = vec![here];
            roots.extend(crate::geometry::package_roots(&opts.package_paths));
            let path = crate::geometry::confined(&path, &roots).map_err(mesh_err)?;
            mesh_shape(&path, scale, opts.mesh_mode).map_err(mesh_err)?
        }
    };
    Ok(ShapeSpec { kind, origin })
}

/// Options for a robot arm model.
#[derive(Debug, Clone, Default)]
pub struct RobotOptions {
    /// First link of the arm chain (the robot's base frame).
    pub base_link: String,
    /// Last link of the arm chain: its frame is the hand frame that grasps are expressed in.
    pub tip_link: String,
    /// Links that make up the hand. Default: every link rigidly attached to the tip after the
    /// last planned joint (the tip's siblings and parents up to that joint's link, exclusive,
    /// and everything below them).
    pub hand_links: Option<Vec<String>>,
    /// Frozen joint values (the hand's preshape), package paths, mesh mode.
    pub load: LoadOptions,
}

/// An arm: a kinematic tree whose active joints are the chain from the base link to the tip
/// link, with a rigid hand below the tip.
#[derive(Debug, Clone)]
pub struct RobotModel {
    pub tree: KinematicTree,
    /// Index of the tip link.
    pub tip: usize,
    /// Indices of the hand links (rigid relative to the tip).
    pub hand: Vec<usize>,
    /// Pose of each hand link in the tip frame (same order as `hand`).
    pub hand_offsets: Vec<Pose>,
    /// The tip and its ancestors, root first: all that tip FK and the Jacobian need.
    chain: Vec<usize>,
}

/// Per-thread scratch space for FK and Jacobians: create with [`RobotModel::data`] or
/// [`KinData::new`], reuse across calls.
#[derive(Debug, Clone)]
pub struct KinData {
    /// World pose of every link, in model link order.
    pub poses: Vec<Pose>,
    /// Geometric Jacobian of the tip, 6 × dof: rows are (linear velocity; angular velocity)
    /// in world axes, for the tip frame origin.
    pub jacobian: Matrix6xX<Real>,
}

impl KinData {
    /// Scratch space for a tree.
    pub fn new(tree: &KinematicTree) -> Self {
        KinData {
            poses: vec![Pose::identity(); tree.links.len()],
            jacobian: Matrix6xX::zeros(tree.dof()),
        }
    }
}

impl RobotModel {
    /// Loads a robot from a URDF file; mesh paths resolve relative to its folder.
    pub fn from_urdf_file(path: impl AsRef<Path>, opts: &RobotOptions) -> Result<Self> {
        let path = path.as_ref();
        let text = crate::io::read_text(path, crate::io::MAX_MODEL_FILE_BYTES)?;
        Self::from_urdf_str_at(&text, &path.display().to_string(), path.parent(), opts)
    }

    /// Loads a robot from URDF text; relative mesh paths resolve against the current folder.
    pub fn from_urdf_str(text: &str, opts: &RobotOptions) -> Result<Self> {
        Self::from_urdf_str_at(text, "<string>", None, opts)
    }

    fn from_urdf_str_at(
        text: &str,
        source: &str,
        base_dir: Option<&Path>,
        opts: &RobotOptions,
    ) -> Result<Self> {
        let active = ActiveSet::Chain {
            base: opts.base_link.clone(),
            tip: opts.tip_link.clone(),
        };
        let tree = KinematicTree::from_urdf_str(
            text,
            source,
            base_dir,
            &active,
            Some(&opts.base_link),
            &opts.load,
        )?;
        let tip = tree.link_index(&opts.tip_link)?;
        let hand: Vec<usize> = match &opts.hand_links {
            // Every link rigid with the tip after the last planned joint: the tip's body
            // without the link that joint moves (the wrist flange), or, when the tip is that
            // link, the tip and everything below it. Hand joints are frozen, so the body's
            // descendants are in it too.
            None => {
                let body = tree.rigid_group(tip);
                (0..tree.links.len())
                    .filter(|&l| {
                        tree.rigid_group(l) == body && (Some(l) != body || body == Some(tip))
                    })
                    .collect()
            }
            Some(names) if names.is_empty() => {
                return Err(Error::Model {
                    file: tree.source.clone(),
                    element: "hand links",
                    name: "[]".into(),
                    message: format!(
                        "the list is empty: name the links of the hand, or leave `hand_links` out for the tip link `{}` and every link rigid with it",
                        opts.tip_link
                    ),
                });
            }
            Some(names) => {
                let mut v = Vec::new();
                for n in names {
                    let l = tree.link_index(n)?;
                    if tree.rigid_group(l) != tree.rigid_group(tip) {
                        return Err(Error::Model {
                            file: tree.source.clone(),
                            element: "hand link",
                            name: n.clone(),
                            message: format!(
                                "moves relative to the tip link `{}` (a planned joint lies between them); hand links ride rigidly on the tip",
                                opts.tip_link
                            ),
                        });
                    }
                    if v.contains(&l) {
                        return Err(Error::Model {
                            file: tree.source.clone(),
                            element: "hand link",
                            name: n.clone(),
                            message: "is listed twice".into(),
                        });
                    }
                    v.push(l);
                }
                v
            }
        };
        // Hand joints are frozen, so everything below the tip is rigid with it.
        debug_assert!(
            hand.iter()
                .all(|&l| tree.rigid_group(l) == tree.rigid_group(tip))
        );
        let hand_offsets = hand_offsets(&tree, tip, &hand);
        let chain: Vec<usize> = (0..tree.links.len())
            .filter(|&l| tree.is_ancestor(l, tip))
            .collect();
        Ok(RobotModel {
            tree,
            tip,
            hand,
            hand_offsets,
            chain,
        })
    }

    /// Number of planned joints.
    pub fn dof(&self) -> usize {
        self.tree.dof()
    }

    /// The same robot with its hand joints at `values` (see [`KinematicTree::refrozen`]):
    /// the open hand, or a hand between open and the preshape. `what` names the values in
    /// errors.
    pub fn with_hand(&self, values: &HashMap<String, Real>, what: &str) -> Result<RobotModel> {
        let tree = self.tree.refrozen(values, what)?;
        let hand_offsets = hand_offsets(&tree, self.tip, &self.hand);
        Ok(RobotModel {
            tree,
            hand_offsets,
            ..self.clone()
        })
    }

    /// Fresh scratch space for this model.
    pub fn data(&self) -> KinData {
        KinData::new(&self.tree)
    }

    /// Every link pose (into `data.poses`) with the base link at `base`; returns the tip pose.
    pub fn forward_kinematics(&self, q: &[Real], base: &Pose, data: &mut KinData) -> Pose {
        self.tree.forward(q, base, &mut data.poses);
        data.poses[self.tip]
    }

    /// The tip pose, computing only the links from the root to the tip (the hand and any
    /// side branches keep stale poses in `data`). What IK iterates on.
    pub fn tip_kinematics(&self, q: &[Real], base: &Pose, data: &mut KinData) -> Pose {
        self.tree
            .forward_subset(q, base, &self.chain, &mut data.poses);
        data.poses[self.tip]
    }

    /// The tip's geometric Jacobian (into `data.jacobian`), from the poses of the last
    /// [`RobotModel::forward_kinematics`] call.
    pub fn tip_jacobian(&self, data: &mut KinData) {
        let p_tip = data.poses[self.tip].translation.vector;
        for (c, j) in self.tree.active.iter().enumerate() {
            let pose = &data.poses[j.link];
            let axis = match self.tree.links[j.link].motion {
                Motion::Revolute(a) | Motion::Prismatic(a) => pose.rotation * a.into_inner(),
                Motion::Fixed => unreachable!("active joints move"),
            };
            let (lin, ang) = match j.kind {
                JointKind::Prismatic => (axis, Vec3::zeros()),
                _ => (axis.cross(&(p_tip - pose.translation.vector)), axis),
            };
            let mut col = data.jacobian.column_mut(c);
            col[0] = lin.x;
            col[1] = lin.y;
            col[2] = lin.z;
            col[3] = ang.x;
            col[4] = ang.y;
            col[5] = ang.z;
        }
    }
}
