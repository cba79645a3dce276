"""An independent second engine for `cage simulate`: the scene's URDFs converted to MJCF here
(from the files, not from cage's models) and played in MuJoCo with the same torque limits,
damping, friction and densities and the same trajectory (from `cage.simulate`'s result):
the arm's joints and the hand's (every movable joint of the hand is a MuJoCo joint, driven
by a PD servo to the trajectory's hand channels, the mimic joints to their leaders'), with
every contact on.

Only what the bundled scenes use: primitive collision shapes (box, cylinder, sphere), box
obstacles, robots whose URDF root is the scene's base link.
"""

from __future__ import annotations

import math
import pathlib
import tomllib
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

# Joint servo of the MuJoCo side: a PD law on each planned joint with a rotor inertia
# (armature) that keeps an explicit PD at 1 ms stable, the torque clipped at the effort.
ARMATURE = 0.1
KP = 2000.0
KV = 2.0 * math.sqrt(KP * ARMATURE)
TIMESTEP = 0.001


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ]
    )


def axis_angle(axis: np.ndarray, a: float) -> np.ndarray:
    axis = axis / np.linalg.norm(axis)
    return np.concatenate([[math.cos(a / 2)], math.sin(a / 2) * axis])


def rpy_quat(rpy: list[float]) -> np.ndarray:
    r, p, y = rpy
    qx = axis_angle(np.array([1.0, 0, 0]), r)
    qy = axis_angle(np.array([0, 1.0, 0]), p)
    qz = axis_angle(np.array([0, 0, 1.0]), y)
    return quat_mul(qz, quat_mul(qy, qx))


def rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    p = np.concatenate([[0.0], v])
    qc = q * np.array([1, -1, -1, -1])
    return quat_mul(quat_mul(q, p), qc)[1:]


def floats(s: str | None, default: list[float]) -> list[float]:
    return [float(x) for x in s.split()] if s else default


@dataclass
class Joint:
    name: str
    kind: str
    parent: str
    child: str
    xyz: list[float]
    rpy: list[float]
    axis: list[float]
    lower: float = 0.0
    upper: float = 0.0
    effort: float = 0.0
    mimic: tuple[str, float, float] | None = None


@dataclass
class Urdf:
    links: dict[str, list[ET.Element]] = field(default_factory=dict)
    joints: list[Joint] = field(default_factory=list)

    @staticmethod
    def load(path: pathlib.Path) -> "Urdf":
        root = ET.parse(path).getroot()
        u = Urdf()
        for link in root.findall("link"):
            u.links[link.get("name", "")] = link.findall("collision")
        for j in root.findall("joint"):
            o = j.find("origin")
            lim = j.find("limit")
            m = j.find("mimic")
            u.joints.append(
                Joint(
                    name=j.get("name", ""),
                    kind=j.get("type", "fixed"),
                    parent=j.find("parent").get("link"),  # type: ignore[union-attr]
                    child=j.find("child").get("link"),  # type: ignore[union-attr]
                    xyz=floats(o.get("xyz") if o is not None else None, [0, 0, 0]),
                    rpy=floats(o.get("rpy") if o is not None else None, [0, 0, 0]),
                    axis=floats(j.find("axis").get("xyz") if j.find("axis") is not None else None, [1, 0, 0]),  # type: ignore[union-attr]
                    lower=float(lim.get("lower", 0)) if lim is not None else 0.0,
                    upper=float(lim.get("upper", 0)) if lim is not None else 0.0,
                    effort=float(lim.get("effort", 0)) if lim is not None else 0.0,
                    mimic=(m.get("joint", ""), float(m.get("multiplier", 1)), float(m.get("offset", 0)))
                    if m is not None
                    else None,
                )
            )
        return u

    def root(self) -> str:
        children = {j.child for j in self.joints}
        return next(name for name in self.links if name not in children)

    def frozen_value(self, j: Joint, given: dict[str, float]) -> float:
        if j.name in given:
            return given[j.name]
        if j.mimic is not None:
            leader = next(x for x in self.joints if x.name == j.mimic[0])
            return j.mimic[1] * self.frozen_value(leader, given) + j.mimic[2]
        return min(max(0.0, j.lower), j.upper) if j.kind != "continuous" else 0.0

    def chain(self, base: str, tip: str) -> list[Joint]:
        """The joints from base to tip."""
        by_child = {j.child: j for j in self.joints}
        out = []
        link = tip
        while link != base:
            j = by_child[link]
            out.append(j)
            link = j.parent
        return out[::-1]


