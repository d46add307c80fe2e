"""Exact path checks as requests, so that several queries' checks share one call.

A routine written as a generator yields a ``Check`` (paths to verdict) where it would call
``Scene.paths_free`` and gets back the verdicts. ``run`` drives one such routine, each check at once
(what a plain call does). ``run_lockstep`` drives many side by side: each round, every routine's
pending check goes into one ``paths_free`` call per kind of check, which saves the fixed cost of the
separate calls. A routine's verdicts are those of its paths alone (each path is checked on its own
inside a call), so every routine returns what ``run`` would return.

The planner replans ``PlannerConfig.replan_batch`` failed queries side by side. On ``plan_many`` of 1,000
held-out pairs on 2 workers, 8 against 1 (``python benchmarks/probes/plan_many_setting.py replan_batch
--values 1 8 32``, ``benchmarks/results/replan_batch.md``): arm4 1.15 -> 1.08 ms a query, arm6 2.06 -> 1.98,
ur5_single 1.17 -> 1.06, ur5_dual level (2.50 / 2.52), all 4,000 paths identical. The gain is small because
a routed query's time is mostly the certificates' kernel, not the calls around it (on ur5_dual 0.80 s of
its replanning's 1.57 s under cProfile on one thread); 32 side by side are no better.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Generator, Sequence

import numpy as np

if TYPE_CHECKING:
    from pc_drake.scene.scene import Scene

__all__ = ["Check", "Steps", "run", "run_lockstep"]


@dataclass(frozen=True)
class Check:
    """A routine's request: the exact verdicts of ``paths`` (joint units; ``Scene.paths_free``, with a
    collision proof at each path's middle first where ``middle_first``)."""

    paths: Sequence[np.ndarray]
    middle_first: bool = False


Steps = Generator[Check, np.ndarray, Any]
"""A routine that yields ``Check`` requests, is sent their verdicts and returns its result."""


def _verdicts(scene: Scene, paths: Sequence[np.ndarray], middle_first: bool) -> np.ndarray:
    if not len(paths):
        return np.zeros(0, dtype=bool)
    if middle_first:
        return np.asarray(scene.paths_free(list(paths), middle_first=True), dtype=bool)
    return np.asarray(scene.paths_free(list(paths)), dtype=bool)


def run(scene: Scene, steps: Steps) -> Any:
    """The result of one routine, each of its checks a call of its own."""
    try:
        request = next(steps)
        while True:
            request = steps.send(_verdicts(scene, request.paths, request.middle_first))
    except StopIteration as stop:
        return stop.value


def _samples(scene: Scene, paths: Sequence[np.ndarray]) -> float:
    """About how many samples ``paths_free`` checks of ``paths`` at most (the weight of a share)."""
    res = getattr(scene, "path_resolution", None)
    total = 0.0
    for p in paths:
        p = np.asarray(p, dtype=float)
        total += 1.0
        if res and len(p) > 1:
            total += float(np.ceil(np.linalg.norm(np.diff(p, axis=0), axis=1) / res).sum())
    return total


def run_lockstep(scene: Scene, routines: Sequence[Steps]) -> tuple[list, np.ndarray]:
    """The results of ``routines`` run side by side, and each one's seconds: its own steps, plus a share
    of each shared call by its paths' samples there. Each round, the checks waiting of one kind
    (``middle_first`` or not) go into one call. An exception in a routine closes the others and is
    raised."""
    n = len(routines)
    results: list = [None] * n
    seconds = np.zeros(n)
    waiting: dict[int, Check] = {}
    reply: dict[int, np.ndarray | None] = {k: None for k in range(n)}
    live = list(range(n))
    try:
        while live:
            for k in live:  # each routine on to its next check (or its end)
                t0 = time.perf_counter()
                try:
                    waiting[k] = next(routines[k]) if reply[k] is None else routines[k].send(reply[k])
                except StopIteration as stop:
                    results[k] = stop.value
                    waiting.pop(k, None)
                seconds[k] += time.perf_counter() - t0
            live = sorted(waiting)
            for middle_first in (True, False):
                ask = [k for k in live if waiting[k].middle_first == middle_first]
                if not ask:
                    continue
                paths = [p for k in ask for p in waiting[k].paths]
                t0 = time.perf_counter()
                verdicts = _verdicts(scene, paths, middle_first)
                spent = time.perf_counter() - t0
                weights = np.array([_samples(scene, waiting[k].paths) for k in ask])
                at = 0
                for k, w in zip(ask, weights):
                    m = len(waiting[k].paths)
                    reply[k], at = verdicts[at:at + m], at + m
                    seconds[k] += spent * w / max(weights.sum(), 1.0)
    except BaseException:
        for routine in routines:
            routine.close()
        raise
    return results, seconds
