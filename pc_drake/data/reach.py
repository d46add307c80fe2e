"""Reach starts: free configurations whose end effector lies close to an obstacle's surface.

A user's queries go where the work is: from a home pose to the tool inside a shelf's compartment,
a cage, above a table. Such poses are a small part of the box (the arm threaded between boards),
so uniform and near-obstacle (band) starts rarely land there, and the field is least right on the
paths that reach into them. A reach start is a uniform configuration kept where its end effector
is within ``(0, max_distance]`` of the environment in the workspace (SceneGraph's point distance)
and the configuration is free: by rejection, cheap before the collision check (batched kinematics,
one point query per candidate).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from pc_drake.errors import SceneError
from pc_drake.scene.geometry import default_query_object, environment_geometry_ids

if TYPE_CHECKING:
    from pc_drake.scene.scene import Scene

__all__ = ["tool_clearance", "reach_candidates"]


def tool_clearance(scene: Scene, points: np.ndarray, max_distance: float) -> np.ndarray:
    """Signed workspace distance ``(B,)`` from each point ``(B, 3)`` to the nearest environment
    geometry, ``inf`` where none lies within ``max_distance``."""
    query = default_query_object(scene)
    environment = set(environment_geometry_ids(scene))
    out = np.full(len(points), np.inf)
    for i, p in enumerate(np.asarray(points, dtype=float)):
        for hit in query.ComputeSignedDistanceToPoint(p, max_distance):
            if hit.id_G in environment and hit.distance < out[i]:
                out[i] = hit.distance
    return out


def reach_candidates(scene: Scene, x: np.ndarray, max_distance: float) -> np.ndarray:
    """Which normalized configurations ``x`` ``(B, dof)`` are reach starts: the end effector within
    ``(0, max_distance]`` of the environment and the configuration free."""
    if not scene.end_effector:
        raise SceneError(f"scene {scene.name!r}: reach starts (data.reach_fraction > 0) need robot.end_effector")
    q = scene.from_normalized(x)
    d = tool_clearance(scene, scene.end_effector_positions(q), max_distance)
    keep = (d > 0.0) & (d <= max_distance)
    idx = np.nonzero(keep)[0]
    if len(idx):
        keep[idx] = np.asarray(scene.is_free(q[idx]), dtype=bool)
    return keep
