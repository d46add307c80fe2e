"""The fast marching method (scikit-fmm) on a grid of the configuration space.

The planning box is cut into ``cells`` per joint; each cell centre is checked once with the
exact Drake checker (cached on disk per scene hash and grid). Cells next to a colliding cell
(face neighbours) are removed too, so that grid paths keep a margin of one cell. Per query,
the travel time from the goal's cell is computed over the free cells (unit speed: shortest
paths; masked obstacles), and the path is read by steepest descent over the 3^d - 1
neighbours from the start's cell; the exact start and goal are joined to the ends.

Only where the grid fits: 4-DoF at 36 cells per joint is 1.7 M cells. A 6-DoF grid at the
same resolution is 36^6 = 2.2e9 cells (8.7 GB per float32 array; skfmm needs several), and at
a size that fits in memory (11 cells per joint, 1.8 M cells) a cell is 0.57 rad wide, far
coarser than the gaps between obstacles: ``fmm`` is unavailable for more than 4 joints.
"""

from __future__ import annotations

import itertools
import time
from typing import TYPE_CHECKING

import numpy as np

from pc_drake.benchmark.method import MethodOutput, MethodUnavailable
from pc_drake.paths import cache_dir
from pc_drake.files import atomic_path, read_cache

if TYPE_CHECKING:
    from pc_drake.scene.scene import Scene

__all__ = ["FMMMethod", "MAX_DOF", "default_fmm_cells"]

MAX_DOF = 4
GRID_CELLS = 1.7e6
"""Default grid size: 36 cells per joint for 4 joints (36^4 = 1.68 M), 119 for 3."""


def default_fmm_cells(dof: int) -> int:
    """Cells per joint of a grid of about ``GRID_CELLS`` cells."""
    return int(GRID_CELLS ** (1.0 / max(1, dof)))


