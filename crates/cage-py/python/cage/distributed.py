"""Experiments on a Ray cluster: ``cage.experiment(scene, ..., executor="ray")``.

The driver (the process calling ``cage.experiment``) opens the records folder, works out
which trials remain, and hands them to a :class:`RayExecutor`, which runs them in shards as
Ray tasks on whatever cluster ``ray.init()`` reaches (a local one by default, the cluster
of ``RAY_ADDRESS`` or ``address=``). Each trial has its own seed, so the records equal the
local run's; each shard's records stream back to the driver, which checks and stores them
as they arrive: a run that fails part-way keeps what finished, and ``resume=True``
continues it. A task that fails (an exception, a worker process that dies) is retried
``max_retries`` times before the run stops.

Workers load the scene themselves: a bundled scene by name (from their own installed
cage), any other by its absolute path, which must therefore exist on every node (a shared
file system, or the same checkout). The grasp set travels with the tasks.

Entry points: :class:`RayExecutor` (the executor), :func:`run_shard` (what a task runs).
"""
from __future__ import annotations

import math
import os
import pathlib
import sys
import time
from typing import Any, Iterator, Optional, Sequence

from . import _cage, scenes
from ._extras import need

# Per worker process: the scenes and grasp sets its tasks have loaded.
_LOADED: dict[tuple[str, int], tuple[Any, Any]] = {}


def _short(e: BaseException, limit: int = 400) -> str:
    """An exception's message, cut to `limit` characters (Ray's can list every object id)."""
    text = str(e)
    return text if len(text) <= limit else text[:limit] + " ..."


def _scene_ref(path: str) -> dict[str, str]:
    """How a worker finds the scene: a bundled scene by name, any other by path."""
    p = pathlib.Path(path).resolve()
    try:
        bundled = (scenes.root() / "scenes").resolve()
        if p.parent == bundled:
            return {"bundled": p.stem}
    except _cage.CageError:
        pass
    return {"path": str(p)}


def run_shard(scene: dict[str, str], grasps_json: str, options: str, trials: Sequence[int], version: str,
              fault: Optional[dict[str, Any]] = None) -> list[dict[str, Any]]:
    """The records of `trials` (what one Ray task runs, on one thread). `fault` injects a
    failure once, for testing recovery: ``{"trial": t, "marker": path, "kind": "raise" |
    "exit"}`` fails the first task holding trial t (raising, or killing the worker process)
    and leaves the marker file so that its retry succeeds."""
    if _cage.__version__ != version:
        raise _cage.CageError(
            f"this worker has cage {_cage.__version__}, the driver cage {version}: install the same wheel on every node"
        )
    key = (scene.get("bundled") or scene["path"], hash(grasps_json))
    if key not in _LOADED:
        s = scenes.load(scene["bundled"]) if "bundled" in scene else _cage.Scene.load(scene["path"])
        _LOADED.clear()
        _LOADED[key] = (s, _cage.GraspSet.from_json(s, grasps_json))
    s, g = _LOADED[key]
    if fault is not None and fault["trial"] in trials and not os.path.exists(fault["marker"]):
        pathlib.Path(fault["marker"]).write_text("failed once\n")
        if fault.get("kind") == "exit":
            os._exit(1)
        raise RuntimeError(f"injected failure in the task holding trial {fault['trial']}")
    return list(_cage.run_shard(s, g, options, list(trials), threads=1))


class RayExecutor:
    """Runs an experiment's trials as Ray tasks. `address`: the cluster for ``ray.init``
    when Ray is not initialised yet (default: ``RAY_ADDRESS``, else a new local cluster);
    `shard_size`: trials per task (default: about 4 tasks per CPU, at most 25 trials);
    `num_cpus`: CPUs each task reserves; `max_retries`: retries of a failed task;
    `progress`: a progress line on stderr (default: when stderr is a terminal)."""

    def __init__(self, address: Optional[str] = None, shard_size: Optional[int] = None, num_cpus: float = 1,
                 max_retries: int = 3, progress: Optional[bool] = None,
                 fault: Optional[dict[str, Any]] = None) -> None:
        if shard_size is not None and shard_size < 1:
            raise _cage.InvalidValueError(f"shard_size: {shard_size}; expected at least 1")
        if max_retries < 0:
            raise _cage.InvalidValueError(f"max_retries: {max_retries}; expected 0 or more")
        self.ray = need("ray", "ray", 'executor="ray"')
        self.address = address
        self.shard_size = shard_size
        self.num_cpus = num_cpus
        self.max_retries = max_retries
        self.progress = sys.stderr.isatty() if progress is None else progress
        self.fault = fault

    def _shards(self, trials: Sequence[int]) -> list[list[int]]:
        size = self.shard_size
        if size is None:
            cpus = max(1, int(self.ray.cluster_resources().get("CPU", 1)))
            size = max(1, min(25, math.ceil(len(trials) / (4 * cpus))))
        return [list(trials[i:i + size]) for i in range(0, len(trials), size)]

    def __call__(self, spec: dict[str, Any], trials: Sequence[int]) -> Iterator[list[dict[str, Any]]]:
        ray = self.ray
        if not ray.is_initialized():
            try:
                ray.init(address=self.address, log_to_driver=False, include_dashboard=False)
            except Exception as e:  # Ray raises ConnectionError, RuntimeError, ValueError ...
                raise _cage.CageError(f"cannot start or reach the Ray cluster ({self.address or 'local'}): {e}") from None
        task = ray.remote(run_shard).options(num_cpus=self.num_cpus, max_retries=self.max_retries,
                                             retry_exceptions=True)
        scene = _scene_ref(spec["scene"])
        grasps = ray.put(spec["grasps"])
        pending = {task.remote(scene, grasps, spec["options"], shard, spec["version"], self.fault): shard
                   for shard in self._shards(trials)}
        done, total, start = 0, len(trials), time.monotonic()
        try:
            while pending:
                try:
                    ready, _ = ray.wait(list(pending), num_returns=1)
                except Exception as e:
                    raise _cage.CageError(
                        f"the Ray cluster failed mid-run: {_short(e)}; records received so far are kept"
                    ) from None
                for ref in ready:
                    shard = pending.pop(ref)
                    try:
                        recs = ray.get(ref)
                    except ray.exceptions.RayError as e:
                        raise _cage.CageError(
                            f"the Ray task for trials {shard[0]}..{shard[-1]} failed after {self.max_retries} retries: {_short(e)}; "
                            "records received so far are kept"
                        ) from None
                    done += len(shard)
                    if self.progress:
                        print(f"\rtrials {done}/{total} ({time.monotonic() - start:.0f} s)", end="", file=sys.stderr,
                              flush=True)
                    yield recs
        finally:
            for ref in pending:
                try:
                    ray.cancel(ref)
                except Exception:  # the cluster is gone: nothing left to cancel
                    pass
            if self.progress:
                print(file=sys.stderr)
