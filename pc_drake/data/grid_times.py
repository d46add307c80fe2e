"""Travel times on a grid of the configuration space by the fast marching method (up to 4 joints).

The network's normalized box is cut into ``cells`` per joint; each cell centre is checked once with
the exact Drake checker and, where free, given the scene's speed S*(q) (cached per scene hash and
grid size under ``~/.cache/pc_drake/fidelity``). From a source cell, scikit-fmm solves
|grad T| = 1 / S* over the free cells with the colliding ones masked: the viscosity solution of the
Eikonal equation that the time field is trained on, in its units (normalized length / speed), up to
the grid's first-order error. Unlike the PDE loss, it is global: a wall between two cells makes
their time the way round the wall.

Two consumers: training's grid anchors (``grid_anchors``: travel times between free cells as the
anchors' targets, where a roadmap's sparse nodes miss doorways and the orientations that pass them:
``docs/global_structure.md``) and the field-fidelity metric (``pc_drake.benchmark.fidelity``).
A grid of 1.7 M cells is 119 cells per joint for 3 joints and 36 for 4; for more joints it is far
coarser than the gaps between obstacles, and the roadmap takes its place.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from tqdm.auto import tqdm

from pc_drake.data.anchors import AnchorData, DirectionData
from pc_drake.files import atomic_path, read_cache
from pc_drake.paths import cache_dir
from pc_drake.settings import COUNT, NON_NEGATIVE, NON_NEGATIVE_INT, check_fields

if TYPE_CHECKING:
    from pc_drake.scene.scene import Scene

__all__ = ["MAX_GRID_DOF", "GridAnchorConfig", "grid_speeds", "grid_cells_per_joint", "travel_times_from",
           "descent_directions", "grid_anchors", "grid_targets"]

MAX_GRID_DOF = 4
"""Scenes of up to this many joints get a grid (the anchors' ``auto`` source, the FMM fidelity)."""


def grid_cells_per_joint(dof: int, total: int) -> int:
    """Cells per joint of a grid of about ``total`` cells."""
    return max(2, int(round(float(total) ** (1.0 / max(1, dof)))))


def grid_speeds(scene: Scene, cells: int, *, progress: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """(free mask, speed) on a grid of ``cells`` per joint over the normalized box (cell centres),
    each of shape ``(cells,) * dof``; cached per scene hash and grid size."""
    path = cache_dir("fidelity") / f"{scene.name}-{scene.hash}-{int(cells)}.npz"
    shape = (int(cells),) * scene.dof

    def reader(p):
        with np.load(p, allow_pickle=False) as data:
            free, speed = data["free"], data["speed"]
        if free.shape != shape or speed.shape != shape:
            raise ValueError(f"grid of shape {free.shape}, not {shape}")
        return free, speed

    cached = read_cache(path, reader, "grid cache")
    if cached is not None:
        return cached
    idx = np.stack(np.unravel_index(np.arange(int(np.prod(shape))), shape), axis=1)
    q = scene.from_normalized((idx + 0.5) / cells - 0.5)
    free = np.zeros(len(q), dtype=bool)
    chunk = 100_000
    for a in tqdm(range(0, len(q), chunk), desc=f"grid {scene.name}", unit="chunk", disable=not progress):
        free[a:a + chunk] = scene.is_free(q[a:a + chunk])
    speed = np.zeros(len(q))
    where = np.nonzero(free)[0]
    bar = tqdm(total=len(where), desc=f"grid speeds {scene.name}", unit="cfg", disable=not progress)
    for a in range(0, len(where), 20_000):
        part = where[a:a + 20_000]
        speed[part] = scene.speed(q[part])
        bar.update(len(part))
    bar.close()
    free, speed = free.reshape(shape), speed.reshape(shape)
    with atomic_path(path) as tmp:
        np.savez_compressed(tmp, free=free, speed=speed)
    return free, speed


def travel_times_from(free: np.ndarray, speed: np.ndarray, source: tuple) -> np.ndarray | None:
    """FMM travel times from the centre of the free cell ``source`` to every cell centre (shape of
    ``free``; inf where colliding or unreachable; 0 at the source), or None when the source is
    isolated. The grid spans the normalized box: a cell is 1 / cells wide."""
    import skfmm

    cells = free.shape[0]
    phi = np.ones(free.shape)
    phi[source] = -1.0
    try:
        T = skfmm.travel_time(np.ma.MaskedArray(phi, mask=~free), np.where(free, speed, 1.0), dx=1.0 / cells)
    except ValueError:  # an isolated cell
        return None
    # the zero contour lies half a cell from the source's centre: add that half cell's time
    T = np.ma.filled(T, np.inf) + 0.5 / cells / speed[source]
    T[~free] = np.inf
    T[source] = 0.0
    return np.asarray(T)


@dataclass
class GridAnchorConfig:
    """How the grid anchors are drawn (``grid_anchors``)."""

    cells: int = 1_700_000
    """Grid size in cells (119 per joint for 3 joints, 36 for 4)."""
    sources: int = 200
    """Free cells that the FMM runs from, at most (``cell_visits`` bounds them)."""
    cell_visits: int = 40_000_000
    """Free cells swept by all the FMM runs together, at most: the sources are cut to this over the
    grid's free cells (189 on the piano's 211 k free cells, about 0.3 s each; 56 on the line map's 710 k),
    so that the anchors' time stays near a minute or two whatever the free space."""
    goals: int = 20_000
    """Destinations per source, uniform over the cells it reaches, each jittered within a quarter
    cell of the centre so that the field is not fitted to the lattice alone."""
    slack: float = 0.05
    """The anchors' band is [T* / (1 + slack), T*] around the grid time T*: the FMM is a first-order
    scheme that overestimates the travel time by a few per cent, and its cells are exact where the
    roadmap's routes are 1.07-1.36x detours (``TrainConfig.anchor_slack``)."""
    directions: int = 2_000
    """Direction anchors per source (with ``direction_weight``): the direction -grad T*(source, .) at
    reached cells (central differences of the FMM times), what the descent from there should follow."""
    seed: int = 0
    """Sampling seed."""

    def __post_init__(self) -> None:
        check_fields(self, {"cells": COUNT, "sources": COUNT, "cell_visits": COUNT, "goals": COUNT, "slack": NON_NEGATIVE,
                            "directions": COUNT, "seed": NON_NEGATIVE_INT}, "grid_anchors.")


def descent_directions(T: np.ndarray, cells_idx: np.ndarray) -> np.ndarray:
    """Unit -grad T at the cells ``cells_idx`` ``(K, dof)`` of a grid of times (inf: not reached):
    central differences where both neighbours along an axis are reached, one-sided where one is, 0
    along an axis where none is; rows with no finite difference are 0."""
    n, dof = T.shape[0], cells_idx.shape[1]
    here = T[tuple(cells_idx.T)]
    grad = np.zeros((len(cells_idx), dof))
    for axis in range(dof):
        diffs = []
        for step in (1, -1):
            nb = cells_idx.copy()
            nb[:, axis] += step
            inside = (nb[:, axis] >= 0) & (nb[:, axis] < n)
            nb[:, axis] = np.clip(nb[:, axis], 0, n - 1)
            t = np.where(inside, T[tuple(nb.T)], np.inf)
            with np.errstate(invalid="ignore"):  # inf - inf where nothing is reached: masked below
                slope = (t - here) * step  # times dx
            diffs.append(np.where(np.isfinite(t) & np.isfinite(here), slope, np.nan))
        fwd, bwd = diffs
        grad[:, axis] = np.where(np.isnan(fwd), np.nan_to_num(bwd), np.where(np.isnan(bwd), fwd, 0.5 * (fwd + bwd)))
    norm = np.linalg.norm(grad, axis=1, keepdims=True)
    return np.where(norm > 0, -grad / np.maximum(norm, 1e-300), 0.0)


def grid_anchors(scene: Scene, config: GridAnchorConfig | None = None, *, progress: bool = True) -> AnchorData:
    """Pairs of free cells with their FMM travel time (``AnchorData`` with the config's slack)."""
    return grid_targets(scene, config, directions=False, progress=progress)[0]


def grid_targets(scene: Scene, config: GridAnchorConfig | None = None, *, directions: bool = True,
                 progress: bool = True) -> tuple[AnchorData, DirectionData | None]:
    """The grid anchors and, with ``directions``, direction anchors from the same FMM runs: pairs
    (reached cell, source cell) with the unit -grad T*(source, .) at the reached cell, from cells at
    least two cells from the source (``DirectionData``; None without ``directions``)."""
    config = config or GridAnchorConfig()
    if scene.dof > MAX_GRID_DOF:
        raise ValueError(f"grid anchors need a grid: at most {MAX_GRID_DOF} joints, {scene.name!r} has {scene.dof}")
    cells = grid_cells_per_joint(scene.dof, config.cells)
    free, speed = grid_speeds(scene, cells, progress=progress)
    free_idx = np.argwhere(free)
    dof = scene.dof
    centres = (free_idx + 0.5) / cells - 0.5
    rng = np.random.default_rng(config.seed)
    direction_rng = np.random.default_rng(config.seed + 1)  # the anchors stay the same with or without
    xs, xg, tt = [], [], []
    ds, dg, dd = [], [], []
    count = min(int(config.sources), max(1, int(config.cell_visits) // max(1, len(free_idx))), len(free_idx))
    sources = rng.choice(len(free_idx), size=count, replace=False)
    for k in tqdm(sources, desc="grid anchors", unit="source", disable=not progress):
        grid_T = travel_times_from(free, speed, tuple(free_idx[k]))
        if grid_T is None:
            continue
        T = grid_T[tuple(free_idx.T)]
        reach = np.nonzero(np.isfinite(T) & (T > 0))[0]
        if len(reach) == 0:
            continue
        away = reach[np.abs(free_idx[reach] - free_idx[k]).max(axis=1) >= 2] if directions else reach[:0]
        if len(away):
            at = direction_rng.choice(away, size=min(int(config.directions), len(away)), replace=False)
            d = descent_directions(grid_T, free_idx[at])
            keep = np.linalg.norm(d, axis=1) > 0
            ds.append(centres[at[keep]])
            dg.append(np.repeat(centres[k][None], int(keep.sum()), 0))
            dd.append(d[keep])
        pick = rng.choice(reach, size=min(int(config.goals), len(reach)), replace=False)
        jitter = (rng.random((len(pick), dof)) - 0.5) * (0.5 / cells)
        xs.append(np.repeat(centres[k][None], len(pick), 0))
        xg.append(centres[pick] + jitter)
        tt.append(T[pick])
    direction_data = None
    if directions:
        direction_data = DirectionData(xs=_stack(ds, dof), xg=_stack(dg, dof), direction=_stack(dd, dof))
    xs, xg, tt = _stack(xs, dof), _stack(xg, dof), _stack(tt, 0)
    flip = rng.random(len(xs)) < 0.5  # neither argument of T sees only sources
    xs[flip], xg[flip] = xg[flip].copy(), xs[flip].copy()
    order = rng.permutation(len(xs))
    return AnchorData(xs=xs[order], xg=xg[order], time=tt[order], slack=config.slack), direction_data


def _stack(parts: list, dof: int) -> np.ndarray:
    """The parts concatenated as float32, or an empty ``(0, dof)`` array (``(0,)`` for ``dof`` 0)."""
    if parts:
        return np.concatenate(parts).astype(np.float32)
    return np.zeros((0, dof) if dof else 0, np.float32)
