#!/usr/bin/env python3
"""Writes cage's robot and object URDFs from the published kinematic facts.

Run from the repository root: python3 assets/tools/make_assets.py
The outputs are committed; this script documents where every number comes from
(../shared/reference/models.md). Collision geometry is primitives.

Frame conventions (all Z up, metres, radians):
- puma560.urdf: standard DH (Craig's textbook Puma), base link on the floor.
- wam.urdf: Barrett WAM shoulder frame from the anchor table; base link 0.346 below it.
- manus.urdf: the reference's Y-up wheelchair frame mapped to Z-up by
  (x, y, z)_zup = (z, x, y)_yup (a rotation), wheelchair base on the floor.
- panda.urdf: Franka's published modified DH.
- Hands: the tip link is the grasp frame; its z axis is the approach direction.
"""
import math
import os

OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
PI = math.pi


def num(x):
    """Shortest text that reads back as exactly the same double."""
    x = float(x)
    return "0" if x == 0 else repr(x)


def f(v):
    return " ".join(num(x) for x in v)


class Urdf:
    def __init__(self, name, comment):
        self.name = name
        self.parts = [f'<?xml version="1.0"?>\n<!-- {comment} -->\n<robot name="{name}">']

    def link(self, name, shapes=()):
        s = [f'  <link name="{name}">']
        for sh in shapes:
            s.append("    <collision>")
            s.append(f'      <origin xyz="{f(sh["xyz"])}" rpy="{f(sh.get("rpy", (0, 0, 0)))}"/>')
            g = sh["geom"]
            s.append(f"      <geometry>{g}</geometry>")
            s.append("    </collision>")
        s.append("  </link>")
        self.parts.append("\n".join(s))

    def joint(self, name, kind, parent, child, xyz=(0, 0, 0), rpy=(0, 0, 0), axis=(0, 0, 1), limit=None, mimic=None):
        s = [f'  <joint name="{name}" type="{kind}">',
             f'    <parent link="{parent}"/>', f'    <child link="{child}"/>',
             f'    <origin xyz="{f(xyz)}" rpy="{f(rpy)}"/>']
        if kind != "fixed":
            s.append(f'    <axis xyz="{f(axis)}"/>')
        if limit is not None:
            s.append(f'    <limit lower="{num(limit[0])}" upper="{num(limit[1])}" effort="100" velocity="2"/>')
        if mimic is not None:
            s.append(f'    <mimic joint="{mimic[0]}" multiplier="{num(mimic[1])}" offset="{num(mimic[2])}"/>')
        s.append("  </joint>")
        self.parts.append("\n".join(s))

    def write(self, path):
        with open(os.path.join(OUT, path), "w") as fh:
            fh.write("\n".join(self.parts) + "\n</robot>\n")


def box(size, xyz=(0, 0, 0), rpy=(0, 0, 0)):
    return {"geom": f'<box size="{f(size)}"/>', "xyz": xyz, "rpy": rpy}


def cyl(r, length, xyz=(0, 0, 0), rpy=(0, 0, 0)):
    return {"geom": f'<cylinder radius="{num(r)}" length="{num(length)}"/>', "xyz": xyz, "rpy": rpy}


def sphere(r, xyz=(0, 0, 0)):
    return {"geom": f'<sphere radius="{num(r)}"/>', "xyz": xyz}


def segment(p0, p1, r):
    """A cylinder from p0 to p1 (URDF cylinders lie along z)."""
    d = [b - a for a, b in zip(p0, p1)]
    n = math.sqrt(sum(x * x for x in d))
    mid = [(a + b) / 2 for a, b in zip(p0, p1)]
    ux, uy, uz = (x / n for x in d)
    # rotation taking z to u: pitch about y then yaw about z.
    pitch = math.acos(max(-1.0, min(1.0, uz)))
    yaw = math.atan2(uy, ux)
    return cyl(r, n, mid, (0, pitch, yaw))


D = PI / 180


def rpy_of(R):
    """URDF rpy of a rotation matrix (rows)."""
    pitch = math.asin(max(-1.0, min(1.0, -R[2][0])))
    if abs(math.cos(pitch)) > 1e-9:
        roll = math.atan2(R[2][1], R[2][2])
        yaw = math.atan2(R[1][0], R[0][0])
    else:
        roll, yaw = math.atan2(-R[1][2], R[1][1]), 0.0
    return (roll, pitch, yaw)


