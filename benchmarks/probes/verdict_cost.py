"""What the fast fail's verdict costs: every attachment checked, or one free segment per component.

``RoadmapRouter.verdict`` says whether a query's start and goal reach a common roadmap component by
free straight segments. Checking every candidate segment (the 16 nearest nodes, then 64) costs every
sample of each free one; ``_reached_components`` checks, per component, its candidates nearest
first until one is free. This probe runs both on the same held-out pairs (seed 54321, the
``plan_many`` set of ``benchmarks/latency.py``), each with a fresh router, asserts that they give
the same verdicts, and reports the time per query and the segments checked.

    python benchmarks/probes/verdict_cost.py ur5_dual_cabinet arm4_crafted --pairs 200
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("DRAKE_NUM_THREADS", "1")


from pc_drake.planning import TimeFieldPlanner, make_test_pairs  # noqa: E402
from pc_drake.planning.roadmap_route import RoadmapRouter  # noqa: E402
from pc_drake.scene import Scene  # noqa: E402


def _full_verdict(router: RoadmapRouter, xs, xg) -> str:
    comp = router.roadmap.component
    reached = [set(comp[router._attachments(x)[0]].tolist()) for x in (xs, xg)]
    return "attach" if not all(reached) else ("same" if reached[0] & reached[1] else "components")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="+")
    parser.add_argument("--pairs", type=int, default=200)
    args = parser.parse_args()
    for name in args.scenes:
        scene = Scene.load(name)
        scene.enable_certificates()
        roadmap = TimeFieldPlanner.load(scene).router.roadmap
        pairs = make_test_pairs(scene, args.pairs, seed=54321)
        xs, xg = scene.to_normalized(pairs.q_start), scene.to_normalized(pairs.q_goal)
        out = {}
        for label, verdict in (("every attachment", _full_verdict), ("per component", RoadmapRouter.verdict)):
            router, checked = RoadmapRouter(scene, roadmap), [0]
            original = scene.paths_free
            scene.paths_free = lambda paths, *a, _f=original, **k: (checked.__setitem__(0, checked[0] + len(paths)),
                                                                     _f(paths, *a, **k))[1]
            t = time.perf_counter()
            got = [verdict(router, a, b) for a, b in zip(xs, xg)]
            wall = time.perf_counter() - t
            del scene.paths_free
            out[label] = got
            counts = {v: got.count(v) for v in ("same", "components", "attach")}
            print(f"{name}: {label}: {1e3 * wall / len(xs):.2f} ms per query, {checked[0] / len(xs):.1f} segments "
                  f"checked per query, verdicts {counts}", flush=True)
        assert out["every attachment"] == out["per component"], "the verdicts differ"
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