class FMMMethod:
    def __init__(self, scene: Scene, *, cells: int = 36, margin: int = 1):
        try:
            import skfmm  # noqa: F401
        except ImportError:  # pragma: no cover
            raise MethodUnavailable("scikit-fmm is not installed; pip install -e '.[baselines]'") from None
        if scene.dof > MAX_DOF:
            raise MethodUnavailable(
                f"fmm needs a grid of the configuration space: {scene.dof} joints at 36 cells each is "
                f"{36.0 ** scene.dof:.1e} cells, which does not fit in memory, and a grid that fits "
                f"({default_fmm_cells(scene.dof)} cells per joint) is coarser than the gaps between obstacles "
                "(see pc_drake/benchmark/fmm.py)")
        self.scene, self.cells = scene, int(cells)
        self.dx = scene.q_span / self.cells
        t0 = time.perf_counter()
        self.free = self._free_grid()
        self.passable = self._erode(self.free, margin)
        self.offsets = np.array([o for o in itertools.product((-1, 0, 1), repeat=scene.dof) if any(o)])
        self.info = {"cells_per_joint": self.cells, "cells": int(self.free.size),
                     "free_fraction": float(self.free.mean()), "passable_fraction": float(self.passable.mean()),
                     "grid_s": time.perf_counter() - t0}

    def _centres(self, index) -> np.ndarray:
        return self.scene.q_min + (np.asarray(index, dtype=float) + 0.5) * self.dx

    def _free_grid(self) -> np.ndarray:
        path = cache_dir() / "fmm" / f"{self.scene.name}-{self.scene.hash}-{self.cells}.npy"
        shape = (self.cells,) * self.scene.dof

        def reader(p):
            grid = np.load(p, allow_pickle=False)
            if grid.shape != shape or grid.dtype != bool:
                raise ValueError(f"grid of shape {grid.shape}, not {shape}")
            return grid

        cached = read_cache(path, reader, "FMM grid cache")
        if cached is not None:
            return cached
        free = np.zeros(int(np.prod(shape)), dtype=bool)
        chunk = 200_000
        from tqdm import tqdm

        for start in tqdm(range(0, free.size, chunk), desc=f"fmm grid {self.scene.name}", unit="chunk"):
            idx = np.stack(np.unravel_index(np.arange(start, min(free.size, start + chunk)), shape), axis=1)
            free[start:start + len(idx)] = self.scene.is_free(self._centres(idx))
        free = free.reshape(shape)
        with atomic_path(path) as tmp:
            np.save(tmp, free)
        return free

    @staticmethod
    def _erode(free: np.ndarray, margin: int) -> np.ndarray:
        out = free.copy()
        for _ in range(margin):
            shrunk = out.copy()
            for axis in range(free.ndim):
                for shift in (1, -1):
                    rolled = np.roll(out, shift, axis=axis)
                    edge = [slice(None)] * free.ndim
                    edge[axis] = 0 if shift == 1 else -1
                    rolled[tuple(edge)] = True  # the box boundary is not an obstacle
                    shrunk &= rolled
            out = shrunk
        return out

    def _cell(self, q) -> tuple:
        idx = np.floor((np.asarray(q) - self.scene.q_min) / self.dx).astype(int)
        return tuple(np.clip(idx, 0, self.cells - 1))

    def _nearest_passable(self, cell: tuple, radius: int = 2) -> tuple | None:
        if self.passable[cell]:
            return cell
        best, best_d = None, np.inf
        for o in itertools.product(range(-radius, radius + 1), repeat=self.scene.dof):
            c = tuple(np.clip(np.add(cell, o), 0, self.cells - 1))
            d = float(np.linalg.norm(np.multiply(o, self.dx)))
            if self.passable[c] and d < best_d:
                best, best_d = c, d
        return best

    def plan(self, q_start, q_goal) -> MethodOutput:
        import skfmm

        t0 = time.perf_counter()
        dof = self.scene.dof
        empty = np.zeros((0, dof))
        cs, cg = self._nearest_passable(self._cell(q_start)), self._nearest_passable(self._cell(q_goal))
        if cs is None or cg is None:
            return MethodOutput(path=empty, claimed=False, time_s=time.perf_counter() - t0,
                                info={"reason": "start or goal cell blocked"})
        phi = np.ones(self.passable.shape)
        phi[cg] = -1.0
        phi = np.ma.MaskedArray(phi, mask=~self.passable)
        try:
            T = skfmm.travel_time(phi, np.ones(self.passable.shape), dx=self.dx)
        except ValueError as exc:  # e.g. the goal cell is isolated
            return MethodOutput(path=empty, claimed=False, time_s=time.perf_counter() - t0, info={"reason": f"skfmm: {exc}"})
        T = np.ma.filled(T, np.inf)
        T[cg] = 0.0
        if not np.isfinite(T[cs]):
            return MethodOutput(path=empty, claimed=False, time_s=time.perf_counter() - t0,
                                info={"reason": "start and goal not connected"})
        cells, cur = [cs], np.array(cs)
        for _ in range(self.cells * dof * 4):
            if tuple(cur) == cg:
                break
            nbrs = cur + self.offsets
            ok = np.all((nbrs >= 0) & (nbrs < self.cells), axis=1)
            nbrs = nbrs[ok]
            vals = T[tuple(nbrs.T)]
            k = int(np.argmin(vals))
            if vals[k] >= T[tuple(cur)]:
                break  # no descent (discretization plateau)
            cur = nbrs[k]
            cells.append(tuple(cur))
        if tuple(cur) != cg:
            return MethodOutput(path=empty, claimed=False, time_s=time.perf_counter() - t0,
                                info={"reason": "descent stalled on the grid"})
        path = np.concatenate([np.asarray(q_start)[None], self._centres(np.array(cells)), np.asarray(q_goal)[None]])
        return MethodOutput(path=path, claimed=True, time_s=time.perf_counter() - t0, info={"grid_steps": len(cells)})
