"""Pocket escape: a small tree out of a pocket of the free space that the roadmap does not reach.

A query end can lie where neither the field nor the roadmap leaves: a reach pose deep in a shelf's
compartment whose straight segments to the roadmap's nearest nodes all collide, so that its attachments
reach no component but a few nodes of its own. A tree grown from that end (RRT: extend the nearest tree
node a bounded step toward a random configuration, keep the step where its segment passes the exact
check) finds a way out where one exists; it stops at the first node whose attachments reach a large
roadmap component, and the planner plans on from there.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from pc_drake.planning.roadmap_route import RoadmapRouter
    from pc_drake.scene.scene import Scene

__all__ = ["escape_path"]


def escape_path(scene: Scene, router: RoadmapRouter, x: np.ndarray, *, min_component: int, seconds: float,
                step: float, rng: np.random.Generator, test_every: int = 8) -> np.ndarray | None:
    """A path ``(K, dof)`` (normalized) from ``x`` to a configuration whose attachments reach a roadmap
    component of ``min_component`` nodes or more, every segment free by the exact check at the scene's
    path resolution; ``x`` alone when it reaches one already; None when no tree node does within
    ``seconds``. Each extension moves at most ``step`` (normalized units); the newest nodes are tested
    for attachments every ``test_every`` extensions, the farthest from ``x`` first."""
    x = np.asarray(x, dtype=float)
    if router.reaches(x, min_component):
        return x[None]
    nodes, parents = [x], [-1]
    untested: list[int] = []
    deadline = time.perf_counter() + seconds
    while time.perf_counter() < deadline:
        target = rng.random(scene.dof) - 0.5
        arr = np.asarray(nodes)
        near = int(np.argmin(np.linalg.norm(arr - target, axis=1)))
        delta = target - arr[near]
        length = float(np.linalg.norm(delta))
        new = target if length <= step else arr[near] + delta * (step / length)
        if not scene.check_path(scene.from_normalized(np.stack([arr[near], new]))).free:
            continue
        nodes.append(new)
        parents.append(near)
        untested.append(len(nodes) - 1)
        if len(untested) < test_every:
            continue
        untested.sort(key=lambda i: -float(np.linalg.norm(nodes[i] - x)))
        for i in untested:
            if router.reaches(nodes[i], min_component):
                chain = [i]
                while parents[chain[-1]] >= 0:
                    chain.append(parents[chain[-1]])
                return np.asarray([nodes[j] for j in reversed(chain)])
        untested = []
    return None
