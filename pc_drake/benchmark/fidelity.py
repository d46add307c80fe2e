"""Field fidelity: how close the learned T(s, .) is to a reference travel time, without planning.

Two references, both in the time field's units (normalized length / speed):

- ``fmm``  (up to four joints): the fast marching method (scikit-fmm) from the start's cell over a
  grid of the normalized box, with the scene's speed model S* on the free cells and the colliding
  cells masked; grid and speeds are cached per scene hash and grid size.
- ``roadmap`` (any number of joints): shortest-path travel times over the scene's roadmap from a
  roadmap node (``pc_drake.data.roadmap``): an upper bound of the true time, up to quadrature.

For each of several starts the learned T(s, c) is compared with the reference T*(s, c) over the
reachable cells (or nodes) c: the median relative error |T - T*| / T* and Spearman's rank
correlation (1: the field orders every destination as the reference does, which is what a
descent needs; the error also counts a field that is right up to scale as wrong). Figures are
medians over the starts.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import torch
from scipy.stats import spearmanr

from pc_drake.data.grid_times import MAX_GRID_DOF, grid_speeds, travel_times_from
from pc_drake.data.roadmap import Roadmap

if TYPE_CHECKING:
    from pc_drake.scene.scene import Scene

__all__ = ["FidelityResult", "fmm_fidelity", "roadmap_fidelity", "learned_times", "MAX_FMM_DOF"]

MAX_FMM_DOF = MAX_GRID_DOF
FMM_GRID_CELLS = 250_000
"""Default grid size: 63 cells per joint for 3 joints, 22 for 4."""


def learned_times(model, xs: np.ndarray, xg: np.ndarray, chunk: int = 65536) -> np.ndarray:
    """T(xs[i], xg[i]) of a ``TimeField`` for normalized ``(B, dof)`` arrays (no gradients)."""
    out = []
    device = next(model.parameters()).device
    with torch.no_grad():
        for a in range(0, len(xs), chunk):
            s = torch.as_tensor(np.asarray(xs[a:a + chunk], np.float32), device=device)
            g = torch.as_tensor(np.asarray(xg[a:a + chunk], np.float32), device=device)
            out.append(model.travel_time(s, g).cpu().numpy().astype(float))
    return np.concatenate(out) if out else np.zeros(0)


def _compare(T: np.ndarray, T_ref: np.ndarray) -> tuple[float, float]:
    keep = np.isfinite(T_ref) & (T_ref > 0)
    if keep.sum() < 3:
        return float("nan"), float("nan")
    rel = np.abs(T[keep] - T_ref[keep]) / T_ref[keep]
    rho = spearmanr(T[keep], T_ref[keep]).statistic
    return float(np.median(rel)), float(rho)


class FidelityResult(dict):
    """``{"reference", "starts", "rel_error_median", "spearman_median", "per_start": [...], ...}``."""


def fmm_fidelity(scene: Scene, model, *, starts: int = 10, cells: int | None = None, seed: int = 777,
                 progress: bool = True) -> FidelityResult:
    """Learned T(s, .) against FMM travel times from ``starts`` random free cells (up to 4 joints)."""
    if scene.dof > MAX_FMM_DOF:
        raise ValueError(f"fmm fidelity needs a grid: at most {MAX_FMM_DOF} joints, the scene has {scene.dof}")
    cells = int(cells or round(FMM_GRID_CELLS ** (1.0 / scene.dof)))
    free, speed = grid_speeds(scene, cells, progress=progress)
    rng = np.random.default_rng(seed)
    free_idx = np.argwhere(free)
    centres = (free_idx + 0.5) / cells - 0.5
    rows = []
    for k in rng.choice(len(free_idx), size=min(starts, len(free_idx)), replace=False):
        T_ref = travel_times_from(free, speed, tuple(free_idx[k]))
        if T_ref is None:  # an isolated cell
            continue
        T_ref = T_ref[tuple(free_idx.T)]
        T_ref[k] = np.inf  # the start itself: T = 0 by construction
        T = learned_times(model, np.repeat(centres[k][None], len(centres), 0), centres)
        rel, rho = _compare(T, T_ref)
        rows.append({"start": centres[k].tolist(), "reachable": int(np.isfinite(T_ref).sum()), "rel_error": rel,
                     "spearman": rho})
    return _summary("fmm", rows, {"cells_per_joint": cells, "free_cells": int(free.sum())})


def roadmap_fidelity(roadmap: Roadmap, model, *, starts: int = 10, seed: int = 777) -> FidelityResult:
    """Learned T(s, .) against the roadmap's shortest-path travel times from ``starts`` random nodes
    (over its checked edges)."""
    roadmap = roadmap.verified()
    rng = np.random.default_rng(seed)
    big = np.bincount(roadmap.component).argmax()
    pool = np.nonzero(roadmap.component == big)[0]
    rows = []
    for k in rng.choice(pool, size=min(starts, len(pool)), replace=False):
        T_ref = roadmap.travel_times_from(np.array([k]))[0]
        T_ref[k] = np.inf  # the start itself: T = 0 by construction
        T = learned_times(model, np.repeat(roadmap.x[k][None], len(roadmap), 0), roadmap.x)
        rel, rho = _compare(T, T_ref)
        rows.append({"start": roadmap.x[k].tolist(), "reachable": int(np.isfinite(T_ref).sum()), "rel_error": rel,
                     "spearman": rho})
    return _summary("roadmap", rows, {"nodes": len(roadmap)})


def _summary(reference: str, rows: list[dict], extra: dict) -> FidelityResult:
    rel = np.array([r["rel_error"] for r in rows], float)
    rho = np.array([r["spearman"] for r in rows], float)
    return FidelityResult(reference=reference, starts=len(rows), **extra,
                          rel_error_median=float(np.nanmedian(rel)) if len(rows) else None,
                          spearman_median=float(np.nanmedian(rho)) if len(rows) else None,
                          per_start=rows)
