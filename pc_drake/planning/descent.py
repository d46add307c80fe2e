"""Bidirectional gradient descent on a time field (pure batched tensor functions).

Each iteration moves the start branch and the goal branch towards each other along
v = -grad T / |grad T|^2 (= S^2 (-grad T): steps of length alpha * S, slow near obstacles),
normalized per row, clamped to the box [-0.5, 0.5]^dof; a query stops when its two
branches are within ``tol``. The path is the start branch, then the reversed goal branch.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from pc_drake.model.velocity import descent_velocities

__all__ = ["descent_velocities", "bidirectional_descent", "DescentResult"]

@dataclass
class DescentResult:
    """Branches of a batch of descents.

    ``start_branch``/``goal_branch``: ``(K + 1, B, dof)`` positions per iteration (rows
    frozen after they converge); ``iterations (B,)``: iterations used by each query;
    ``converged (B,)``.
    """

    start_branch: torch.Tensor
    goal_branch: torch.Tensor
    iterations: torch.Tensor
    converged: torch.Tensor

    def path(self, b: int) -> torch.Tensor:
        """Waypoints ``(N, dof)`` of query ``b``: start branch + reversed goal branch."""
        k = int(self.iterations[b])
        return torch.cat([self.start_branch[: k + 1, b], self.goal_branch[: k + 1, b].flip(0)], 0)


@torch.no_grad()
def bidirectional_descent(field, xs: torch.Tensor, xg: torch.Tensor, *, alpha: float = 0.02,
                          tol: float = 0.04, max_iters: int = 300, patience: int = 40) -> DescentResult:
    """Plan a batch of queries ``(B, dof)`` (normalized) by bidirectional descent on ``field``.

    A query whose gap |g - s| has not shrunk by ``alpha / 4`` for ``patience`` iterations is
    stuck in a local minimum and stops early (not converged).
    """
    s, g = xs.clone(), xg.clone()
    batch = s.shape[0]
    iterations = torch.zeros(batch, dtype=torch.long, device=s.device)
    gap = (g - s).norm(dim=-1)
    converged = gap < tol
    best_gap, best_it = gap.clone(), torch.zeros(batch, dtype=torch.long, device=s.device)
    starts, goals = [s.clone()], [g.clone()]
    active = ~converged
    for it in range(1, max_iters + 1):
        if not bool(active.any()):
            break
        idx = active.nonzero().squeeze(-1)
        _, vs, vg = descent_velocities(field, s[idx], g[idx])
        s[idx] = (s[idx] + alpha * vs).clamp(-0.5, 0.5)
        g[idx] = (g[idx] + alpha * vg).clamp(-0.5, 0.5)
        iterations[idx] = it
        gap_now = (g[idx] - s[idx]).norm(dim=-1)
        done = gap_now < tol
        converged[idx[done]] = True
        improved = gap_now < best_gap[idx] - 0.25 * alpha
        best_gap[idx[improved]] = gap_now[improved]
        best_it[idx[improved]] = it
        stuck = (it - best_it[idx]) > patience
        active[idx[done | stuck]] = False
        starts.append(s.clone())
        goals.append(g.clone())
    return DescentResult(torch.stack(starts), torch.stack(goals), iterations, converged)
