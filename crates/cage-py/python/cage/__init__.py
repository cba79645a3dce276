"""cage: manipulation planning with caging grasps.

Load a scene, query kinematics and collisions with numpy arrays::

    import cage, numpy as np
    scene = cage.Scene.load("assets/scenes/wam-easy.toml")
    poses = scene.robot.fk(scene.home)            # (links, 4, 4)
    scene.in_collision(scene.home)                # bool

Poses are 4x4 homogeneous matrices; where a quaternion appears it is in
**w, x, y, z** order (pybullet and ROS use x, y, z, w).
Every error raised for bad input derives from :class:`cage.CageError`.
"""
from ._cage import (
    CageError,
    CageIOError,
    GraspSet,
    IkResult,
    InvalidValueError,
    MeshError,
    ModelError,
    RobotModel,
    Scene,
    SceneError,
    UnknownNameError,
    UrdfError,
    __version__,
    matrix_to_xyz_quat_wxyz,
)

__all__ = [
    "CageError",
    "CageIOError",
    "GraspSet",
    "IkResult",
    "InvalidValueError",
    "MeshError",
    "ModelError",
    "RobotModel",
    "Scene",
    "SceneError",
    "UnknownNameError",
    "UrdfError",
    "__version__",
    "matrix_to_xyz_quat_wxyz",
]