# Manus grasp frame in the wrist frame: z (approach) = +x, x (across the fingers) = +z.
MANUS_GRASP_RPY = rpy_of([[0, 0, 1], [0, -1, 0], [1, 0, 0]])


def claw(u, parent, prefix, bar_r, finger_sep, palm_gap, tip_gap, finger_len_back, width, thick=0.012, tip_inner=0.008, mount_xyz=(0, 0, 0), mount_rpy=(0, 0, 0), finger_limits=(-45 * D, 6 * D), mount_body=None):
    """A two-finger claw whose tip frame ("{prefix}_grasp") sits at the centre of the bar it
    cages: z = approach, x = across the fingers. At preshape 0 the fingers are parallel at
    +-finger_sep/2 with tips curled in behind the bar (gap tip_inner to the axis)."""
    g = f"{prefix}_grasp"
    u.joint(f"{prefix}_grasp_joint", "fixed", parent, g, mount_xyz, mount_rpy)
    palm_face = -(bar_r + palm_gap)
    shapes = [box((2 * (finger_sep / 2 + thick), width + 0.01, 0.03), (0, 0, palm_face - 0.015))]
    if mount_body:
        shapes.append(mount_body)
    u.link(g, shapes)
    tip_z0 = bar_r + tip_gap
    for side, sgn in (("left", 1), ("right", -1)):
        fl = f"{prefix}_finger_{side}"
        pivot = (sgn * finger_sep / 2, 0, palm_face)
        mimic = None if side == "left" else (f"{prefix}_finger_left_joint", 1, 0)
        u.joint(f"{prefix}_finger_{side}_joint", "revolute", g, fl, pivot, (0, 0, 0), (0, -sgn, 0), finger_limits, mimic)
        length = tip_z0 + thick - palm_face
        tip_w = finger_sep / 2 - thick / 2 - tip_inner
        u.link(fl, [
            box((thick, width, length), (0, 0, length / 2)),
            box((tip_w, width, thick), (-sgn * (thick / 2 + tip_w / 2), 0, length - thick / 2)),
        ])


# ---------------------------------------------------------------- Puma 560 ----
def puma():
    u = Urdf("puma560", "Puma 560, standard DH (a2 .4318, a3 .0203, d3 .15, d4 .4318), Z up, base on the floor; claw grasp frame 0.175 past the wrist centre")
    h = 0.6604  # shoulder height of the textbook Puma pedestal
    u.link("puma_base", [cyl(0.11, h - 0.12, (0, 0, (h - 0.12) / 2)), cyl(0.2, 0.02, (0, 0, 0.01))])
    dh = [  # a, alpha, d
        (0.0, PI / 2, 0.0),
        (0.4318, 0.0, 0.0),
        (0.0203, -PI / 2, 0.15),
        (0.0, PI / 2, 0.4318),
        (0.0, -PI / 2, 0.0),
        (0.0, 0.0, 0.0),
    ]
    lim = [(-160, 160), (-45, 225), (-225, 45), (-110, 170), (-100, 100), (-266, 266)]
    geoms = [
        [cyl(0.095, 0.18, (0, 0, -0.01))],
        [segment((0.0, 0, 0), (0.4318, 0, 0), 0.07), cyl(0.085, 0.2, (0, 0, 0.07))],
        [segment((0, 0, 0.04), (0.0203, 0, 0.15), 0.065)],
        [segment((0, 0, 0.06), (0, 0, 0.4318 - 0.06), 0.045)],
        [sphere(0.045)],
        [cyl(0.035, 0.05, (0, 0, 0.025))],
    ]
    parent = "puma_base"
    xyz, rpy = (0, 0, h), (0, 0, 0)
    for i in range(6):
        name = f"puma_link{i + 1}"
        u.joint(f"puma_joint{i + 1}", "revolute", parent, name, xyz, rpy, (0, 0, 1), (lim[i][0] * D, lim[i][1] * D))
        u.link(name, geoms[i])
        a, al, d = dh[i]
        xyz, rpy = (a, 0, d), (al, 0, 0)
        parent = name
    # claw: grasp frame 0.175 past the wrist centre along z6; cupboard bar r 0.01
    claw(u, "puma_link6", "claw", bar_r=0.010, finger_sep=0.056, palm_gap=0.012, tip_gap=0.006, finger_len_back=0, width=0.03,
         mount_xyz=(0, 0, 0.175), mount_body=cyl(0.03, 0.1, (0, 0, -0.175 + 0.1)))
    u.write("robots/puma560/puma560.urdf")