def geoms(link: list[ET.Element], cls: str, density: float, prefix: str) -> str:
    out = []
    for i, c in enumerate(link):
        o = c.find("origin")
        xyz = floats(o.get("xyz") if o is not None else None, [0, 0, 0])
        q = rpy_quat(floats(o.get("rpy") if o is not None else None, [0, 0, 0]))
        g = c.find("geometry")
        assert g is not None
        if (b := g.find("box")) is not None:
            size = " ".join(str(s / 2) for s in floats(b.get("size"), []))
            kind = "box"
        elif (cy := g.find("cylinder")) is not None:
            size = f"{cy.get('radius')} {float(cy.get('length', 0)) / 2}"
            kind = "cylinder"
        elif (sp := g.find("sphere")) is not None:
            size = f"{sp.get('radius')}"
            kind = "sphere"
        else:
            raise NotImplementedError("the MuJoCo peer reads primitive shapes only")
        out.append(
            f'<geom name="{prefix}{i}" class="{cls}" type="{kind}" size="{size}" '
            f'pos="{xyz[0]} {xyz[1]} {xyz[2]}" quat="{" ".join(map(str, q))}" density="{density}"/>'
        )
    return "\n".join(out)


def bodies(
    u: Urdf,
    link: str,
    free: set[str],
    given: dict[str, float],
    cls_of: Any,
    density: float,
    damping: float,
    prefix: str,
) -> str:
    """The body tree below `link` (its geoms, then each child)."""
    out = [geoms(u.links.get(link, []), cls_of(link), density, f"{prefix}{link}/")]
    for j in u.joints:
        if j.parent != link:
            continue
        pos = np.array(j.xyz, dtype=float)
        q = rpy_quat(j.rpy)
        axis = np.array(j.axis, dtype=float)
        joint_xml = ""
        if j.kind in ("revolute", "continuous", "prismatic"):
            if j.name in free:
                kind = "slide" if j.kind == "prismatic" else "hinge"
                limited = "false" if j.kind == "continuous" else "true"
                joint_xml = (
                    f'<joint name="{prefix}{j.name}" type="{kind}" axis="{axis[0]} {axis[1]} {axis[2]}" '
                    f'limited="{limited}" range="{j.lower} {j.upper}" damping="{damping}" '
                    f'armature="{ARMATURE if prefix == "r/" else 0.0}"/>'
                )
            else:
                v = u.frozen_value(j, given)
                if j.kind == "prismatic":
                    pos = pos + rotate(q, axis * v)
                else:
                    q = quat_mul(q, axis_angle(axis, v))
        out.append(
            f'<body name="{prefix}{j.child}" pos="{pos[0]} {pos[1]} {pos[2]}" quat="{" ".join(map(str, q))}">'
            + joint_xml
            + bodies(u, j.child, free, given, cls_of, density, damping, prefix)
            + "</body>"
        )
    return "\n".join(out)


@dataclass
class Peer:
    model: mujoco.MjModel
    data: mujoco.MjData
    robot_joints: list[str]
    object_joints: list[str]
    efforts: np.ndarray
    hand_geoms: list[int]
    # The hand's movable joints (driven ones and the joints that mimic them).
    hand_joints: list[Joint]
    preshape: dict[str, float]


