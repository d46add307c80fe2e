"""The roadmap as a graph for Bellman consistency: each node's free edges and their travel times.

The true travel time has no local minimum but the goal: from every configuration some free move
shortens the remaining time by exactly that move's cost,

    T(i, g) = min over free moves i -> j of [ c_ij + T(j, g) ].

A field fitted to the Eikonal loss (and to far-apart anchors) can break this near walls: two
descent fronts on the two sides of a wall sit in a minimum of T although the roadmap goes round.
The trainer's Bellman term (``pc_drake.training.losses.bellman_loss``) fits T(i, g) at roadmap
nodes to the one-hop backup over the node's checked edges, with the field's own T(j, g) as the
target (stop-gradient): value iteration with the network as the table, as in NTRL's
temporal-difference training (arXiv 2505.05691), on the roadmap's edges instead of learned moves.
The goals are nodes of the same component, half of them among the node's nearest nodes, where the
pairs across a wall are.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pc_drake.data.roadmap import Roadmap
from pc_drake.settings import COUNT, FRACTION, check_fields

__all__ = ["BellmanConfig", "BellmanGraph", "bellman_graph"]


@dataclass
class BellmanConfig:
    """How the Bellman term's states are drawn from the roadmap."""

    max_edges: int = 16
    """Edges per node in the backup (the cheapest ones; a min over fewer moves bounds the full one
    from above)."""
    near_goals: int = 48
    """Nearest nodes (same component) that the near goals are drawn from."""
    near_share: float = 0.5
    """Share of the goals drawn among the near nodes (the rest: uniform over the node's component).
    The draws come from the trainer's generator (``TrainConfig.seed``)."""
    def __post_init__(self) -> None:
        check_fields(self, {"max_edges": COUNT, "near_goals": COUNT, "near_share": FRACTION}, "bellman.")


@dataclass(kw_only=True)
class BellmanGraph:
    """Nodes ``x (N, dof)`` (normalized, float32); per node its ``K`` cheapest checked edges as
    ``neighbors (N, K)`` int64 (padded with the node itself) and ``cost (N, K)`` float32 (padded with
    inf); ``near (N, M)`` int64 nearest nodes of the same component (padded with the node itself);
    ``component (N,)`` int64; ``states (S,)`` the nodes that have an edge and another node in their
    component (where a backup means something)."""

    x: np.ndarray
    neighbors: np.ndarray
    cost: np.ndarray
    near: np.ndarray
    component: np.ndarray
    states: np.ndarray

    def __len__(self) -> int:
        return len(self.states)

    def backup(self, time_to_goal: np.ndarray, nodes: np.ndarray) -> np.ndarray:
        """The one-hop backup ``min_j c_ij + time_to_goal[j]`` for ``nodes`` from a table of times
        to one goal ``(N,)``: the slow reference the batched torch term is tested against."""
        return np.min(self.cost[nodes] + time_to_goal[self.neighbors[nodes]], axis=1)


def bellman_graph(roadmap: Roadmap, config: BellmanConfig | None = None) -> BellmanGraph:
    """The roadmap's checked edges as padded per-node tables, and each node's near goals."""
    config = config or BellmanConfig()
    roadmap = roadmap.verified()  # a backup over an edge that may collide would cut through walls
    n, k = len(roadmap), int(config.max_edges)
    graph = roadmap.graph.tocsr()
    neighbors = np.repeat(np.arange(n)[:, None], k, axis=1)
    cost = np.full((n, k), np.inf)
    for i in range(n):
        lo, hi = graph.indptr[i], graph.indptr[i + 1]
        nbr, c = graph.indices[lo:hi], graph.data[lo:hi]
        keep = np.argsort(c, kind="stable")[:k]
        neighbors[i, : len(keep)], cost[i, : len(keep)] = nbr[keep], c[keep]
    comp = np.asarray(roadmap.component, dtype=np.int64)
    m = int(min(config.near_goals, max(1, n - 1)))
    # nearest nodes (more than asked: some lie in other components and are dropped)
    _, nn = roadmap.tree.query(roadmap.x, k=min(n, 4 * m + 1))
    nn = np.asarray(nn, dtype=np.int64).reshape(n, -1)[:, 1:]
    near = np.repeat(np.arange(n)[:, None], m, axis=1)
    for i in range(n):
        same = nn[i][comp[nn[i]] == comp[i]][:m]
        near[i, : len(same)] = same
    sizes = np.bincount(comp)
    states = np.nonzero(np.isfinite(cost[:, 0]) & (sizes[comp] > 1))[0]
    return BellmanGraph(x=roadmap.x.astype(np.float32), neighbors=neighbors, cost=cost.astype(np.float32),
                        near=near, component=comp, states=states.astype(np.int64))