# ---------------------------------------------------------------- WAM + BH ----
def wam():
    u = Urdf("wam", "Barrett WAM 7-DOF + BH-280 hand. Z up; base link 0.346 below the shoulder, shoulder frame from the anchor table; tip link bh_grasp: palm centre, z out of the palm")
    # A pedestal carries the base link 0.75 m above the floor (the cabinet scene's mounting),
    # so base placements move the robot and its stand together.
    u.link("wam_pedestal", [box((0.4, 0.4, 0.74), (0.17, 0.14, 0.37))])
    u.joint("wam_pedestal_joint", "fixed", "wam_pedestal", "wam_base", (0, 0, 0.75))
    u.link("wam_base", [box((0.3, 0.3, 0.2), (0.22 - 0.05, 0.14, 0.1)), cyl(0.11, 0.12, (0.22, 0.14, 0.26))])
    lim = [(-150, 150), (-113, 113), (-157, 157), (-50, 180), (-275, 75), (-90, 90), (-172, 172)]
    joints = [  # origin relative to previous link frame, axis
        ((0.22, 0.14, 0.346), (0, 0, 1)),
        ((0, 0, 0), (0, 1, 0)),
        ((0, 0, 0), (0, 0, 1)),
        ((0.045, 0, 0.55), (0, 1, 0)),
        ((-0.045, 0, 0), (0, 0, 1)),
        ((0, 0, 0.30), (0, 1, 0)),
        ((0, 0, 0), (0, 0, 1)),
    ]
    geoms = [
        [cyl(0.1, 0.10, (0, 0, -0.07))],                          # shoulder yaw housing, below the pitch sphere
        [sphere(0.1)],                                             # shoulder pitch
        [segment((0, 0, 0.12), (0.045, 0, 0.45), 0.055)],          # upper arm
        [sphere(0.055, (0, 0, 0))],                                # elbow
        [segment((0, 0, 0.11), (0, 0, 0.24), 0.045)],              # forearm
        [sphere(0.045)],                                           # wrist pitch
        [cyl(0.04, 0.06, (0, 0, 0.03))],                           # wrist flange
    ]
    parent = "wam_base"
    for i, ((xyz, axis), g) in enumerate(zip(joints, geoms)):
        name = f"wam_link{i + 1}"
        u.joint(f"wam_joint{i + 1}", "revolute", parent, name, xyz, (0, 0, 0), axis, (lim[i][0] * D, lim[i][1] * D))
        u.link(name, g)
        parent = name
    # Barrett hand: palm plane 0.1515 from the wrist frame along z.
    u.joint("bh_mount", "fixed", "wam_link7", "bh_grasp", (0, 0, 0.1515))
    u.link("bh_grasp", [cyl(0.045, 0.08, (0, 0, -0.04 - 0.005)), box((0.12, 0.06, 0.02), (0, 0, -0.01))])
    fw, ft = 0.016, 0.012  # finger width (along the spread axis) and thickness
    spread = (0, 180 * D)
    for k, (x, y) in enumerate([(0.05, 0.025), (0.05, -0.025), (-0.05, 0.0)], start=1):
        base = f"bh_finger{k}_base"
        sgn = 1 if x > 0 else -1
        if k < 3:
            # fingers 1 and 2 turn about z at (0, +-0.025) (the spread), knuckles at x = 0.05
            u.joint(f"bh_spread{k}", "revolute", "bh_grasp", base, (0, y, 0), (0, 0, 0), (0, 0, 1 if k == 1 else -1), spread,
                    None if k == 1 else ("bh_spread1", 1, 0))
            kx = x
            u.link(base, [])
            kpar, kxyz = base, (kx, 0, 0.0)
        else:
            kpar, kxyz = "bh_grasp", (x, y, 0.0)
        prox = f"bh_finger{k}_proximal"
        dist = f"bh_finger{k}_distal"
        # positive angle curls the finger towards the palm centre
        u.joint(f"bh_finger{k}_joint", "revolute", kpar, prox, kxyz, (0, 0, 0), (0, -sgn, 0), (0, 140 * D))
        u.link(prox, [box((ft, fw, 0.07), (0, 0, 0.035))])
        u.joint(f"bh_finger{k}_distal_joint", "revolute", prox, dist, (0, 0, 0.07), (0, 0, 0), (0, -sgn, 0), (0, 140 * D),
                (f"bh_finger{k}_joint", 0.3333, 0.8727))
        u.link(dist, [box((ft, fw, 0.056), (0, 0, 0.028))])
    u.write("robots/wam/wam.urdf")


