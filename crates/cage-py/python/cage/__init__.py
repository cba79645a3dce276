"""cage: manipulation planning with caging grasps.

Load a scene, query kinematics and collisions with numpy arrays::

    import cage, numpy as np
    scene = cage.Scene.load("assets/scenes/wam-easy.toml")
    poses = scene.robot.fk(scene.home)            # (links, 4, 4)
    scene.in_collision(scene.home)                # bool

Plan the task (grasp set loaded from the cache beside the scene, or generated)::

    result = cage.plan(scene, planner="discrete", time_limit=2.0)
    result.status, result.reason                  # "solved", ""
    result.q, result.rho, result.grasp_index      # (n, dof), (n, k), (n,) arrays
    result.save("plan.json")

Watch it in the browser, record it, run sweeps on a cluster (extras ``cage[view]``,
``cage[ray]``)::

    viewer = cage.view(scene, plan=result)        # viser on http://localhost:8080
    cage.record(scene, result, "plan.rrd")        # a rerun recording
    cage.experiment(scene, trials=2000, executor="ray")
    cage.scenes.path("wam-easy")                  # the bundled scenes, inside the package

Poses are 4x4 homogeneous matrices; where a quaternion appears it is in
**w, x, y, z** order (pybullet and ROS use x, y, z, w).
Every error raised for bad input derives from :class:`cage.CageError`.
"""
from ._cage import (
    CageError,
    CageIOError,
    GraspFileError,
    GraspSet,
    IkResult,
    InvalidValueError,
    MeshError,
    ModelError,
    ObjectModel,
    Plan,
    PlanFileError,
    RobotModel,
    Scene,
    SceneError,
    UnknownNameError,
    UrdfError,
    __version__,
    experiment,
    matrix_to_xyz_quat_wxyz,
    motion,
    seed,
    place,
    plan,
    run_shard,
    simulate,
    task,
    time_parameterize,
)
from . import distributed, scenes
from ._extras import MissingDependencyError
from .record import record
from .view import Viewer, view

__all__ = [
    "CageError",
    "CageIOError",
    "GraspFileError",
    "GraspSet",
    "IkResult",
    "InvalidValueError",
    "MeshError",
    "ModelError",
    "ObjectModel",
    "Plan",
    "PlanFileError",
    "RobotModel",
    "Scene",
    "SceneError",
    "UnknownNameError",
    "UrdfError",
    "__version__",
    "experiment",
    "matrix_to_xyz_quat_wxyz",
    "MissingDependencyError",
    "motion",
    "seed",
    "place",
    "plan",
    "record",
    "run_shard",
    "distributed",
    "scenes",
    "simulate",
    "task",
    "time_parameterize",
    "view",
    "Viewer",
]
