"""The collision oracle that adaptive replanning asks (exact Drake by default; the SADF's is in
``pc_drake.sadf.uses``), and the batched exact check of the descent's paths."""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

import numpy as np

if TYPE_CHECKING:
    from pc_drake.scene.scene import Scene

__all__ = ["CollisionOracle", "ExactOracle", "first_collisions"]


class CollisionOracle(Protocol):
    """What adaptive replanning asks: are these configurations / paths free?"""

    def configs_free(self, x: np.ndarray) -> np.ndarray:
        """``(B, dof)`` normalized -> ``(B,)`` bool."""

    def paths_free(self, paths: list[np.ndarray]) -> np.ndarray:
        """Normalized waypoint arrays -> ``(len(paths),)`` bool."""


class ExactOracle:
    """The scene's exact Drake checker (paths densified at ``scene.path_resolution``)."""

    def __init__(self, scene: Scene, *, first_stride: int = 16):
        self.scene, self.first_stride = scene, first_stride

    def configs_free(self, x: np.ndarray) -> np.ndarray:
        return np.asarray(self.scene.is_free(self.scene.from_normalized(np.atleast_2d(x))), dtype=bool)

    def paths_free(self, paths: list[np.ndarray]) -> np.ndarray:
        # coarse to fine (first_stride 1: every sample in one pass); the verdict is the same
        return self.scene.paths_free([self.scene.from_normalized(p) for p in paths], first_stride=self.first_stride)


def first_collisions(scene: Scene, paths_q: list[np.ndarray]):
    """Exact check of many paths in one batched call: (free (P,), first colliding segment, last one)."""
    samples, owner, segs = [], [], []
    for i, path in enumerate(paths_q):
        pts, seg = scene.densify(path)
        samples.append(pts)
        segs.append(seg)
        owner.append(np.full(len(pts), i))
    free = scene.is_free(np.concatenate(samples))
    owner_arr, seg_arr = np.concatenate(owner), np.concatenate(segs)
    n = len(paths_q)
    ok = np.ones(n, dtype=bool)
    np.logical_and.at(ok, owner_arr, free)
    first = np.full(n, -1)
    last = np.full(n, -1)
    bad = np.nonzero(~free)[0]
    for j in bad[::-1]:
        first[owner_arr[j]] = seg_arr[j]
    for j in bad:
        last[owner_arr[j]] = seg_arr[j]
    return ok, first, last