# ------------------------------------------------------------------ Manus -----
def manus():
    u = Urdf("manus", "Manus (Exact Dynamics) 6-DOF assistive arm on a wheelchair. Reference Y-up wheelchair frame mapped to Z-up by (x,y,z)=(z,x,y)_yup; the wheelchair frame sits 0.62 m above the floor")
    h = 0.62
    def zup(p):  # Y-up reference point -> Z-up, lifted to the floor frame
        return (p[2], p[0], p[1] + h)
    anchors_yup = [
        ((0.0454, -0.1476, 0.4671), (0, 0, -1)),   # J0 axis -Y -> -Z
        ((-0.0847, 0.3024, 0.4671), (0, -1, 0)),   # J1 axis -X -> -Y
        ((-0.0847, 0.3024, 0.8721), (0, -1, 0)),   # J2 axis -X -> -Y
        ((-0.0547, 0.3024, 1.0481), (-1, 0, 0)),   # J3 axis -Z -> -X
        ((-0.0547, 0.3024, 1.2031), (0, 0, 1)),    # J4 axis +Y -> +Z
        ((-0.0547, 0.3024, 1.2031), (-1, 0, 0)),   # J5 axis -Z -> -X
    ]
    lim = [(-179, 179)] * 4 + [(0, 120), (-179, 179)]
    # wheelchair: seat and frame to the side of and behind the arm's column
    j0 = zup(anchors_yup[0][0])
    u.link("wheelchair", [
        box((0.75, 0.6, 0.45), (j0[0] - 0.55, j0[1] + 0.42, 0.35)),       # seat and frame
        box((0.12, 0.6, 0.6), (j0[0] - 0.92, j0[1] + 0.42, 0.85)),        # backrest
        cyl(0.06, j0[2] - 0.15, (j0[0], j0[1], (j0[2] - 0.15) / 2 + 0.05)),  # arm column
    ])
    geoms = [
        [cyl(0.07, 0.5, (0, 0, 0.2))],                                   # J0: column top to shoulder height
        [segment((0, 0.0, 0), (0.405, 0, 0), 0.045)],                     # upper arm
        [segment((0.0, 0, 0), (0.176, 0.03, 0), 0.04)],                   # elbow to J3
        [segment((0.03, 0, 0), (0.155, 0, 0), 0.035)],                    # forearm
        [sphere(0.035)],                                                  # wrist
        [cyl(0.03, 0.06, (0.03, 0, 0), (0, PI / 2, 0))],                  # gripper base
    ]
    parent = "wheelchair"
    prev = (0, 0, 0)
    for i, ((p, axis), g) in enumerate(zip(anchors_yup, geoms)):
        pz = zup(p)
        rel = tuple(a - b for a, b in zip(pz, prev))
        name = f"manus_link{i}"
        u.joint(f"manus_joint{i}", "revolute", parent, name, rel, (0, 0, 0), axis, (lim[i][0] * D, lim[i][1] * D))
        u.link(name, g)
        parent, prev = name, pz
    # gripper: approach along +x of the wrist; finger pivots 0.0621 beyond the wrist, fingers to 0.1261.
    # grasp frame (z approach) 0.106 beyond the wrist; rotation maps z->+x, x->+z.
    claw(u, "manus_link5", "manus", bar_r=0.007, finger_sep=0.0572, palm_gap=0.037, tip_gap=0.005, finger_len_back=0, width=0.02,
         mount_xyz=(0.106, 0, 0), mount_rpy=MANUS_GRASP_RPY)
    u.write("robots/manus/manus.urdf")