def build(scene_file: pathlib.Path, base: list[float], sim: dict[str, Any] | None = None) -> Peer:
    """The scene in MuJoCo with the robot's base at `base` = [x, y, z, qw, qx, qy, qz]."""
    sc = tomllib.loads(scene_file.read_text())
    here = scene_file.parent
    s = {"damping": 2.0, "friction": 0.3, "robot_density": 1000.0, "object_density": 500.0, "default_effort": 50.0}
    s.update(sc.get("sim", {}))
    s.update(sim or {})
    robot = Urdf.load(here / sc["robot"]["urdf"])
    chain = [j for j in robot.chain(sc["robot"]["base_link"], sc["robot"]["tip_link"]) if j.kind != "fixed"]
    planned = [j.name for j in chain]
    assert robot.root() == sc["robot"]["base_link"]
    # The hand: the last planned joint's child and everything below it.
    hand_links = {chain[-1].child}
    grew = True
    while grew:
        grew = False
        for j in robot.joints:
            if j.parent in hand_links and j.child not in hand_links:
                hand_links.add(j.child)
                grew = True
    obj = Urdf.load(here / sc["object"]["urdf"])
    task_joints = list(sc["object"]["joints"])
    op = sc["object"].get("pose", {})
    oq = rpy_quat(op.get("rpy", [0, 0, 0]))
    oxyz = op.get("xyz", [0, 0, 0])
    obstacles = []
    for k, ob in enumerate(sc.get("obstacles", [])):
        if "box" not in ob:
            raise NotImplementedError("the MuJoCo peer reads box obstacles only")
        p = ob.get("pose", {})
        q = rpy_quat(p.get("rpy", [0, 0, 0]))
        x = p.get("xyz", [0, 0, 0])
        half = " ".join(str(v / 2) for v in ob["box"])
        obstacles.append(
            f'<geom name="obstacle{k}" class="obstacle" type="box" size="{half}" pos="{x[0]} {x[1]} {x[2]}" '
            f'quat="{" ".join(map(str, q))}"/>'
        )
    preshape = dict(sc["robot"].get("preshape", {}))
    hand_joints = [j for j in robot.joints if j.kind != "fixed" and j.child in hand_links and j.name not in planned]
    friction = s["friction"]
    xml = f"""
<mujoco model="peer">
  <compiler angle="radian" inertiafromgeom="true" boundmass="1e-4" boundinertia="1e-8"/>
  <option timestep="{TIMESTEP}" gravity="0 0 {-9.81 if s.get('gravity') else 0}" integrator="implicitfast"/>
  <default>
    <geom friction="{friction} 0.005 0.0001" condim="3" solref="0.004 1"/>
    <default class="arm"><geom contype="3" conaffinity="0"/></default>
    <default class="hand"><geom contype="3" conaffinity="0"/></default>
    <default class="object"><geom contype="0" conaffinity="2"/></default>
    <default class="fixed_object"><geom contype="0" conaffinity="2"/></default>
    <default class="obstacle"><geom contype="0" conaffinity="1"/></default>
  </default>
  <worldbody>
    {"".join(obstacles)}
    <body name="r/{robot.root()}" pos="{base[0]} {base[1]} {base[2]}" quat="{base[3]} {base[4]} {base[5]} {base[6]}">
      {bodies(robot, robot.root(), set(planned) | {j.name for j in hand_joints}, preshape, lambda l: "hand" if l in hand_links else "arm", s["robot_density"], 0.0, "r/")}
    </body>
    <body name="o/{obj.root()}" pos="{oxyz[0]} {oxyz[1]} {oxyz[2]}" quat="{" ".join(map(str, oq))}">
      {bodies(obj, obj.root(), set(task_joints), {}, lambda l: "object", s["object_density"], s["damping"], "o/")}
    </body>
  </worldbody>
</mujoco>
"""
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    effort = s.get("effort", {})
    efforts = np.array(
        [effort.get(j.name, j.effort if j.effort > 0 else s["default_effort"]) for j in chain], dtype=float
    )
    hand = [
        i
        for i in range(m.ngeom)
        if m.geom(i).name.startswith("r/") and m.geom(i).name.split("/")[1] in hand_links
    ]
    return Peer(m, d, planned, task_joints, efforts, hand, hand_joints, preshape)


