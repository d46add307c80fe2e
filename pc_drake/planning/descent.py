"""Bidirectional gradient descent on a time field: one loop over a field backend.

Each iteration moves the start branch and the goal branch towards each other along
v = -grad T / |grad T|^2 (= S^2 (-grad T): steps of length alpha * S, slow near obstacles),
normalized per row, clamped to the box [-0.5, 0.5]^dof; a query stops when its two
branches are within ``tol``. The path is the start branch, then the reversed goal branch.

The loop runs on NumPy float64 rows; the field comes in through ``velocities(s, g)`` of a backend
(``pc_drake.planning.backends``: torch autograd, in the model's precision and on its device, the rows
copied there and back each step; the hand-written NumPy network). The compiled backend runs this
same loop as one numba function (``compiled_field``), tested step for step against it.

Its numba kernels release the GIL (``pc_drake.scene.jit``: the planner's workers run them side by side).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pc_drake.model.velocity import TorchVelocities, descent_velocities
from pc_drake.scene.jit import njit

__all__ = ["descent_velocities", "bidirectional_descent", "DescentResult", "track_best_gap"]


@dataclass(kw_only=True)
class DescentResult:
    """Branches of a batch of descents.

    ``start_branch``/``goal_branch``: ``(K + 1, B, dof)`` positions per iteration (rows
    frozen after they stop); ``iterations (B,)``: iterations used by each query; ``converged (B,)``.
    """

    start_branch: np.ndarray
    goal_branch: np.ndarray
    iterations: np.ndarray
    converged: np.ndarray

    def path(self, b: int) -> np.ndarray:
        """Waypoints ``(N, dof)`` of query ``b``: start branch + reversed goal branch."""
        k = int(self.iterations[b])
        return np.concatenate([self.start_branch[: k + 1, b], self.goal_branch[: k + 1, b][::-1]], 0)


def bidirectional_descent(field, xs, xg, *, alpha: float = 0.02, tol: float = 0.04, max_iters: int = 300,
                          patience: int = 40) -> DescentResult:
    """Plan a batch of queries ``(B, dof)`` (normalized) by bidirectional descent on ``field``: a
    backend (anything with ``velocities(s, g)`` on NumPy rows) or a torch time field (its autograd
    velocities, ``model.velocity.TorchVelocities``).

    A query whose gap |g - s| has not shrunk by ``alpha / 4`` for ``patience`` iterations is
    stuck in a local minimum and stops early (not converged).
    """
    if not hasattr(field, "velocities"):
        field = TorchVelocities(field)
    s, g = _rows(xs), _rows(xg)
    batch = len(s)
    iterations = np.zeros(batch, dtype=int)
    gap = np.linalg.norm(g - s, axis=1)
    converged = gap < tol
    best_gap, best_it = gap.copy(), np.zeros(batch, dtype=int)
    starts, goals = [s.copy()], [g.copy()]
    active = ~converged
    for it in range(1, max_iters + 1):
        if not active.any():
            break
        idx = np.nonzero(active)[0]
        vs, vg = field.velocities(s[idx], g[idx])
        s[idx] = np.clip(s[idx] + alpha * vs, -0.5, 0.5)
        g[idx] = np.clip(g[idx] + alpha * vg, -0.5, 0.5)
        iterations[idx] = it
        gap_now = np.linalg.norm(g[idx] - s[idx], axis=1)
        done = gap_now < tol
        converged[idx[done]] = True
        improved = gap_now < best_gap[idx] - 0.25 * alpha
        best_gap[idx[improved]] = gap_now[improved]
        best_it[idx[improved]] = it
        stuck = (it - best_it[idx]) > patience
        active[idx[done | stuck]] = False
        starts.append(s.copy())
        goals.append(g.copy())
    return DescentResult(start_branch=np.stack(starts), goal_branch=np.stack(goals), iterations=iterations, converged=converged)


def _rows(x) -> np.ndarray:
    """A float64 copy of ``(B, dof)`` rows (a NumPy array or a tensor on any device)."""
    if hasattr(x, "detach"):
        x = x.detach().cpu().numpy()
    return np.array(x, dtype=float)


@njit
def track_best_gap(start_branch, goal_branch, iterations, rows, offset, delta, best_gap, best_it):
    """The patience rule's bookkeeping over a stretch of descent steps, in place: for row ``m`` of the
    stretch (query ``rows[m]``) and each of its steps ``t = 1 .. iterations[m]``, a gap |g - s| below
    ``best_gap - delta`` becomes the best, reached at iteration ``offset + t`` (``best_it``)."""
    steps, dof = start_branch.shape[0] - 1, start_branch.shape[2]
    for m in range(rows.shape[0]):
        i = rows[m]
        for t in range(1, min(iterations[m], steps) + 1):
            acc = 0.0
            for d in range(dof):
                v = goal_branch[t, m, d] - start_branch[t, m, d]
                acc += v * v
            gap = np.sqrt(acc)
            if gap < best_gap[i] - delta:
                best_gap[i] = gap
                best_it[i] = offset + t