# ------------------------------------------------------------------ Panda -----
def panda():
    u = Urdf("panda", "Franka Panda, published modified DH, Z up, base on the floor; gripper TCP 0.1034 past the flange, tip link panda_grasp (z approach, x across the fingers)")
    mdh = [  # a_{i-1}, d_i, alpha_{i-1}
        (0, 0.333, 0), (0, 0, -PI / 2), (0, 0.316, PI / 2), (0.0825, 0, PI / 2),
        (-0.0825, 0.384, -PI / 2), (0, 0, PI / 2), (0.088, 0, PI / 2),
    ]
    lim = [(-2.8973, 2.8973), (-1.7628, 1.7628), (-2.8973, 2.8973), (-3.0718, -0.0698),
           (-2.8973, 2.8973), (-0.0175, 3.7525), (-2.8973, 2.8973)]
    u.link("panda_link0", [cyl(0.09, 0.2, (0, 0, 0.1))])
    geoms = [
        [cyl(0.075, 0.2, (0, 0, -0.1))],
        [cyl(0.075, 0.15, (0, 0, 0), (PI / 2, 0, 0))],
        [cyl(0.065, 0.2, (0, 0, -0.1))],
        [cyl(0.065, 0.15, (0, 0, 0), (PI / 2, 0, 0))],
        [cyl(0.055, 0.22, (0, 0, -0.13)), cyl(0.05, 0.1, (0, 0.08, -0.02), (PI / 2, 0, 0))],
        [cyl(0.055, 0.12, (0, 0, 0), (PI / 2, 0, 0))],
        [cyl(0.05, 0.06, (0, 0, 0.04))],
    ]
    parent = "panda_link0"
    for i, ((a, d, al), g) in enumerate(zip(mdh, geoms)):
        name = f"panda_link{i + 1}"
        xyz = (a, -d * math.sin(al), d * math.cos(al))
        u.joint(f"panda_joint{i + 1}", "revolute", parent, name, xyz, (al, 0, 0), (0, 0, 1), lim[i])
        u.link(name, g)
        parent = name
    u.joint("panda_flange_joint", "fixed", "panda_link7", "panda_hand", (0, 0, 0.107), (0, 0, -PI / 4))
    u.link("panda_hand", [box((0.06, 0.2, 0.065), (0, 0, 0.035))])
    u.joint("panda_grasp_joint", "fixed", "panda_hand", "panda_grasp", (0, 0, 0.1034), (0, 0, PI / 2))
    u.link("panda_grasp")
    # fingers slide along the hand's y (the grasp frame's x); 0..0.04 each, finger2 mimics finger1
    for k, sgn in ((1, 1), (2, -1)):
        fl = f"panda_finger{k}"
        u.joint(f"panda_finger_joint{k}", "prismatic", "panda_hand", fl, (0, 0, 0.0584), (0, 0, 0), (0, sgn, 0), (0, 0.04),
                None if k == 1 else ("panda_finger_joint1", 1, 0))
        u.link(fl, [box((0.02, 0.012, 0.05), (0, sgn * 0.006, 0.027))])
    u.write("robots/panda/panda.urdf")


# ---------------------------------------------------------------- objects -----
def cabinet():
    u = Urdf("cabinet", "Kitchen cupboard with two doors (reference dimensions). Frame: x out of the doors, z up, origin at the carcass bottom centre. Handle frames: x out, y along the bar, z up")
    sh = []
    depth = 0.242
    cx = 0.121 - depth / 2  # carcass x centre: front at 0.121 (doors in front)
    for z in (0.021, 0.244, 0.547, 0.685):
        sh.append(box((depth, 0.626, 0.018), (cx, 0, z)))
    for y in (0.322, -0.322):
        sh.append(box((depth, 0.018, 0.694), (cx, y, 0.347)))
    sh.append(box((0.01, 0.662, 0.694), (cx - depth / 2 + 0.005, 0, 0.347)))
    u.link("cabinet", sh)
    for side, sgn in (("right", 1), ("left", -1)):
        hx, hy = 0.146, 0.31 * sgn
        door = f"{side}_door"
        u.joint(f"{side}_door_hinge", "revolute", "cabinet", door, (hx, hy, 0), (0, 0, 0), (0, 0, sgn), (0, PI / 2))
        u.link(door, [box((0.022, 0.325, 0.694), (0.132 - hx, 0.168 * sgn - hy, 0.347))])
        if side == "right":
            bar = (0.173, 0.116, 0.325)
            length, r, stand = 0.22, 0.008, (0.041, 0.185)
        else:
            bar = (0.173, -0.0735, 0.325)
            length, r, stand = 0.135, 0.008, (-0.0735 - 0.05, -0.0735 + 0.05)
        handle = f"{side}_handle"
        u.joint(f"{side}_handle_joint", "fixed", door, handle, (bar[0] - hx, bar[1] - hy, bar[2]))
        shapes = [cyl(r, length, (0, 0, 0), (PI / 2, 0, 0))]
        for ys in stand:
            shapes.append(cyl(0.006, 0.03, (-0.015, ys - bar[1], 0), (0, PI / 2, 0)))
        if side == "right":
            shapes.append(cyl(0.004, 0.108, (0, 0.041 - bar[1], 0.1125 - bar[2])))
            shapes.append(cyl(0.0225, 0.015, (0.163 - bar[0], 0.041 - bar[1], 0.525 - bar[2]), (0, PI / 2, 0)))
        u.link(handle, shapes)
    u.write("objects/cabinet.urdf")


