"""Random partial shortcuts of a free path, each one verified by the exact check.

Replace the stretch from a point ``a`` on segment ``i`` to a point ``b`` on a later segment ``j``
by the straight segment ``a-b`` when the new window ``path[i] -> a -> b -> path[j + 1]`` passes the
exact check, as OMPL's path simplifier does. The result is never longer than the input and is free at
``path_resolution``. Used by the roadmap route (``roadmap_route.py``) and by the execution's timing
(``execution/timing.py``).

Three things keep the checks few. An attempt whose most possible saving (the stretch's length less
``|a - b|``) is below ``min_gain`` of the path's length is not checked. The attempts stop after
``patience`` in a row that shortened nothing (OMPL's ``maxEmptySteps``): most of the saving comes from the
first few that pass. And the pieces ``path[i] -> a``
and ``b -> path[j + 1]``, cut from segments that passed, are checked once at the end (their samples
differ from their old segment's, so they need a check of their own; they almost always pass):
where one of them fails there, the attempts are made again with every window checked as a whole
before it is kept, from the same random draws.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from pc_drake.planning.lockstep import Check, Steps, run

if TYPE_CHECKING:
    from pc_drake.scene.scene import Scene

__all__ = ["partial_shortcuts", "partial_shortcut_steps", "drop_duplicates"]

_EPS = 1e-9
"""Consecutive waypoints closer than this are one."""


def partial_shortcuts(scene: Scene, path: np.ndarray, attempts: int, rng: np.random.Generator, *,
                      min_gain: float = 0.0, patience: int | None = None) -> np.ndarray:
    """At most ``attempts`` random partial shortcuts of a free ``(N, dof)`` path in joint units; an attempt
    that could save less than ``min_gain`` of the path's length is not checked; ``patience``: stop after
    that many attempts in a row that shortened nothing (None: never)."""
    return run(scene, partial_shortcut_steps(path, attempts, rng, min_gain=min_gain, patience=patience))


def partial_shortcut_steps(path: np.ndarray, attempts: int, rng: np.random.Generator, *,
                           min_gain: float = 0.0, patience: int | None = None) -> Steps:
    """``partial_shortcuts`` as a routine whose exact checks are requests (``lockstep``)."""
    given = np.asarray(path, dtype=float)
    if len(given) < 2:
        return given
    # (a segment that dropping a repeated waypoint moved, by at most _EPS, is new: checked at the end)
    path, merged = _drop_duplicates_marked(given, np.zeros(len(given) - 1, dtype=bool))
    state = rng.bit_generator.state
    short, open_ = yield from _attempt_steps(path, merged, attempts, rng, min_gain, patience, whole_windows=False)
    if not open_.any() or (yield Check(_segments(short, open_))).all():
        return short
    # a piece cut from a segment that passed collides at its own samples (a graze): the same draws again,
    # each window checked whole before it is kept (what is left open is moved segments alone)
    rng.bit_generator.state = state
    short, open_ = yield from _attempt_steps(path, merged, attempts, rng, min_gain, patience, whole_windows=True)
    if not open_.any() or (yield Check(_segments(short, open_))).all():
        return short
    return given


def _attempts(scene: Scene, path: np.ndarray, open_: np.ndarray, attempts: int, rng: np.random.Generator,
              min_gain: float, patience: int | None, whole_windows: bool) -> tuple[np.ndarray, np.ndarray]:
    """The shortcut path and, per segment, whether it is still to be checked (``open_``: the input's;
    with ``whole_windows`` only segments that dropping a repeated waypoint moved)."""
    return run(scene, _attempt_steps(path, open_, attempts, rng, min_gain, patience, whole_windows))


def _attempt_steps(path: np.ndarray, open_: np.ndarray, attempts: int, rng: np.random.Generator, min_gain: float,
                   patience: int | None, whole_windows: bool) -> Steps:
    """``_attempts`` as a routine (``lockstep``)."""
    idle = 0  # attempts in a row that shortened nothing
    for _ in range(int(attempts)):
        if len(path) < 3 or (patience is not None and idle >= patience):
            break
        idle += 1
        i, j = np.sort(rng.choice(len(path) - 1, size=2, replace=False))
        ta, tb = rng.random(2)
        a = path[i] + ta * (path[i + 1] - path[i])
        b = path[j] + tb * (path[j + 1] - path[j])
        seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
        gain = (1.0 - ta) * seg[i] + seg[i + 1:j].sum() + tb * seg[j] - np.linalg.norm(b - a)
        if gain <= 0.0 or gain < min_gain * seg.sum():
            continue
        # the new piece a-b first (where a shortcut collides, with the collision proof at its middle first)
        if not (yield Check([np.stack([a, b])], middle_first=True))[0]:
            continue
        if whole_windows and not (yield Check([np.stack([path[i], a]), np.stack([b, path[j + 1]])])).all():
            continue
        idle = 0
        points = np.concatenate([path[:i + 1], a[None], b[None], path[j + 1:]])
        pending = np.concatenate([open_[:i], [not whole_windows, False, not whole_windows], open_[j + 1:]])
        path, open_ = _drop_duplicates_marked(points, pending)
    return path, open_


def _segments(path: np.ndarray, which: np.ndarray) -> list[np.ndarray]:
    return [path[k:k + 2] for k in np.nonzero(which)[0]]


def _drop_duplicates_marked(path: np.ndarray, pending: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``drop_duplicates`` of a path of two waypoints or more, with a flag per segment: a segment whose
    start point moved (a duplicate before it dropped) is a new segment and is flagged."""
    keep = np.r_[True, np.linalg.norm(np.diff(path, axis=0), axis=1) > _EPS]
    idx = np.nonzero(keep)[0]
    if len(idx) == 1:  # one repeated point: both ends stay
        return path[[0, -1]], np.ones(1, dtype=bool)
    ends = idx[1:]  # the kept segment ending at kept point q is old segment q - 1, from kept point p
    flags = pending[ends - 1] | (ends - 1 != idx[:-1])
    return path[idx], flags


def drop_duplicates(path: np.ndarray, eps: float = _EPS) -> np.ndarray:
    """The path without repeated consecutive waypoints (a path of one repeated point keeps both ends)."""
    keep = np.r_[True, np.linalg.norm(np.diff(path, axis=0), axis=1) > eps]
    out = path[keep]
    if len(out) == 1 and len(path) > 1:
        out = path[[0, -1]]
    return out
