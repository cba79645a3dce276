"""Plan playback in the browser (viser): ``cage.view(scene, plan=..., grasps=..., experiment=...)``.

The robot, the object at its configuration and the obstacles are drawn from the scene's
collision shapes; a plan, trajectory or whole task moves them together under a time slider
with a play button; a grasp set is drawn as small frames around the handle (contact grasps
as orange dots); an experiment's placements as coloured markers on the floor (blue: the
rigid baseline solves there too, green: only the relaxed planners, red: none).

Entry points: :func:`view` (start a server, return a :class:`Viewer`), :class:`Viewer`
(``url``, ``frame``, ``set_frame``, ``set_visible``, ``play``, ``pause``, ``wait``,
``close``).
"""
from __future__ import annotations

import socket
import threading
import time
from typing import Any, Optional

import numpy as np

from . import _cage, _motion
from ._extras import need


def _free_port(host: str, port: int) -> int:
    """`port` when it is free on `host` (0: any free port); a clear error when in use."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        try:
            s.bind((host, port))
        except OSError as e:
            raise _cage.CageIOError(
                f"cannot serve the viewer on {host}:{port}: {e.strerror or e}; pass another port (port=0 picks a free one)"
            ) from None
        return int(s.getsockname()[1])


class Viewer:
    """A running viser server showing one scene (and a plan, grasps, an experiment)."""

    def __init__(self, scene: "_cage.Scene", plan: Any, grasps: Optional["_cage.GraspSet"], experiment: Any,
                 host: str, port: int, force: bool = False) -> None:
        viser = need("viser", "view", "cage.view")
        self.scene = scene
        self.playback = _motion.playback(scene, plan, force)
        meshes = _motion.shape_meshes(scene)
        port = _free_port(host, port)
        self.server = viser.ViserServer(host=host, port=port, verbose=False)
        self.host, self.port = host, port
        self.url = f"http://{'127.0.0.1' if host == '0.0.0.0' else host}:{port}"
        self._lock = threading.Lock()
        self._playing = False
        self._stop = threading.Event()
        sc = self.server.scene
        sc.set_up_direction("+z")
        sc.add_grid("/floor", width=4.0, height=4.0, cell_size=0.1, section_size=0.5, position=(0.0, 0.0, 0.0))
        self._nodes = []
        self._meshes = meshes
        for i, m in enumerate(meshes):
            self._nodes.append(
                sc.add_mesh_simple(f"/{m.group}/{m.owner}/{i}", m.vertices, m.faces, color=m.color, flat_shading=True)
            )
        if grasps is not None:
            poses, contact = _motion.grasp_frames(scene, grasps, self.playback.rho[0])
            wxyz = np.array([_motion.quat_wxyz(p) for p in poses]).reshape(-1, 4)
            sc.add_batched_axes("/grasps", wxyz, poses[:, :3, 3].reshape(-1, 3), axes_length=0.02, axes_radius=0.001)
            if contact.any():
                sc.add_point_cloud("/grasps_contact", poses[contact, :3, 3], colors=(255, 140, 0), point_size=0.008,
                                   point_shape="circle")
        if experiment is not None:
            pos, yaw, col = _motion.feasibility_markers(experiment)
            if len(pos):
                sc.add_point_cloud("/placements", pos, colors=col, point_size=0.03, point_shape="circle")
                tips = pos + 0.06 * np.stack([np.cos(yaw), np.sin(yaw), np.zeros_like(yaw)], axis=1)
                seg = np.stack([pos, tips], axis=1)
                sc.add_line_segments("/placements_heading", seg, colors=np.repeat(col[:, None, :], 2, axis=1),
                                     thickness=0.004)
        # Look at the robot and the handle from the side of the line between them, a little
        # from the robot's side and above, far enough to see both.
        base = self.playback.base[:3, 3]
        handle = scene.task_frame(self.playback.rho[0])[:3, 3]
        centre = 0.5 * (base + handle) + np.array([0.0, 0.0, 0.4])
        along = base - handle
        along[2] = 0.0
        along = along / max(float(np.linalg.norm(along)), 1e-9)
        side = np.array([-along[1], along[0], 0.0])
        reach = max(float(np.linalg.norm(base - handle)), 0.6)
        cam = self.server.initial_camera
        cam.look_at = tuple(centre)
        cam.position = tuple(centre + reach * (1.6 * side + 0.9 * along + np.array([0.0, 0.0, 0.9])))
        cam.up = (0.0, 0.0, 1.0)
        n = len(self.playback.t)
        gui = self.server.gui
        self._slider = gui.add_slider("frame", min=0, max=max(n - 1, 1), step=1, initial_value=0, disabled=n < 2)
        self._time = gui.add_text("t (s)", initial_value=f"{self.playback.t[0]:.3f}", disabled=True)
        self._play = gui.add_button("play / pause", disabled=n < 2)
        self._speed = gui.add_slider("speed", min=0.1, max=4.0, step=0.1, initial_value=1.0)

        def on_slider(_: Any) -> None:
            self._show(int(self._slider.value))

        def on_play(_: Any) -> None:
            self._playing = not self._playing

        self._slider.on_update(on_slider)
        self._play.on_click(on_play)

        self._show(0)
        self._thread = threading.Thread(target=self._run, name="cage-view-player", daemon=True)
        self._thread.start()

    @property
    def frames(self) -> int:
        """How many frames the playback has."""
        return len(self.playback.t)

    @property
    def frame(self) -> int:
        """The frame shown now."""
        return int(self._slider.value)

    def _show(self, i: int) -> None:
        with self._lock:
            i = min(max(i, 0), self.frames - 1)
            poses = self.playback.poses[i]
            with self.server.atomic():
                for node, p in zip(self._nodes, poses):
                    node.position = p[:3, 3]
                    node.wxyz = _motion.quat_wxyz(p)
            self._time.value = f"{self.playback.t[i]:.3f}"

    def set_frame(self, i: int) -> None:
        """Show frame i (moves the slider, and so robot and object)."""
        self._slider.value = min(max(int(i), 0), self.frames - 1)
        self._show(int(self._slider.value))

    def set_visible(self, group: str, visible: bool) -> None:
        """Shows or hides one group of shapes: "robot", "object" or "environment"."""
        groups = {"robot", "object", "environment"}
        if group not in groups:
            raise _cage.InvalidValueError(f"group: `{group}`; expected one of {sorted(groups)}")
        for node, m in zip(self._nodes, self._meshes):
            if m.group == group:
                node.visible = visible

    def play(self) -> None:
        self._playing = True

    def pause(self) -> None:
        self._playing = False

    def _run(self) -> None:
        t = self.playback.t
        while not self._stop.is_set():
            if not self._playing or self.frames < 2:
                time.sleep(0.05)
                continue
            i = self.frame
            nxt = 0 if i + 1 >= self.frames else i + 1
            dt = max(float(t[nxt] - t[i]) if nxt else 0.5, 0.0) / float(self._speed.value)
            time.sleep(min(max(dt, 0.01), 1.0))
            if self._playing:
                self.set_frame(nxt)

    def wait(self) -> None:
        """Blocks until interrupted (Ctrl-C), then stops the server."""
        try:
            while not self._stop.is_set():
                time.sleep(0.2)
        except KeyboardInterrupt:
            pass
        finally:
            self.close()

    def close(self) -> None:
        """Stops playback and the server."""
        self._stop.set()
        self.server.stop()

    def __enter__(self) -> "Viewer":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"Viewer(scene={self.scene.name!r}, url={self.url!r}, frames={self.frames})"


def view(scene: "_cage.Scene", plan: Any = None, grasps: Optional["_cage.GraspSet"] = None, experiment: Any = None,
         port: int = 8080, host: str = "127.0.0.1", force: bool = False) -> Viewer:
    """Open a browser viewer of `scene` on http://host:port and return it (the server runs in
    background threads; ``Viewer.wait()`` blocks). `plan`: a Plan, the dict ``cage.task``
    returns, or a plan or trajectory file; `grasps`: a GraspSet; `experiment`: records (what
    ``cage.experiment`` returns, a DataFrame, a list of dicts or an experiment folder).
    `port=0` picks a free port; a port in use is an error, never silently another. A plan
    file made for another scene (or for this one before it changed) is refused unless
    `force`."""
    if not isinstance(scene, _cage.Scene):
        raise _cage.InvalidValueError(f"scene: expected a cage.Scene, got {type(scene).__name__}")
    return Viewer(scene, plan, grasps, experiment, host, port, force)