def door():
    u = Urdf("door", "Hinged door with a lever handle in its frame (reference dimensions). Frame: x towards the side the door opens to, z up, origin on the floor at the hinge. Handle frame at the lever centre, axes as the door's")
    w = 0.92
    u.link("door_frame", [
        box((0.1, 0.1, 2.27), (-0.05, -0.05, 1.135)),
        box((0.1, 0.1, 2.27), (-0.05, w + 0.05, 1.135)),
        box((0.1, w + 0.2, 0.1), (-0.05, w / 2, 2.27 + 0.05)),
    ])
    u.joint("door_hinge", "revolute", "door_frame", "door_panel", (0, 0, 0), (0, 0, 0), (0, 0, -1), (0, 120 * D))
    u.link("door_panel", [box((0.0348, 0.914, 2.05), (-0.0174, 0.003 + 0.457, 0.01 + 1.025))])
    hub_y, hz = 0.85, 0.95
    lever_c = (0.057, hub_y - 0.05, hz)
    u.joint("handle_joint", "fixed", "door_panel", "door_handle", lever_c)
    u.link("door_handle", [
        cyl(0.015, 0.08, (0.024 - 0.057, 0.05, 0), (0, PI / 2, 0)),      # hub, x from -0.016 to 0.064
        box((0.014, 0.10, 0.03), (0, 0, 0)),                             # lever
        box((0.06, 0.028, 0.02), (-0.023, -0.05 + 0.014, 0)),            # tip turned back to the door
    ])
    u.write("objects/door.urdf")


def cupboard():
    u = Urdf("cupboard", "Wall cupboard with one door and a vertical bar handle. Frame: x out of the door, z up, origin at the carcass bottom centre; hinge on the -y edge. Handle frame at the bar centre")
    d, wdt, ht = 0.35, 0.36, 0.6
    u.link("cupboard", [
        box((d, 0.018, ht), (-d / 2, wdt / 2 - 0.009, ht / 2)),
        box((d, 0.018, ht), (-d / 2, -wdt / 2 + 0.009, ht / 2)),
        box((d, wdt, 0.018), (-d / 2, 0, 0.009)),
        box((d, wdt, 0.018), (-d / 2, 0, ht - 0.009)),
        box((0.01, wdt, ht), (-d + 0.005, 0, ht / 2)),
    ])
    u.joint("cupboard_hinge", "revolute", "cupboard", "cupboard_door", (0.0, -wdt / 2, 0), (0, 0, 0), (0, 0, -1), (0, 120 * D))
    u.link("cupboard_door", [box((0.02, wdt, ht), (0.01, wdt / 2, ht / 2))])
    bar = (0.02 + 0.05, wdt - 0.06, 0.3)
    u.joint("cupboard_handle_joint", "fixed", "cupboard_door", "cupboard_handle", bar)
    u.link("cupboard_handle", [
        cyl(0.01, 0.18, (0, 0, 0)),
        cyl(0.007, 0.05, (-0.025, 0, 0.075), (0, PI / 2, 0)),
        cyl(0.007, 0.05, (-0.025, 0, -0.075), (0, PI / 2, 0)),
    ])
    u.write("objects/cupboard.urdf")


