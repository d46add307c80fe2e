"""The cheapest route (``graph_search.cheapest_route``: A* and Dijkstra with an early stop, from several
sources to several targets) against scipy's Dijkstra over the whole graph."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from pc_drake.planning.graph_search import cheapest_route, edge_cost_scale


def _random_graph(rng, n, m, coords=None):
    """Random undirected edges; weights random, or with ``coords`` their length times 1-10 (a speed
    model's travel times)."""
    a, b = rng.integers(n, size=m), rng.integers(n, size=m)
    keep = a != b
    a, b = a[keep], b[keep]
    key = np.unique(np.minimum(a, b) * n + np.maximum(a, b))
    a, b = key // n, key % n
    if coords is None:
        w = rng.random(len(a)) + 1e-3
    else:
        w = np.linalg.norm(coords[a] - coords[b], axis=1) * rng.uniform(1.0, 10.0, len(a))
    g = coo_matrix((np.r_[w, w], (np.r_[a, b], np.r_[b, a])), shape=(n, n)).tocsr()
    g.sort_indices()
    return g


def _reference(g, sources, source_cost, targets, target_cost):
    """scipy: Dijkstra over the whole graph from each source, the cheapest source-target combination."""
    dist = dijkstra(g, directed=True, indices=sources)
    total = source_cost[:, None] + dist[:, targets] + target_cost[None, :]
    return float(total.min())


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("guided", [False, True])
def test_cheapest_route_costs_what_scipy_finds_and_walks_real_edges(seed, guided):
    rng = np.random.default_rng(seed)
    n = 300
    coords = rng.uniform(-0.5, 0.5, size=(n, 4))
    # sparse graphs (several components, some pairs unreachable) and denser ones; with coordinates the
    # guided search (A*), whose estimate must never exceed the cost left (geometric weights, and random
    # weights unrelated to the coordinates, where the scale comes out small)
    g = _random_graph(rng, n, [250, 400, 1500][seed % 3], coords if seed % 2 else None)
    dense = g.toarray()
    scale = edge_cost_scale(g.indptr, g.indices, g.data, coords) if guided else 0.0
    if guided:
        u, v = np.nonzero(dense)
        ratio = dense[u, v] / np.linalg.norm(coords[u] - coords[v], axis=1)
        assert scale == pytest.approx(ratio.min(), rel=1e-8) and scale <= ratio.min()
        assert scale >= 1.0 - 1e-8 or not seed % 2  # geometric weights: every edge at least its length
    for _ in range(40):
        sources = rng.choice(n, size=rng.integers(1, 6), replace=False)
        targets = rng.choice(n, size=rng.integers(1, 6), replace=False)
        sc, tc = rng.random(len(sources)), rng.random(len(targets))
        chain, total = cheapest_route(g.indptr, g.indices, g.data, sources, sc, targets, tc,
                                      coords if guided else None, scale)
        best = _reference(g, sources, sc, targets, tc)
        if not np.isfinite(best):
            assert len(chain) == 0 and total == np.inf
            continue
        assert total == pytest.approx(best, rel=1e-12)
        assert chain[0] in sources and chain[-1] in targets
        assert all(dense[u, v] > 0 for u, v in zip(chain[:-1], chain[1:]))  # every step an edge
        walked = sc[list(sources).index(chain[0])] + sum(dense[u, v] for u, v in zip(chain[:-1], chain[1:]))
        assert walked + tc[list(targets).index(chain[-1])] == pytest.approx(total, rel=1e-12)


def test_the_estimate_scale_is_the_least_cost_per_length_and_never_above_it():
    coords = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 2.0]])
    g = coo_matrix((np.array([3.0, 3.0, 5.0, 5.0]), (np.array([0, 1, 1, 2]), np.array([1, 0, 2, 1]))),
                   shape=(3, 3)).tocsr()
    scale = edge_cost_scale(g.indptr, g.indices, g.data, coords)
    assert scale == pytest.approx(2.5, rel=1e-8) and scale <= 2.5  # edge 1-2: cost 5 over length 2


def test_a_node_that_is_source_and_target_is_a_route_of_one_node():
    g = _random_graph(np.random.default_rng(0), 20, 40)
    chain, total = cheapest_route(g.indptr, g.indices, g.data, np.array([3, 5]), np.array([0.5, 0.1]),
                                  np.array([5]), np.array([0.2]))
    assert chain.tolist() == [5] and total == pytest.approx(0.3)


@pytest.mark.parametrize("guided", [False, True])
def test_duplicates_free_edges_and_no_targets(guided):
    """Duplicate sources and targets keep their cheapest costs; edges of zero length and cost; no target."""
    coords = np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])  # nodes 0 and 1 coincide
    rows, cols, w = np.array([0, 1, 1, 2, 2, 3]), np.array([1, 0, 2, 1, 3, 2]), np.array([0.0, 0.0, 1.5, 1.5, 2.0, 2.0])
    g = coo_matrix((w, (rows, cols)), shape=(4, 4)).tocsr()
    g.sort_indices()
    scale = edge_cost_scale(g.indptr, g.indices, g.data, coords) if guided else 0.0
    assert not guided or scale == pytest.approx(1.5, rel=1e-8)  # the zero-length edge left out
    chain, total = cheapest_route(g.indptr, g.indices, g.data, np.array([0, 0, 2]), np.array([0.3, 0.1, 5.0]),
                                  np.array([3, 3]), np.array([0.7, 0.2]), coords if guided else None, scale)
    assert chain.tolist() == [0, 1, 2, 3] and total == pytest.approx(0.1 + 0.0 + 1.5 + 2.0 + 0.2)
    chain, total = cheapest_route(g.indptr, g.indices, g.data, np.array([0]), np.array([0.0]),
                                  np.zeros(0, dtype=np.int64), np.zeros(0), coords if guided else None, scale)
    assert len(chain) == 0 and total == np.inf
