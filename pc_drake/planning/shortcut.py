"""Random partial shortcuts of a free path, each one verified by the exact check.

Replace the stretch from a point ``a`` on segment ``i`` to a point ``b`` on a later segment ``j``
by the straight segment ``a-b`` when the new window ``path[i] -> a -> b -> path[j + 1]`` passes the
exact check as a whole (its pieces are sampled anew, not at the old segments' samples), as OMPL's
path simplifier does. The result is never longer than the input and is free at ``path_resolution``.
Used by the roadmap route (``roadmap_route.py``) and by the execution's timing (``execution/timing.py``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from pc_drake.scene.scene import Scene

__all__ = ["partial_shortcuts", "drop_duplicates"]


def partial_shortcuts(scene: Scene, path: np.ndarray, attempts: int, rng: np.random.Generator) -> np.ndarray:
    """``attempts`` random partial shortcuts of a free ``(N, dof)`` path in joint units."""
    path = drop_duplicates(np.asarray(path, dtype=float))
    for _ in range(int(attempts)):
        if len(path) < 3:
            break
        i, j = np.sort(rng.choice(len(path) - 1, size=2, replace=False))
        ta, tb = rng.random(2)
        a = path[i] + ta * (path[i + 1] - path[i])
        b = path[j] + tb * (path[j + 1] - path[j])
        # the window's verdict, its new piece a-b first (where a shortcut collides, with the collision
        # proof at its middle first), then the pieces a and b cut from the old segments, sampled anew
        if scene.paths_free([np.stack([a, b])], middle_first=True)[0] and scene.paths_free(
                [np.stack([path[i], a]), np.stack([b, path[j + 1]])]).all():
            path = drop_duplicates(np.concatenate([path[:i + 1], a[None], b[None], path[j + 1:]]))
    return path


def drop_duplicates(path: np.ndarray, eps: float = 1e-9) -> np.ndarray:
    """The path without repeated consecutive waypoints (a path of one repeated point keeps both ends)."""
    keep = np.r_[True, np.linalg.norm(np.diff(path, axis=0), axis=1) > eps]
    out = path[keep]
    if len(out) == 1 and len(path) > 1:
        out = path[[0, -1]]
    return out