def lever_cupboard():
    """A tall cupboard whose door has a lever handle on its own revolute joint: the lever
    must be turned down before the door swings (the latch is not modelled: the scene's
    waypoint path says it). Panda-sized: the lever at 0.55 m, 0.65 m from the robot."""
    u = Urdf("lever_cupboard", "Tall cupboard, one door with a lever handle that turns (its own joint). Frame: x out of the door, z up, origin at the carcass bottom centre; hinge on the -y edge. Lever frame on the door's face at the lever's axis: x out, y along the door, z up")
    d, wdt, ht = 0.4, 0.5, 1.0
    u.link("lever_cupboard", [
        box((d, 0.018, ht), (-d / 2, wdt / 2 - 0.009, ht / 2)),
        box((d, 0.018, ht), (-d / 2, -wdt / 2 + 0.009, ht / 2)),
        box((d, wdt, 0.018), (-d / 2, 0, 0.009)),
        box((d, wdt, 0.018), (-d / 2, 0, ht - 0.009)),
        box((0.01, wdt, ht), (-d + 0.005, 0, ht / 2)),
    ])
    u.joint("door_hinge", "revolute", "lever_cupboard", "lever_door", (0.0, -wdt / 2, 0), (0, 0, 0), (0, 0, -1), (0, 110 * D))
    u.link("lever_door", [box((0.02, wdt, ht), (0.01, wdt / 2, ht / 2))])
    # The lever turns about the door's normal (x); positive turns its free end down.
    u.joint("door_lever", "revolute", "lever_door", "lever", (0.02, wdt - 0.08, 0.55), (0, 0, 0), (1, 0, 0), (0, 0.8))
    # A loop lever: a front and a rear bar joined by the hub at one end and a return at
    # the free end, with a slot between the bars. The long standoff lets the wrist (5 cm
    # links) pass along the door face behind a hand whose fingers sit in the slot.
    stand, arm, t = 0.095, 0.14, 0.014        # standoff, lever length, bar thickness
    rear = 0.030                              # rear bar's back face, from the door
    y0, y1 = 0.01 - arm, 0.01                 # the bars' extent along the door
    slot = (rear + t, stand - t)              # x range between the bars
    u.link("lever", [
        cyl(0.012, stand, (stand / 2, 0, 0), (0, PI / 2, 0)),                           # hub
        box((t, arm, 0.045), (stand - t / 2, (y0 + y1) / 2, 0)),                        # front bar
        box((t, arm, 0.045), (rear + t / 2, (y0 + y1) / 2, 0)),                         # rear bar
        box((slot[1] - slot[0], 0.025, 0.033), ((slot[0] + slot[1]) / 2, y0 + 0.0125, 0)),  # return
    ])
    u.write("objects/lever_cupboard.urdf")


def drawer():
    u = Urdf("drawer", "Low cabinet with one top drawer and a horizontal bar handle. Frame: x out of the drawer front, z up, origin at the carcass bottom centre. Handle frame at the bar centre, y along the bar")
    d, wdt, ht = 0.45, 0.5, 0.45
    u.link("drawer_cabinet", [
        box((d, 0.018, ht), (-d / 2, wdt / 2 - 0.009, ht / 2)),
        box((d, 0.018, ht), (-d / 2, -wdt / 2 + 0.009, ht / 2)),
        box((d, wdt, 0.018), (-d / 2, 0, ht - 0.009)),
        box((0.02, wdt, ht - 0.15), (-0.01, 0, (ht - 0.15) / 2)),
    ])
    u.joint("drawer_slide", "prismatic", "drawer_cabinet", "drawer", (0, 0, 0), (0, 0, 0), (1, 0, 0), (0, 0.4))
    front_top = ht  # the front covers the carcass top edge, so a hand over it clears the top
    u.link("drawer", [
        box((0.02, wdt - 0.04, 0.13), (0.01, 0, front_top - 0.065)),
        box((0.4, wdt - 0.06, 0.012), (-0.2, 0, front_top - 0.125)),
        box((0.4, 0.012, 0.1), (-0.2, wdt / 2 - 0.04, front_top - 0.07)),
        box((0.4, 0.012, 0.1), (-0.2, -wdt / 2 + 0.04, front_top - 0.07)),
    ])
    bar = (0.02 + 0.04, 0, front_top - 0.02)
    u.joint("drawer_handle_joint", "fixed", "drawer", "drawer_handle", bar)
    u.link("drawer_handle", [
        cyl(0.008, 0.14, (0, 0, 0), (PI / 2, 0, 0)),
        cyl(0.006, 0.04, (-0.02, 0.06, 0), (0, PI / 2, 0)),
        cyl(0.006, 0.04, (-0.02, -0.06, 0), (0, PI / 2, 0)),
    ])
    u.write("objects/drawer.urdf")


if __name__ == "__main__":
    for sub in ("robots/puma560", "robots/wam", "robots/manus", "robots/panda", "objects"):
        os.makedirs(os.path.join(OUT, sub), exist_ok=True)
    puma(); wam(); manus(); panda(); cabinet(); door(); cupboard(); lever_cupboard(); drawer()
    print("wrote assets")
