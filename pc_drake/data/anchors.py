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
from pc_drake.settings import COUNT, FRACTION, NON_NEGATIVE_INT, POSITIVE, check_fields

__all__ = ["AnchorConfig", "AnchorData", "roadmap_anchors", "DirectionConfig", "DirectionData", "roadmap_directions",
           "route_directions"]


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


@dataclass(kw_only=True)
class AnchorData:
    """Normalized pairs ``(N, dof)`` float32 and their reference travel times ``(N,)`` float32: the
    roadmap's (``roadmap_anchors``) or the grid's (``pc_drake.data.grid_times.grid_anchors``)."""

    xs: np.ndarray
    xg: np.ndarray
    time: np.ndarray
    slack: float | None = None
    """The band's slack that these times call for (None: ``TrainConfig.anchor_slack``, the roadmap's)."""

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
        pick = _pick_by_detour(rng, roadmap, reach, src, times, min(per_source, len(reach)), config.detour_share)
        xs.append(np.repeat(roadmap.x[src][None], len(pick), 0))
        xg.append(roadmap.x[pick])
        tt.append(times[pick])
    if not xs:
        dof = roadmap.x.shape[1]
        return AnchorData(xs=np.zeros((0, dof), np.float32), xg=np.zeros((0, dof), np.float32), time=np.zeros(0, np.float32))
    xs, xg, tt = np.concatenate(xs), np.concatenate(xg), np.concatenate(tt)
    # half of the pairs run the other way, so neither argument of T sees only sources
    flip = rng.random(len(xs)) < 0.5
    xs[flip], xg[flip] = xg[flip].copy(), xs[flip].copy()
    order = rng.permutation(len(xs))[: int(config.pairs)]
    return AnchorData(xs=xs[order].astype(np.float32), xg=xg[order].astype(np.float32), time=tt[order].astype(np.float32))


@dataclass
class DirectionConfig:
    """How direction anchors are drawn from the roadmap's shortest-path trees."""

    pairs: int = 200_000
    """Direction anchors (start node, goal node, unit direction of the route's first stretch)."""
    sources: int = 400
    """Goal nodes whose shortest-path trees are read (Dijkstra each)."""
    lookahead: float = 0.08
    """Arc length along the route (normalized units) to the point the direction aims at: a few
    roadmap hops, so the direction follows the route round walls but not each node's jitter."""
    detour_share: float = 0.5
    """Share of the pairs drawn in proportion to their detour (as ``AnchorConfig.detour_share``):
    where the straight direction is most wrong."""
    seed: int = 1
    """Sampling seed."""

    def __post_init__(self) -> None:
        check_fields(self, {"pairs": COUNT, "sources": COUNT, "lookahead": POSITIVE, "detour_share": FRACTION,
                            "seed": NON_NEGATIVE_INT}, "directions.")


@dataclass(kw_only=True)
class DirectionData:
    """Normalized starts and goals ``(N, dof)`` and the unit direction ``(N, dof)`` in which the
    roadmap's shortest route leaves the start towards the goal, all float32."""

    xs: np.ndarray
    xg: np.ndarray
    direction: np.ndarray

    def __len__(self) -> int:
        return len(self.xs)


def route_directions(x: np.ndarray, pred: np.ndarray, starts: np.ndarray, goal: int, lookahead: float) -> np.ndarray:
    """Unit directions ``(len(starts), dof)`` from each start node towards the point ``lookahead``
    along its shortest route to ``goal`` (the predecessor array of the goal's tree), walked for all
    starts at once; a route shorter than ``lookahead`` aims at the goal."""
    starts = np.asarray(starts, dtype=np.int64)
    cur = starts.copy()
    aim = x[goal][None].repeat(len(starts), 0)
    walked = np.zeros(len(starts))
    active = np.ones(len(starts), dtype=bool)
    while active.any():
        idx = np.nonzero(active)[0]
        nxt = pred[cur[idx]]
        ended = nxt < 0  # at the goal: aim stays there
        active[idx[ended]] = False
        idx, nxt = idx[~ended], nxt[~ended]
        step = np.linalg.norm(x[nxt] - x[cur[idx]], axis=1)
        reach = walked[idx] + step >= lookahead
        # the point at exactly ``lookahead`` on the segment that crosses it
        t = np.clip((lookahead - walked[idx]) / np.maximum(step, 1e-12), 0.0, 1.0)[:, None]
        hit = idx[reach]
        aim[hit] = x[cur[hit]] + t[reach] * (x[nxt[reach]] - x[cur[hit]])
        active[hit] = False
        walked[idx] += step
        cur[idx] = nxt
    d = aim - x[starts]
    return d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12)


def roadmap_directions(roadmap: Roadmap, config: DirectionConfig | None = None, *,
                       progress: bool = True) -> DirectionData:
    """Pairs of connected roadmap nodes with the direction of the roadmap's route between them:
    what -grad_s T(s, g) should point along where the route bends round obstacles."""
    roadmap = roadmap.verified()
    config = config or DirectionConfig()
    rng = np.random.default_rng(config.seed)
    n = len(roadmap)
    goals = rng.choice(n, size=min(int(config.sources), n), replace=False)
    per_goal = int(np.ceil(config.pairs / max(1, len(goals))))
    xs, xg, dd = [], [], []
    for goal in tqdm(goals, desc="roadmap directions", unit="goal", disable=not progress):
        times, pred = roadmap.shortest_path_tree(goal)
        reach = np.nonzero(np.isfinite(times) & (np.arange(n) != goal))[0]
        if len(reach) == 0:
            continue
        pick = _pick_by_detour(rng, roadmap, reach, goal, times, min(per_goal, len(reach)), config.detour_share)
        xs.append(roadmap.x[pick])
        xg.append(np.repeat(roadmap.x[goal][None], len(pick), 0))
        dd.append(route_directions(roadmap.x, pred, pick, goal, config.lookahead))
    dof = roadmap.x.shape[1]
    if not xs:
        empty = np.zeros((0, dof), np.float32)
        return DirectionData(xs=empty, xg=empty.copy(), direction=empty.copy())
    order = rng.permutation(sum(len(a) for a in xs))[: int(config.pairs)]
    xs, xg, dd = (np.concatenate(a)[order].astype(np.float32) for a in (xs, xg, dd))
    return DirectionData(xs=xs, xg=xg, direction=dd)


def _pick_by_detour(rng, roadmap: Roadmap, reach: np.ndarray, src: int, times: np.ndarray, k: int,
                    detour_share: float) -> np.ndarray:
    """``k`` of the ``reach``able nodes: a ``detour_share`` in proportion to their detour (the route's
    time over the straight segment's, minus 1), the rest uniformly."""
    n_detour = int(round(detour_share * k))
    straight = np.linalg.norm(roadmap.x[reach] - roadmap.x[src], axis=1)
    straight_time = straight * 0.5 * (1.0 / roadmap.speed[reach] + 1.0 / roadmap.speed[src])
    detour = np.maximum(times[reach] / np.maximum(straight_time, 1e-12) - 1.0, 0.0)
    weighted = (rng.choice(reach, size=n_detour, replace=False, p=detour / detour.sum())
                if n_detour and detour.sum() > 0 and np.count_nonzero(detour) >= n_detour else reach[:0])
    rest = np.setdiff1d(reach, weighted)
    return np.concatenate([weighted, rng.choice(rest, size=min(k - len(weighted), len(rest)), replace=False)])
