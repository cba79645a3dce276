"""``python -m cage``: the Python-side commands the ``cage`` binary hands over to.

    python -m cage view SCENE [--plan FILE] [--grasps FILE] [--experiment DIR] [--port N] [--host H]
    python -m cage record SCENE PLAN -o plan.rrd [--grasps FILE] [--force]
    python -m cage version

SCENE is a scene file or a bundled scene's name (``wam-easy``). Exit codes: 0 done, 2 bad
input (the message names what), 130 interrupted.
"""
from __future__ import annotations

import argparse
import os
import sys
from typing import Optional, Sequence

from . import _cage, scenes


def _scene(arg: str, package_paths: Sequence[str]) -> "_cage.Scene":
    if os.path.exists(arg) or arg.endswith(".toml"):
        return _cage.Scene.load(arg, package_paths=list(package_paths) or None)
    return scenes.load(arg)


def main(argv: Optional[Sequence[str]] = None) -> int:
    p = argparse.ArgumentParser(prog="python -m cage", description="cage's viewer and recordings")
    p.add_argument("--package-path", action="append", default=[], dest="package_paths",
                   help="folder searched for package:// URIs (repeatable)")
    sub = p.add_subparsers(dest="command", required=True)
    v = sub.add_parser("view", help="open the browser viewer (viser)")
    v.add_argument("scene")
    v.add_argument("--plan", help="a plan or trajectory file to play")
    v.add_argument("--grasps", help="a grasp file to draw (default: none)")
    v.add_argument("--experiment", help="an experiment folder whose placements to draw")
    v.add_argument("--port", type=int, default=8080)
    v.add_argument("--host", default="127.0.0.1")
    v.add_argument("--force", action="store_true", help="play a plan file made for another scene")
    r = sub.add_parser("record", help="write a rerun recording")
    r.add_argument("scene")
    r.add_argument("plan")
    r.add_argument("-o", "--output", default="plan.rrd")
    r.add_argument("--grasps")
    r.add_argument("--force", action="store_true",
                   help="replace an existing output file; record a plan file made for another scene")
    sub.add_parser("version", help="print cage's version")
    a = p.parse_args(argv)
    try:
        if a.command == "version":
            print(_cage.__version__)
            return 0
        scene = _scene(a.scene, a.package_paths)
        grasps = _cage.GraspSet.load(scene, a.grasps) if a.grasps else None
        if a.command == "view":
            from .view import view

            viewer = view(scene, plan=a.plan, grasps=grasps, experiment=a.experiment, port=a.port, host=a.host,
                          force=a.force)
            print(f"cage view: {scene.name} at {viewer.url} ({viewer.frames} frames); Ctrl-C stops", flush=True)
            viewer.wait()
            return 0
        from .record import record

        out = record(scene, a.plan, a.output, grasps=grasps, overwrite=a.force, force=a.force)
        print(f"cage record: {out['frames']} frames of {out['shapes']} shapes ({out['duration']:.2f} s) -> {out['path']}")
        return 0
    except _cage.CageError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