def hand_targets(peer: Peer, names: list[str], values: np.ndarray) -> np.ndarray:
    """Every hand joint's target: the driven ones from `values` (in `names` order), a joint
    that mimics another from its leader's, the rest at the preshape."""
    given = dict(zip(names, (float(v) for v in values)))
    by_name = {j.name: j for j in peer.hand_joints}

    def value(j: Joint) -> float:
        if j.name in given:
            return given[j.name]
        if j.mimic is not None and j.mimic[0] in by_name:
            return j.mimic[1] * value(by_name[j.mimic[0]]) + j.mimic[2]
        return peer.preshape.get(j.name, min(max(0.0, j.lower), j.upper))

    return np.array([value(j) for j in peer.hand_joints], dtype=float)


def play(peer: Peer, traj: dict[str, Any], settle: float = 0.5) -> dict[str, Any]:
    """Plays `traj` (the `trajectory` of a `cage.simulate` result) from its first sample."""
    m, d = peer.model, peer.data
    rq = [m.joint(f"r/{n}").qposadr[0] for n in peer.robot_joints]
    rv = [m.joint(f"r/{n}").dofadr[0] for n in peer.robot_joints]
    oq = [m.joint(f"o/{n}").qposadr[0] for n in peer.object_joints]
    t, q, qd, rho = traj["t"], traj["q"], traj["qd"], traj["rho"]
    names, hq = list(traj["hand_joint_names"]), traj["hand_q"]
    hqa = [m.joint(f"r/{j.name}").qposadr[0] for j in peer.hand_joints]
    hva = [m.joint(f"r/{j.name}").dofadr[0] for j in peer.hand_joints]
    h_eff = np.array([j.effort if j.effort > 0 else 50.0 for j in peer.hand_joints], dtype=float)
    d.qpos[rq] = q[0]
    d.qpos[oq] = rho[0]
    d.qpos[hqa] = hand_targets(peer, names, hq[0])
    mujoco.mj_forward(m, d)
    end = float(t[-1])
    steps = int(math.ceil((end + settle) / TIMESTEP))
    lag = 0.0
    k = 0
    for i in range(1, steps + 1):
        now = min(i * TIMESTEP, end)
        while k + 1 < len(t) and t[k + 1] <= now:
            k += 1
        if k + 1 < len(t) and t[k + 1] > t[k]:
            w = (now - t[k]) / (t[k + 1] - t[k])
            qt = q[k] + w * (q[k + 1] - q[k])
            vt = qd[k] + w * (qd[k + 1] - qd[k])
            rt = rho[k] + w * (rho[k + 1] - rho[k])
            ht = hq[k] + w * (hq[k + 1] - hq[k])
        else:
            qt, vt, rt, ht = q[k], np.zeros_like(q[k]), rho[k], hq[k]
        tau = KP * (qt - d.qpos[rq]) + KV * (vt - d.qvel[rv])
        d.qfrc_applied[rv] = np.clip(tau, -peer.efforts, peer.efforts)
        if hqa:
            tau_h = KP * (hand_targets(peer, names, ht) - d.qpos[hqa]) - KV * d.qvel[hva]
            d.qfrc_applied[hva] = np.clip(tau_h, -h_eff, h_eff)
        mujoco.mj_step(m, d)
        lag = max(lag, float(np.max(np.abs(d.qpos[oq] - rt))))
    return {"final_rho": d.qpos[oq].copy(), "max_lag": lag}
