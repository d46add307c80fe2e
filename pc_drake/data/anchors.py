"""Travel-time anchors from the roadmap: weak global supervision for the time field.

The Eikonal loss only constrains the field's gradient locally, so a smooth network can satisfy
it almost everywhere while T(s, g) across a wall stays near the straight-line time: the descent
then runs into the wall and stalls. The roadmap's shortest paths say how long the trip really
is. Pairs of roadmap nodes (i, j) with their roadmap travel time C_ij give two bounds on the true
T(i, j): C_ij from above (a feasible motion, up to the edge quadrature), C_ij / (1 + slack) from
below (the roadmap's detour over the true shortest path is assumed below ``slack``). The trainer
penalizes T outside that band (``pc_drake.training.losses.anchor_loss``), in the spirit of
H-NTFields' roadmap bounds (arXiv 2604.13204) beside the paper's PDE loss.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from tqdm.auto import tqdm

from pc_drake.data.roadmap import Roadmap
from pc_drake.settings import COUNT, FRACTION, NON_NEGATIVE_INT, check_fields

__all__ = ["AnchorConfig", "AnchorData", "roadmap_anchors"]


@dataclass
class AnchorConfig:
    """How anchor pairs are drawn from the roadmap."""

    pairs: int = 200_000
    """Anchor pairs (node, node, roadmap travel time)."""
    sources: int = 400
    """Roadmap nodes that shortest paths are computed from (Dijkstra each)."""
    detour_share: float = 0.5
    """Share of the pairs drawn in proportion to their detour: the roadmap time over the straight
    segment's time estimated from the two ends' speeds, minus 1. Pairs across walls score high
    (fast ends, long way round), pairs in a slow narrow region do not; this is where a field fitted
    to the Eikonal loss alone is most wrong. The rest are drawn uniformly among the reachable nodes."""
    seed: int = 0
    """Sampling seed."""

    def __post_init__(self) -> None:
        check_fields(self, {"pairs": COUNT, "sources": COUNT, "detour_share": FRACTION, "seed": NON_NEGATIVE_INT},
                     "anchors.")


@dataclass
class AnchorData:
    """Normalized node pairs ``(N, dof)`` float32 and their roadmap travel times ``(N,)`` float32."""

    xs: np.ndarray
    xg: np.ndarray
    time: np.ndarray

    def __len__(self) -> int:
        return len(self.xs)


def roadmap_anchors(roadmap: Roadmap, config: AnchorConfig | None = None, *, progress: bool = True) -> AnchorData:
    """Pairs of connected roadmap nodes with their shortest-path travel times."""
    roadmap = roadmap.verified()  # upper bounds only from edges that passed the exact check
    config = config or AnchorConfig()
    rng = np.random.default_rng(config.seed)
    n = len(roadmap)
    sources = rng.choice(n, size=min(int(config.sources), n), replace=False)
    per_source = int(np.ceil(config.pairs / max(1, len(sources))))
    xs, xg, tt = [], [], []
    for src in tqdm(sources, desc="roadmap anchors", unit="source", disable=not progress):
        times = roadmap.travel_times_from(np.array([src]))[0]
        reach = np.nonzero(np.isfinite(times) & (np.arange(n) != src))[0]
        if len(reach) == 0:
            continue
        k = min(per_source, len(reach))
        n_detour = int(round(config.detour_share * k))
        straight = np.linalg.norm(roadmap.x[reach] - roadmap.x[src], axis=1)
        straight_time = straight * 0.5 * (1.0 / roadmap.speed[reach] + 1.0 / roadmap.speed[src])
        detour = np.maximum(times[reach] / np.maximum(straight_time, 1e-12) - 1.0, 0.0)
        weighted = (rng.choice(reach, size=n_detour, replace=False, p=detour / detour.sum())
                    if n_detour and detour.sum() > 0 and np.count_nonzero(detour) >= n_detour else reach[:0])
        rest = np.setdiff1d(reach, weighted)
        pick = np.concatenate([weighted, rng.choice(rest, size=min(k - len(weighted), len(rest)), replace=False)])
        xs.append(np.repeat(roadmap.x[src][None], len(pick), 0))
        xg.append(roadmap.x[pick])
        tt.append(times[pick])
    if not xs:
        dof = roadmap.x.shape[1]
        return AnchorData(np.zeros((0, dof), np.float32), np.zeros((0, dof), np.float32), np.zeros(0, np.float32))
    xs, xg, tt = np.concatenate(xs), np.concatenate(xg), np.concatenate(tt)
    # half of the pairs run the other way, so neither argument of T sees only sources
    flip = rng.random(len(xs)) < 0.5
    xs[flip], xg[flip] = xg[flip].copy(), xs[flip].copy()
    order = rng.permutation(len(xs))[: int(config.pairs)]
    return AnchorData(xs[order].astype(np.float32), xg[order].astype(np.float32), tt[order].astype(np.float32))
