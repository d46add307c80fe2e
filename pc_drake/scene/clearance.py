"""Batched exact clearance on both cores.

Drake's ``CalcRobotClearance`` holds the GIL, so threads do not help; large batches are
split over worker processes, each of which loads the same scene file once (spawned, not
forked: Drake's OpenMP pool does not survive a fork). Small batches run in-process.
"""

from __future__ import annotations

import atexit
import os
from concurrent.futures import ProcessPoolExecutor
import multiprocessing as mp

import numpy as np

__all__ = ["batched_clearance", "default_workers"]

# Below this many configurations the pool's start-up (a few seconds) is not worth it.
PARALLEL_THRESHOLD = 2000

_POOLS: dict[tuple[str, int], ProcessPoolExecutor] = {}
_WORKER_SCENE = None


def default_workers() -> int:
    """Worker processes to use: ``$PC_DRAKE_WORKERS`` or the number of CPU cores."""
    env = os.environ.get("PC_DRAKE_WORKERS")
    if env:
        return max(1, int(env))
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1)


def _init_worker(path: str, name: str) -> None:
    global _WORKER_SCENE
    from pc_drake.scene.config import load_scene_config
    from pc_drake.scene.scene import Scene

    _WORKER_SCENE = Scene(load_scene_config(path, name))


def _work(args):
    q, influence = args
    return _WORKER_SCENE._clearance_serial(q, influence)


def _pool(scene, workers: int) -> ProcessPoolExecutor:
    key = (str(scene.config.path), workers)
    if key not in _POOLS:
        ctx = mp.get_context("spawn")
        _POOLS[key] = ProcessPoolExecutor(
            max_workers=workers, mp_context=ctx, initializer=_init_worker,
            initargs=(str(scene.config.path), scene.name),
        )
    return _POOLS[key]


@atexit.register
def _shutdown() -> None:  # pragma: no cover - process exit
    for pool in _POOLS.values():
        pool.shutdown(wait=False, cancel_futures=True)
    _POOLS.clear()


def batched_clearance(scene, q: np.ndarray, *, influence: float, workers: int | None = None):
    """Environment and self clearance for ``(B, dof)`` configurations: two ``(B,)`` arrays."""
    workers = default_workers() if workers is None else max(1, int(workers))
    if workers == 1 or len(q) < PARALLEL_THRESHOLD:
        return scene._clearance_serial(q, influence)
    chunks = np.array_split(q, workers * 4)
    results = list(_pool(scene, workers).map(_work, [(c, influence) for c in chunks]))
    return np.concatenate([r[0] for r in results]), np.concatenate([r[1] for r in results])
