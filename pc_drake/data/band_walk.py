"""Near-obstacle starts without rejection from uniform: random walks that stay in the band.

The recipe wants starts uniformly distributed over the band B = {d_min <= d(q) <= d_max}.
Rejection from uniform draws exactly that, at 1 / p speed queries per sample when a share p of
the box lies in B: 55 queries per sample where p is 1.8 % (a UR5 among sparse shelves).

Slice sampling along random lines (Neal 2003, with shrinkage) has the uniform distribution on B
as its invariant distribution: from x, pick a random direction u and an interval [L, R] of width w
around 0 placed at random; draw t in it; x + t u is the next state if it lies in B (and in the
box), else the interval shrinks to the side of t that holds 0 and t is drawn again. A step
almost always moves (unlike a Metropolis walk, which keeps its state on every rejection; here only
when ``max_tries`` draws all miss), at a few speed queries. Chains started from rejection
samples, which are already uniform on B, stay uniform on B at every step, so each step is one
more sample of the same distribution. Samples of one chain are correlated, so the chains are
short and many: every chunk's rejection samples start one chain each. Per sample this costs
about (1 / p + (pilot + steps) * tries) / (1 + steps) queries instead of 1 / p.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

__all__ = ["WalkStats", "band_walk", "walk_queries_per_sample"]


@dataclass(kw_only=True)
class WalkStats:
    """What a walk did: speed queries, mean queries per recorded step, share of steps that stayed
    put (the shrinkage gave up after ``max_tries``), final interval width."""

    queries: int
    tries: float
    stayed: float
    width: float


def band_walk(speed_of: Callable[[np.ndarray], np.ndarray], in_band: Callable[[np.ndarray], np.ndarray],
              x: np.ndarray, s: np.ndarray, steps: int, rng: np.random.Generator, *, width: float = 0.1,
              pilot: int = 4, max_tries: int = 8) -> tuple[np.ndarray, np.ndarray, WalkStats]:
    """Run one chain from each band sample ``x (m, dof)`` (normalized box, speeds ``s (m,)``) for
    ``steps`` recorded steps; returns the chains' states ``(steps * m, dof)``, their speeds and stats.

    Args:
        speed_of: speeds of normalized configurations ``(B, dof) -> (B,)``.
        in_band: ``speeds (B,) -> (B,) bool``: whether each lies in the band.
        width: initial interval width (normalized units), tuned in ``pilot`` unrecorded steps
            towards 2-3 queries per step.
        max_tries: draws per step before a chain stays where it is for that step.
    """
    x, s = np.array(x, dtype=float), np.array(s, dtype=float)
    m, dof = x.shape
    if m == 0 or steps <= 0:
        return np.zeros((0, dof)), np.zeros(0), WalkStats(queries=0, tries=0.0, stayed=0.0, width=float(width))
    queries = recorded_queries = stayed = 0
    out_x, out_s = [], []
    for step in range(pilot + steps):
        u = rng.normal(size=(m, dof))
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        lo = -width * rng.random(m)
        hi = lo + width
        todo = np.arange(m)
        step_queries = 0
        for _ in range(max_tries):
            t = lo[todo] + (hi[todo] - lo[todo]) * rng.random(len(todo))
            prop = x[todo] + t[:, None] * u[todo]
            ok = np.all(np.abs(prop) <= 0.5, axis=1)  # outside the box: rejected without a query
            if ok.any():
                sp = speed_of(prop[ok])
                step_queries += int(ok.sum())
                band = in_band(sp)
                hit = np.nonzero(ok)[0][band]
                x[todo[hit]], s[todo[hit]] = prop[hit], sp[band]
                ok[np.nonzero(ok)[0][~band]] = False
            miss = ~ok
            neg = t < 0  # shrink towards 0 from the side of the rejected draw
            lo[todo[miss & neg]] = t[miss & neg]
            hi[todo[miss & ~neg]] = t[miss & ~neg]
            todo = todo[miss]
            if not len(todo):
                break
        queries += step_queries
        if step < pilot:  # tune the width, nothing recorded
            tries = step_queries / m
            width *= 0.6 if tries > 3.0 else (1.6 if tries < 1.8 else 1.0)
            continue
        recorded_queries += step_queries
        stayed += len(todo)
        out_x.append(x.copy())
        out_s.append(s.copy())
    return (np.concatenate(out_x), np.concatenate(out_s),
            WalkStats(queries=queries, tries=recorded_queries / (m * steps), stayed=stayed / (m * steps), width=float(width)))


def walk_queries_per_sample(band_fraction: float, steps: int, pilot: int, tries: float = 2.5) -> float:
    """Speed queries per band sample of a chunk of uniform candidates whose band samples each start
    a chain of ``pilot + steps`` steps at about ``tries`` queries each."""
    p = max(band_fraction, 1e-6)
    return (1.0 / p + (pilot + steps) * tries) / (1.0 + steps)
