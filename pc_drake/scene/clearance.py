"""Batched exact clearance on both cores.

Drake's ``CalcRobotClearance`` holds the GIL, so threads do not help; large batches are
split over worker processes. The workers are plain ``python -m pc_drake.scene.clearance_worker``
subprocesses that load the same scene file once and then answer requests over their
stdin/stdout pipes: unlike multiprocessing's spawn they never re-import the caller's
``__main__`` (so scripts and notebooks need no ``if __name__ == "__main__"`` guard), and
unlike fork they do not inherit Drake's thread pools. Small batches run in-process.
"""

from __future__ import annotations

import atexit
import os
import pickle
import struct
import subprocess
import sys
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from pc_drake.scene.scene import Scene

__all__ = ["batched_clearance", "default_workers", "PARALLEL_THRESHOLD", "send", "receive"]

# Below this many configurations the workers' start-up (a few seconds, once) is not worth it.
PARALLEL_THRESHOLD = 2000

_WORKERS: dict[tuple[str, str], list[subprocess.Popen]] = {}


def default_workers() -> int:
    """Worker processes to use: ``$PC_DRAKE_WORKERS`` or the number of CPU cores."""
    env = os.environ.get("PC_DRAKE_WORKERS")
    if env:
        return max(1, int(env))
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1)


def send(stream, obj) -> None:
    """Write one pickled message, length-prefixed (the workers' protocol)."""
    data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    stream.write(struct.pack("<Q", len(data)))
    stream.write(data)
    stream.flush()


def receive(stream):
    """Read one message written by ``send``."""
    header = stream.read(8)
    if len(header) < 8:
        raise EOFError("clearance worker closed its pipe")
    (size,) = struct.unpack("<Q", header)
    return pickle.loads(stream.read(size))


def _workers(scene: Scene, count: int) -> list[subprocess.Popen]:
    key = (str(scene.config.path), scene.name)
    procs = [p for p in _WORKERS.get(key, []) if p.poll() is None]
    while len(procs) < count:
        env = dict(os.environ, PC_DRAKE_WORKERS="1", OMP_NUM_THREADS="1")
        procs.append(subprocess.Popen(
            [sys.executable, "-m", "pc_drake.scene.clearance_worker", str(scene.config.path), scene.name],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, env=env,
        ))
    _WORKERS[key] = procs
    return procs[:count]


@atexit.register
def shutdown_workers() -> None:
    """Stop every clearance worker (also run at interpreter exit)."""
    for procs in _WORKERS.values():
        for proc in procs:
            try:
                proc.stdin.close()
                proc.wait(timeout=5)
            except Exception:  # pragma: no cover - best effort at exit
                proc.kill()
    _WORKERS.clear()


def batched_clearance(scene: Scene, q: np.ndarray, *, influence: float, workers: int | None = None):
    """Environment and self clearance for ``(B, dof)`` configurations: two ``(B,)`` arrays."""
    workers = default_workers() if workers is None else max(1, int(workers))
    if workers == 1 or len(q) < PARALLEL_THRESHOLD:
        return scene._clearance_serial(q, influence)
    procs = _workers(scene, workers)
    chunks = np.array_split(q, workers)
    try:
        for proc, chunk in zip(procs, chunks):
            send(proc.stdin, (chunk, influence))
        replies = [receive(proc.stdout) for proc in procs]
    except (BrokenPipeError, EOFError) as exc:
        shutdown_workers()
        raise RuntimeError(f"a clearance worker process died ({exc}); see its stderr above") from None
    results = []
    for reply in replies:
        if isinstance(reply, str):
            raise RuntimeError(f"clearance worker failed: {reply}")
        results.append(reply)
    return np.concatenate([r[0] for r in results]), np.concatenate([r[1] for r in results])
