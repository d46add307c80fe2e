"""Probe: the route's lazy attachments against checking every attachment candidate first.

    python benchmarks/probes/lazy_attachments.py [scenes ...] [--queries 200]

Per scene: held-out pairs (seed 54321), each routed by two fresh routers over the shipped roadmap, one
lazy (``RoadmapRouter.route``) and one whose attachments were all checked first (``_attachments`` of both
ends, as the route did before). Counts the routes that agree (the same path bit for bit, or both None with
the same ``last_failure``) and the segments each asked the exact check about. Decided: the route checks
its attachments lazily. Prints only.
"""

from __future__ import annotations

import argparse
import os

os.environ.setdefault("DRAKE_NUM_THREADS", "1")  # before pydrake is imported: one-thread checks

import numpy as np  # noqa: E402

from pc_drake.planning import TimeFieldPlanner, make_test_pairs  # noqa: E402
from pc_drake.planning.roadmap_route import RoadmapRouter  # noqa: E402
from pc_drake.scene import Scene  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="*", default=["arm6_crafted", "ur5_dual_cabinet", "se2_house_piano"])
    parser.add_argument("--queries", type=int, default=200)
    args = parser.parse_args()
    for name in args.scenes:
        scene = Scene.load(name)
        pairs = make_test_pairs(scene, args.queries, seed=54321)
        roadmap = TimeFieldPlanner.load(scene).router.roadmap
        xs, xg = scene.to_normalized(pairs.q_start), scene.to_normalized(pairs.q_goal)
        original = scene.paths_free
        asked = {"lazy": 0, "checked first": 0}

        def counting(label):
            def paths_free(paths, *a, **k):
                asked[label] += len(paths)
                return original(paths, *a, **k)
            return paths_free

        agree = routed = 0
        for a, b in zip(xs, xg):
            lazy, eager = RoadmapRouter(scene, roadmap), RoadmapRouter(scene, roadmap)
            scene.paths_free = counting("lazy")
            got = lazy.route(a, b)
            scene.paths_free = counting("checked first")
            eager._attachments(a), eager._attachments(b)
            want = eager.route(a, b)
            scene.paths_free = original
            same = lazy.last_failure == eager.last_failure and (
                (got is None and want is None) or (got is not None and want is not None and np.array_equal(got, want)))
            agree += int(same)
            routed += int(want is not None)
        print(f"{name}: {agree} of {args.queries} routes agree ({routed} routed); segments checked: lazy "
              f"{asked['lazy']}, checked first {asked['checked first']} ({asked['lazy'] / max(1, asked['checked first']):.2f}x)",
              flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
