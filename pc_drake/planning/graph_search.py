"""The cheapest route over a graph in CSR form, from several sources to several targets.

A* search with a cost at each source (the segment that joins the query's start to that node) and a
cost after each target (the goal's segment), stopped as soon as no cheaper route can be found. With
node coordinates, the estimate of the cost left at a node is ``scale`` times its straight-line
distance to the nearest target plus that target's cost, where ``scale`` is at most any edge's cost
over its length (``edge_cost_scale``): never more than the true cost and consistent along every edge,
so the first route found is a cheapest one and each node is settled once, and a route between nearby
nodes settles a small part of the graph. Without coordinates it is Dijkstra's algorithm with the same
early stop. The roadmap tier (``roadmap_route.RoadmapRouter``) asks it once per query; scipy's
``dijkstra`` over the whole graph (the slow, independent reference in the tests) gives the same route
cost.
"""

from __future__ import annotations

import numpy as np

from pc_drake.scene.jit import njit

__all__ = ["cheapest_route", "edge_cost_scale"]

_SAFETY = 1.0 - 1e-9
"""The estimate's scale is shrunk by this factor: rounding never makes it exceed an edge's cost."""


def edge_cost_scale(indptr: np.ndarray, indices: np.ndarray, weights: np.ndarray, coords: np.ndarray) -> float:
    """The largest ``scale`` with ``weight >= scale * |coords[u] - coords[v]|`` on every edge (0 when an
    edge of positive length costs nothing), shrunk by a rounding margin: the A* estimate's factor."""
    rows = np.repeat(np.arange(len(indptr) - 1), np.diff(indptr))
    length = np.linalg.norm(coords[rows] - coords[indices], axis=1)
    long = length > 0
    if not long.any():
        return 0.0
    return max(0.0, float(np.min(weights[long] / length[long]))) * _SAFETY


def cheapest_route(indptr: np.ndarray, indices: np.ndarray, weights: np.ndarray, sources: np.ndarray,
                   source_cost: np.ndarray, targets: np.ndarray, target_cost: np.ndarray,
                   coords: np.ndarray | None = None, scale: float = 0.0) -> tuple[np.ndarray, float]:
    """The nodes of the cheapest route from any of ``sources`` (entered at ``source_cost``) to any of
    ``targets`` (left at ``target_cost``) over the directed CSR graph ``(indptr, indices, weights)``
    (non-negative weights), and its total cost; an empty array and ``inf`` when no target is reachable.
    ``coords`` ``(n, d)`` and ``scale`` (``edge_cost_scale``) guide the search (A*); without them it
    is Dijkstra's."""
    n = len(indptr) - 1
    if coords is None or scale <= 0.0:
        coords, scale = np.zeros((0, 1)), 0.0
    chain, total = _cheapest_route(np.asarray(indptr, np.int64), np.asarray(indices, np.int64),
                                   np.asarray(weights, np.float64), n, np.asarray(sources, np.int64),
                                   np.asarray(source_cost, np.float64), np.asarray(targets, np.int64),
                                   np.asarray(target_cost, np.float64), np.ascontiguousarray(coords, np.float64),
                                   float(scale))
    return chain, float(total)


@njit
def _push(heap_d, heap_n, size, d, node):
    i = size
    heap_d[i], heap_n[i] = d, node
    while i > 0:
        parent = (i - 1) // 2
        if heap_d[parent] <= heap_d[i]:
            break
        heap_d[parent], heap_d[i] = heap_d[i], heap_d[parent]
        heap_n[parent], heap_n[i] = heap_n[i], heap_n[parent]
        i = parent
    return size + 1


@njit
def _pop(heap_d, heap_n, size):
    d, node = heap_d[0], heap_n[0]
    size -= 1
    heap_d[0], heap_n[0] = heap_d[size], heap_n[size]
    i = 0
    while True:
        left, small = 2 * i + 1, i
        if left < size and heap_d[left] < heap_d[small]:
            small = left
        if left + 1 < size and heap_d[left + 1] < heap_d[small]:
            small = left + 1
        if small == i:
            break
        heap_d[small], heap_d[i] = heap_d[i], heap_d[small]
        heap_n[small], heap_n[i] = heap_n[i], heap_n[small]
        i = small
    return d, node, size


@njit
def _estimate(v, coords, scale, targets, target_cost):
    """``scale`` times the distance from node ``v`` to the nearest target, plus that target's cost."""
    best = np.inf
    for k in range(len(targets)):
        t = targets[k]
        sq = 0.0
        for j in range(coords.shape[1]):
            diff = coords[v, j] - coords[t, j]
            sq += diff * diff
        best = min(best, scale * np.sqrt(sq) + target_cost[k])
    return best


@njit
def _cheapest_route(indptr, indices, weights, n, sources, source_cost, targets, target_cost, coords, scale):
    guided = scale > 0.0
    dist = np.full(n, np.inf)
    pred = np.full(n, -1, dtype=np.int64)
    done = np.zeros(n, dtype=np.bool_)
    leave = np.full(n, np.inf)
    for k in range(len(targets)):
        leave[targets[k]] = min(leave[targets[k]], target_cost[k])
    h = np.full(n, -1.0)  # the estimate, computed when a node is first reached (-1: not yet)
    cap = len(indices) + len(sources) + 1  # every push follows a relaxation (lazy deletion)
    heap_d, heap_n = np.empty(cap), np.empty(cap, dtype=np.int64)
    size = 0
    for k in range(len(sources)):
        s = sources[k]
        if source_cost[k] < dist[s]:
            dist[s], pred[s] = source_cost[k], -1
            if h[s] < 0.0:
                h[s] = _estimate(s, coords, scale, targets, target_cost) if guided else 0.0
            size = _push(heap_d, heap_n, size, source_cost[k] + h[s], s)
    best, best_node = np.inf, -1
    while size > 0:
        f, u, size = _pop(heap_d, heap_n, size)
        if done[u] or f > dist[u] + h[u]:
            continue  # settled already, or an entry of an older, larger distance
        if f >= best:  # every route not found yet costs at least f (the estimate is never too high)
            break
        done[u] = True
        if dist[u] + leave[u] < best:
            best, best_node = dist[u] + leave[u], u
        for e in range(indptr[u], indptr[u + 1]):
            v = indices[e]
            nd = dist[u] + weights[e]
            if not done[v] and nd < dist[v]:  # (a settled node is final; rounding must not reopen it)
                dist[v], pred[v] = nd, u
                if h[v] < 0.0:
                    h[v] = _estimate(v, coords, scale, targets, target_cost) if guided else 0.0
                size = _push(heap_d, heap_n, size, nd + h[v], v)
    if best_node < 0:
        return np.zeros(0, dtype=np.int64), np.inf
    count, u = 0, best_node
    while u >= 0:
        count += 1
        u = pred[u]
    chain = np.empty(count, dtype=np.int64)
    u = best_node
    for i in range(count - 1, -1, -1):
        chain[i] = u
        u = pred[u]
    return chain, best
