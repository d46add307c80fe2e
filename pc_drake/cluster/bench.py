"""``pc-drake bench --ray``: the benchmark's queries sharded across a Ray cluster.

Each worker is a Ray actor that loads the scene once and builds each method once (``LocalPlanners``
in the worker); the driver sends it chunks of pairs and receives the same records the serial
harness makes, in pair order, so that the run folder, its resumption and the tables are the
serial ones. A worker that dies is restarted and its chunk planned again.
"""

from __future__ import annotations

from contextlib import contextmanager
from typing import TYPE_CHECKING

import numpy as np

from pc_drake.benchmark.harness import LocalPlanners
from pc_drake.benchmark.method import MethodUnavailable
from pc_drake.errors import PcDrakeError

if TYPE_CHECKING:
    from pc_drake.scene.scene import Scene

__all__ = ["ray_planners", "RayPlanners", "CHUNK"]

CHUNK = 5
"""Pairs per request to a worker: small enough to balance the load, large enough that a request's
round trip is noise beside the planning."""


class _Worker:
    """One worker's planners (a Ray actor; the class is made remote in ``RayPlanners``)."""

    def __init__(self, source: str, threads: int, options: dict):
        import logging

        import torch

        import pydrake.common  # noqa: F401  (installs the "drake" logger first)
        from pc_drake.scene import Scene

        logging.getLogger("drake").setLevel(logging.WARNING)
        torch.set_num_threads(threads)
        self.scene = Scene.load(source)
        self.planners = LocalPlanners(self.scene, **options)

    def scene_hash(self) -> str:
        return self.scene.hash

    def open(self, name: str) -> tuple[str, object]:
        try:
            return "ok", self.planners.open(name)
        except MethodUnavailable as exc:
            return "unavailable", str(exc)

    def plan(self, name: str, indices: list, q_start: np.ndarray, q_goal: np.ndarray) -> list:
        return list(self.planners.plan(name, indices, q_start, q_goal))

    def close(self, name: str) -> None:
        self.planners.close(name)


@contextmanager
def _one_line_errors():
    """A ``PcDrakeError`` raised in a worker surfaces as its one line, not as Ray's traceback."""
    from ray.exceptions import RayTaskError

    try:
        yield
    except RayTaskError as exc:
        cause = exc.as_instanceof_cause()
        if isinstance(cause, PcDrakeError):
            raise PcDrakeError(str(cause).splitlines()[0]) from None
        raise


class RayPlanners:
    """``LocalPlanners``' interface over ``workers`` Ray actors of ``threads`` CPUs each."""

    def __init__(self, ray, scene, *, workers: int, threads: int, time_limit: float, seed: int, fmm_cells: int,
                 keep_paths: bool = False):
        from ray.util import ActorPool

        self.ray = ray
        options = {"time_limit": time_limit, "seed": seed, "fmm_cells": fmm_cells, "keep_paths": keep_paths}
        actor = ray.remote(num_cpus=threads, max_restarts=3, max_task_retries=3)(_Worker)
        self.actors = [actor.remote(scene.source, threads, options) for _ in range(max(1, workers))]
        self.pool = ActorPool(self.actors)
        hashes = set(self._get([a.scene_hash.remote() for a in self.actors]))
        if hashes != {scene.hash}:
            raise PcDrakeError(f"the workers load another version of scene {scene.name} (hash {', '.join(sorted(hashes))}, "
                               f"here {scene.hash}): every node needs the same scene files")

    def _get(self, refs):
        with _one_line_errors():
            return self.ray.get(refs)

    def open(self, name: str) -> dict:
        answers = self._get([a.open.remote(name) for a in self.actors])
        problems = [detail for status, detail in answers if status != "ok"]
        if problems:
            raise MethodUnavailable(problems[0])
        infos = [detail for _, detail in answers]
        models = {info.get("model_sha256") for info in infos}
        if len(models) > 1:
            raise PcDrakeError(f"the workers plan {name} with different model files ({', '.join(map(str, models))}): "
                               "every node needs the same models/ folder")
        return infos[0]

    def plan(self, name: str, indices, q_start: np.ndarray, q_goal: np.ndarray):
        indices = list(indices)
        chunks = [(indices[k:k + CHUNK], q_start[k:k + CHUNK], q_goal[k:k + CHUNK])
                  for k in range(0, len(indices), CHUNK)]
        with _one_line_errors():
            for records in self.pool.map(lambda actor, c: actor.plan.remote(name, *c), chunks):
                yield from records

    def close(self, name: str) -> None:
        self._get([a.close.remote(name) for a in self.actors])


def ray_planners(ray, *, workers: int | None = None, threads: int = 1):
    """A ``planners`` factory for ``run_benchmark``: ``workers`` actors (default: the cluster's
    CPUs divided by ``threads``)."""
    from pc_drake.cluster.runtime import cluster_cpus

    count = workers or max(1, cluster_cpus(ray) // threads)

    def make(scene: Scene, **options):
        return RayPlanners(ray, scene, workers=count, threads=threads, **options)

    return make
