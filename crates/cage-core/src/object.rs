//! Articulated objects: doors, drawers, cupboards.
//!
//! Entry points: [`ArticulatedObject::from_urdf_file`], [`ArticulatedObject::task_frame`],
//! [`ArticulatedObject::range`], [`ArticulatedObject::forward`].
//!
//! The configuration space R is the product of the actuated joints' ranges (designed for
//! k ≥ 1 joints). The task frame T_rho is the world pose of the handle link.

use std::path::Path;

use crate::error::{Error, Result};
use crate::math::{Pose, Real};
use crate::model::{ActiveSet, KinData, KinematicTree, LoadOptions};

/// An object whose actuated joints the robot moves.
#[derive(Debug, Clone)]
pub struct ArticulatedObject {
    pub tree: KinematicTree,
    /// Index of the handle link (the task frame).
    pub handle: usize,
    /// Pose of the object's root link in the world.
    pub pose: Pose,
}

impl ArticulatedObject {
    /// Loads an object URDF; `joints` are the actuated joints (in order), `handle_link` the
    /// link whose frame is the task frame, `pose` the root link's pose in the world.
    pub fn from_urdf_file(
        path: impl AsRef<Path>,
        joints: &[String],
        handle_link: &str,
        pose: Pose,
        opts: &LoadOptions,
    ) -> Result<Self> {
        let path = path.as_ref();
        let text = crate::io::read_text(path, crate::io::MAX_MODEL_FILE_BYTES)?;
        Self::from_urdf_str_at(
            &text,
            &path.display().to_string(),
            path.parent(),
            joints,
            handle_link,
            pose,
            opts,
        )
    }

    /// As [`ArticulatedObject::from_urdf_file`], from URDF text.
    pub fn from_urdf_str(
        text: &str,
        joints: &[String],
        handle_link: &str,
        pose: Pose,
        opts: &LoadOptions,
    ) -> Result<Self> {
        Self::from_urdf_str_at(text, "<string>", None, joints, handle_link, pose, opts)
    }

    fn from_urdf_str_at(
        text: &str,
        source: &str,
        dir: Option<&Path>,
        joints: &[String],
        handle_link: &str,
        pose: Pose,
        opts: &LoadOptions,
    ) -> Result<Self> {
        if joints.is_empty() {
            return Err(Error::Invalid {
                what: format!("{source}: object joints"),
                message: "name at least one actuated joint".into(),
            });
        }
        let tree = KinematicTree::from_urdf_str(
            text,
            source,
            dir,
            &ActiveSet::Named(joints.to_vec()),
            None,
            opts,
        )?;
        let handle = tree.link_index(handle_link)?;
        if !tree.active.iter().any(|j| tree.is_ancestor(j.link, handle)) {
            return Err(Error::Model {
                file: tree.source.clone(),
                element: "handle link",
                name: handle_link.to_string(),
                message: format!("does not move with any of the actuated joints {:?}", joints),
            });
        }
        Ok(ArticulatedObject { tree, handle, pose })
    }

    /// Number of actuated joints (k).
    pub fn dof(&self) -> usize {
        self.tree.dof()
    }

    /// `(lower, upper)` of each actuated joint.
    pub fn range(&self) -> Vec<(Real, Real)> {
        self.tree.limits()
    }

    /// Fresh scratch space.
    pub fn data(&self) -> KinData {
        KinData::new(&self.tree)
    }

    /// Every link pose in the world at configuration `rho`.
    pub fn forward(&self, rho: &[Real], data: &mut KinData) {
        self.tree.forward(rho, &self.pose, &mut data.poses);
    }

    /// The task frame T_rho (world pose of the handle link) at `rho`.
    pub fn task_frame(&self, rho: &[Real], data: &mut KinData) -> Pose {
        self.forward(rho, data);
        data.poses[self.handle]
    }

    /// Checks that `rho` has k finite entries within the range.
    pub fn check_rho(&self, rho: &[Real], what: &str) -> Result<()> {
        self.tree.check_q(rho, what)?;
        for (j, &v) in self.tree.active.iter().zip(rho) {
            if v < j.lower - 1e-12 || v > j.upper + 1e-12 {
                return Err(Error::OutOfRange {
                    file: self.tree.source.clone(),
                    element: format!("{what}: joint `{}`", j.name),
                    value: v,
                    lower: j.lower,
                    upper: j.upper,
                });
            }
        }
        Ok(())
    }
}
