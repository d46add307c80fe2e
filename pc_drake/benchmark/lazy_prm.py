"""LazyPRM*, implemented here (OMPL 2.0.1's Python bindings do not expose LazyPRMstar).

As in Bohlin & Kavraki's Lazy PRM with PRM*'s connection rule:
- a roadmap of uniform samples of the planning box, each joined to its
  k(n) = ceil(e (1 + 1/d) log n) nearest neighbours (L2 in radians) **without** checking the
  edges; the roadmap is kept and reused by every query of the scene;
- a query joins start and goal to their k nearest milestones, searches the shortest path
  (A*, Euclidean heuristic) over edges not known to collide, then checks only that path's
  unchecked edges (batched exact checks at ``path_resolution``), deletes the colliding ones
  and searches again; edge verdicts are remembered across queries;
- when start and goal are disconnected, the roadmap grows (more samples, k recomputed for
  the new ones) until the time limit.
One difference from OMPL's LazyPRM: milestones are checked in one batch when they are added
(a vertex check is one configuration, cheap in batch), so colliding samples never enter.
"""

from __future__ import annotations

import heapq
import math
import time
from typing import TYPE_CHECKING

import numpy as np
from scipy.spatial import cKDTree

from pc_drake.benchmark.method import MethodOutput

if TYPE_CHECKING:
    from pc_drake.scene.scene import Scene

__all__ = ["LazyPRMStar"]

UNKNOWN, FREE, BLOCKED = 0, 1, 2


class LazyPRMStar:
    def __init__(self, scene: Scene, *, time_limit: float = 5.0, seed: int = 0, initial_samples: int = 2000,
                 grow_samples: int = 1000):
        self.scene, self.time_limit = scene, float(time_limit)
        self.rng = np.random.default_rng(seed)
        self.grow_samples = int(grow_samples)
        self.nodes = np.zeros((0, scene.dof))
        self.adj: list[dict[int, int]] = []  # node -> {neighbour: edge state}
        self.edge_checks = 0
        t0 = time.perf_counter()
        self._grow(int(initial_samples))
        self.info = {"initial_samples": int(initial_samples), "roadmap_build_s": time.perf_counter() - t0}

    # ------------------------------------------------------------- roadmap
    def _k(self, n: int) -> int:
        d = self.scene.dof
        return max(1, int(math.ceil(math.e * (1 + 1 / d) * math.log(max(n, 2)))))

    def _grow(self, count: int) -> None:
        new = self.scene.sample_free(count, self.rng)
        first = len(self.nodes)
        self.nodes = np.concatenate([self.nodes, new])
        self.adj.extend({} for _ in range(len(new)))
        self.tree = cKDTree(self.nodes)
        k = self._k(len(self.nodes))
        _, nbrs = self.tree.query(new, k=min(k + 1, len(self.nodes)))
        for row, i in zip(np.atleast_2d(nbrs), range(first, len(self.nodes))):
            for j in np.atleast_1d(row):
                j = int(j)
                if j != i and j < len(self.nodes):
                    self.adj[i].setdefault(j, UNKNOWN)
                    self.adj[j].setdefault(i, UNKNOWN)

    def _attach(self, q: np.ndarray) -> int:
        """Add a query configuration as a temporary node; returns its index."""
        i = len(self.nodes)
        self.nodes = np.concatenate([self.nodes, q[None]])
        self.adj.append({})
        k = self._k(i)
        _, nbrs = self.tree.query(q, k=min(k, i))
        for j in np.atleast_1d(nbrs):
            j = int(j)
            self.adj[i][j] = UNKNOWN
            self.adj[j][i] = UNKNOWN
        return i

    def _attach_pair(self, q_start, q_goal) -> tuple[int, int]:
        s, g = self._attach(q_start), self._attach(q_goal)
        self.adj[s][g] = UNKNOWN  # the direct segment is a candidate too
        self.adj[g][s] = UNKNOWN
        return s, g

    def _detach(self, i: int) -> None:
        for j in list(self.adj[i]):
            self.adj[j].pop(i, None)
        self.adj.pop()
        self.nodes = self.nodes[:-1]

    # --------------------------------------------------------------- search
    def _astar(self, s: int, g: int) -> list[int] | None:
        nodes = self.nodes
        goal = nodes[g]
        dist = {s: 0.0}
        parent = {s: -1}
        heap = [(float(np.linalg.norm(nodes[s] - goal)), 0.0, s)]
        done = set()
        while heap:
            _, d, u = heapq.heappop(heap)
            if u in done:
                continue
            if u == g:
                path = [u]
                while parent[path[-1]] != -1:
                    path.append(parent[path[-1]])
                return path[::-1]
            done.add(u)
            for v, state in self.adj[u].items():
                if state == BLOCKED or v in done:
                    continue
                nd = d + float(np.linalg.norm(nodes[u] - nodes[v]))
                if nd < dist.get(v, np.inf):
                    dist[v] = nd
                    parent[v] = u
                    heapq.heappush(heap, (nd + float(np.linalg.norm(nodes[v] - goal)), nd, v))
        return None

    def _check_edges(self, edges: list[tuple[int, int]]) -> None:
        if not edges:
            return
        a = self.nodes[[u for u, _ in edges]]
        b = self.nodes[[v for _, v in edges]]
        collides = self.scene.segment_collides(a, b)
        self.edge_checks += len(edges)
        for (u, v), bad in zip(edges, collides):
            state = BLOCKED if bad else FREE
            self.adj[u][v] = state
            self.adj[v][u] = state

    def plan(self, q_start, q_goal) -> MethodOutput:
        t0 = time.perf_counter()
        deadline = t0 + self.time_limit
        q_start, q_goal = np.asarray(q_start, float), np.asarray(q_goal, float)
        s, g = self._attach_pair(q_start, q_goal)
        path_nodes, grown = None, 0
        try:
            while time.perf_counter() < deadline:
                candidate = self._astar(s, g)
                if candidate is None:
                    # grow the roadmap (the query nodes stay attached at the end)
                    for node in (g, s):
                        self._detach(node)
                    self._grow(self.grow_samples)
                    grown += self.grow_samples
                    s, g = self._attach_pair(q_start, q_goal)
                    continue
                edges = list(zip(candidate[:-1], candidate[1:]))
                unchecked = [(u, v) for u, v in edges if self.adj[u][v] == UNKNOWN]
                self._check_edges(unchecked)
                if all(self.adj[u][v] == FREE for u, v in edges):
                    path_nodes = candidate
                    break
            path = self.nodes[path_nodes] if path_nodes is not None else np.zeros((0, self.scene.dof))
        finally:
            for node in (g, s):
                self._detach(node)
        return MethodOutput(path=path, claimed=path_nodes is not None, time_s=time.perf_counter() - t0,
                            info={"roadmap_nodes": len(self.nodes), "grown": grown, "edge_checks": self.edge_checks})
