"""Probe: the roadmap route's search, A* (``graph_search.cheapest_route``) against scipy's Dijkstra over
the whole graph with the start as one more row (the search it replaced), on the searches of a ``plan_many``.

    python benchmarks/probes/route_search.py [scenes ...] [--queries 300]

Per scene: ``plan_many`` of the held-out pairs (seed 54321) with the default planner records each route
search's arguments; then each search runs again with A*, with the same search unguided (Dijkstra with the
early stop) and with scipy, one after the other: the median ms of each, how many chains are the same as
scipy's and the largest relative difference of the route costs. Prints only. Decided: the route searches
with A* (the same chains; a routed query's search several times cheaper where the estimate is good).
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("DRAKE_NUM_THREADS", "1")  # before pydrake is imported: one-thread checks

import numpy as np  # noqa: E402
import torch  # noqa: E402
from scipy.sparse import csr_matrix  # noqa: E402
from scipy.sparse.csgraph import dijkstra  # noqa: E402

from pc_drake.planning import PlannerConfig, TimeFieldPlanner, make_test_pairs  # noqa: E402
from pc_drake.planning import roadmap_route  # noqa: E402
from pc_drake.planning.graph_search import cheapest_route  # noqa: E402
from pc_drake.scene import Scene  # noqa: E402


def scipy_route(graph, ns, cs, ng, cg) -> tuple[list[int] | None, float]:
    """The cheapest chain by scipy's Dijkstra from a virtual start row joined to ``ns`` at ``cs``."""
    n = graph.shape[0]
    g = csr_matrix((np.r_[graph.data, cs], np.r_[graph.indices, ns], np.r_[graph.indptr, graph.nnz + len(ns)]),
                   shape=(n + 1, n + 1))
    dist, pred = dijkstra(g, directed=True, indices=n, return_predecessors=True)
    total = dist[ng] + cg
    best = int(np.argmin(total))
    if not np.isfinite(total[best]):
        return None, np.inf
    chain = [int(ng[best])]
    while pred[chain[-1]] != n:
        chain.append(int(pred[chain[-1]]))
    return chain[::-1], float(total[best])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="*", default=["arm6_crafted", "ur5_dual_cabinet", "se2_house_piano"])
    parser.add_argument("--queries", type=int, default=300)
    args = parser.parse_args()
    torch.set_num_threads(1)
    for name in args.scenes:
        scene = Scene.load(name)
        planner = TimeFieldPlanner.load(scene, config=PlannerConfig(workers=1))
        calls = []
        search = roadmap_route.cheapest_route

        def record(*a, search=search):
            calls.append(a)
            return search(*a)

        roadmap_route.cheapest_route = record
        try:
            pairs = make_test_pairs(scene, args.queries, seed=54321)
            planner.plan_many(pairs.q_start, pairs.q_goal)
        finally:
            roadmap_route.cheapest_route = search
        graph = planner.router._graph
        times = {"A*": [], "Dijkstra, early stop": [], "scipy": []}
        same, worst = 0, 0.0
        for indptr, indices, data, ns, cs, ng, cg, coords, scale in calls:
            t = time.perf_counter()
            chain, total = cheapest_route(indptr, indices, data, ns, cs, ng, cg, coords, scale)
            times["A*"].append(time.perf_counter() - t)
            t = time.perf_counter()
            cheapest_route(indptr, indices, data, ns, cs, ng, cg)
            times["Dijkstra, early stop"].append(time.perf_counter() - t)
            t = time.perf_counter()
            ref, ref_total = scipy_route(graph, ns, cs, ng, cg)
            times["scipy"].append(time.perf_counter() - t)
            same += int((ref or []) == chain.tolist())
            if np.isfinite(ref_total):
                worst = max(worst, abs(total - ref_total) / ref_total)
        print(f"{name}: {len(calls)} route searches of {args.queries} queries; chains the same as scipy's: {same}; "
              f"largest relative cost difference {worst:.1e}")
        for label, t in times.items():
            print(f"  {label}: median {1e3 * np.median(t):.2f} ms, mean {1e3 * np.mean(t):.2f} ms")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
