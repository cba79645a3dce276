"""A placement map on Ray: where can the robot stand? Trials are sharded as Ray tasks over
whatever cluster `ray.init()` reaches; the records are the same as a local run's and are
stored as they arrive, so an interrupted map resumes where it stopped.

    pip install 'dist/cage-*.whl[ray,view]'
    python examples/placement_map_ray.py manus-door --trials 2000 --out map-manus
    # on a cluster (docs/scale-out.md): RAY_ADDRESS=auto python examples/placement_map_ray.py ...
"""
import argparse

import ray

import cage

p = argparse.ArgumentParser()
p.add_argument("scene", nargs="?", default="manus-door")
p.add_argument("--trials", type=int, default=2000)
p.add_argument("--out", default="map")
p.add_argument("--time-limit", type=float, default=2.0, help="per planner per trial (s)")
p.add_argument("--cpus", type=int, help="local cluster size (default: all cores; ignored with RAY_ADDRESS)")
p.add_argument("--view", action="store_true", help="show the map in the browser viewer")
a = p.parse_args()

ray.init(num_cpus=a.cpus) if a.cpus else ray.init()
scene = cage.Scene.load(a.scene) if a.scene.endswith(".toml") else cage.scenes.load(a.scene)
records, summary = cage.experiment(
    scene, trials=a.trials, time_limit=a.time_limit, out=a.out, resume=True, executor="ray"
)
print(summary["markdown"])
print(f"records, summary and feasibility map in {a.out}/")
best = cage.place(scene, records=records, top=3)
if not best:
    print(f"no feasible placement among {a.trials} trials")
for b in best:
    print(f"stand at x={b['x']:.3f} y={b['y']:.3f} yaw={b['yaw']:.3f} (clearance {b['clearance']})")
if a.view:
    cage.view(scene, experiment=records).wait()
