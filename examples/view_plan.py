"""Plan a bundled scene and watch it in the browser.

    pip install 'dist/cage-*.whl[view]'      # the wheel with viser and rerun
    python examples/view_plan.py wam-easy    # then open the printed address

Ctrl-C stops the server. `--seconds N` stops it after N seconds; `--record plan.rrd` also
writes a rerun recording (open it with `rerun plan.rrd`).
"""
import argparse

import cage

p = argparse.ArgumentParser()
p.add_argument("scene", nargs="?", default="wam-easy", help=f"one of {cage.scenes.names()} or a scene file")
p.add_argument("--planner", default="discrete", choices=["discrete", "randomized", "fixed"])
p.add_argument("--port", type=int, default=8080)
p.add_argument("--seconds", type=float, help="stop after this long (default: at Ctrl-C)")
p.add_argument("--record", help="also write a rerun recording here")
a = p.parse_args()

scene = cage.Scene.load(a.scene) if a.scene.endswith(".toml") else cage.scenes.load(a.scene)
result = cage.plan(scene, planner=a.planner)  # the grasp set cached beside the scene (or generated)
print(f"{scene.name}: {result.status} {result.reason} ({len(result)} steps, {result.grasp_switches} grasp switches)")
if a.record:
    cage.record(scene, result, a.record, overwrite=True)
    print(f"recording: {a.record}")
viewer = cage.view(scene, plan=result if result.solved else None, port=a.port)
print(f"viewer: {viewer.url}  (press play, or drag the frame slider)")
if a.seconds is None:
    viewer.wait()
else:
    import time

    time.sleep(a.seconds)
    viewer.close()
