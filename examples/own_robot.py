"""Bring your own robot and door: load URDFs, say which joint opens the object and where the
hand goes, and plan, without writing a scene file.

    python examples/own_robot.py [--view]

The paths below point at cage's bundled Panda and drawer so that the script runs as is;
replace them (and the link names, the joint, the seed grasp) with your own. URDFs with
`package://` meshes need `package_paths=[...]` (the folder holding the package).
"""
import argparse

import numpy as np

import cage

p = argparse.ArgumentParser()
p.add_argument("--view", action="store_true", help="open the browser viewer on the plan")
a = p.parse_args()
assets = cage.scenes.root()  # your files instead:
robot_urdf = assets / "robots/panda/panda.urdf"
object_urdf = assets / "objects/drawer.urdf"

robot = cage.RobotModel.from_urdf(
    robot_urdf, base_link="panda_link0", tip_link="panda_grasp",
    hand_links=["panda_grasp", "panda_hand", "panda_finger1", "panda_finger2"],  # allowed to touch the handle
    preshape={"panda_finger_joint1": 0.014},  # the fingers' fixed opening while caging
)
# The drawer 0.75 m in front of the robot, facing it.
drawer_pose = np.eye(4)
drawer_pose[:3, :3] = [[-1, 0, 0], [0, -1, 0], [0, 0, 1]]
drawer_pose[0, 3] = 0.75
drawer = cage.ObjectModel.from_urdf(object_urdf, joints=["drawer_slide"], handle_link="drawer_handle", pose=drawer_pose)

# The seed grasp: the tool frame in the handle's frame, around the bar (here: flipped to
# face it, 4 mm in). `cage.Scene.cage_test` says whether it cages before anything is grown.
seed = np.diag([1.0, -1.0, -1.0, 1.0])
seed[2, 3] = -0.004
scene = cage.Scene.from_models(
    robot, drawer, start=[0.0], goal=[0.3], step=0.02, seed_grasp=seed, name="my-drawer",
    home=[0.0, -0.785398, 0.0, -2.356194, 0.0, 1.570796, 0.785398],
)
verdict = scene.cage_test(scene.seed_grasp)
print(f"seed grasp cages: {verdict['caged']}")
grasps = cage.GraspSet.generate(scene, seed=0)
print(f"grasp set: {len(grasps)} grasps, {len(grasps.contact)} contact grasps")
result = cage.plan(scene, grasps, planner="discrete")
print(f"plan: {result.status} {result.reason} ({len(result)} steps, valid={result.valid})")
if a.view and result.solved:
    cage.view(scene, plan=result, grasps=grasps).wait()
