"""What the fast fail's verdict costs: every attachment checked, or one free segment per component.

``RoadmapRouter.verdict`` says whether a query's start and goal reach a common roadmap component by
free straight segments. Checking every candidate segment (the 16 nearest nodes, then 64) costs every
sample of each free one; ``_reached_components`` checks, per component, its candidates nearest
first until one is free. This probe runs both on the same held-out pairs (seed 54321, the
``plan_many`` set of ``benchmarks/latency.py``), each with a fresh router, asserts that they give
the same verdicts, and reports the time per query and the segments checked.

With ``--plan-many N`` it also plans the first N of those pairs with ``plan_many`` (the default
planner), once with each verdict, twice in alternation, and reports the cost per query.

    python benchmarks/probes/verdict_cost.py ur5_dual_cabinet arm4_crafted --pairs 200 [--plan-many 300]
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
    parser.add_argument("--plan-many", type=int, default=0, help="also plan_many this many pairs with each verdict")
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
        if args.plan_many:
            _plan_many(scene, args.plan_many)
    return 0


def _plan_many(scene, n: int) -> None:
    """``plan_many`` of n held-out pairs with each verdict, in alternation (twice each)."""
    import torch

    torch.set_num_threads(1)
    pairs = make_test_pairs(scene, n, seed=54321)
    lazy = RoadmapRouter.verdict
    try:
        for _ in range(2):
            for label, verdict in (("per component", lazy), ("every attachment", _full_verdict)):
                RoadmapRouter.verdict = verdict
                planner = TimeFieldPlanner.load(scene)
                planner.plan_many(pairs.q_start[:8], pairs.q_goal[:8])  # warm-up
                t = time.perf_counter()
                results = planner.plan_many(pairs.q_start, pairs.q_goal)
                wall = time.perf_counter() - t
                sr = sum(r.success for r in results) / n
                print(f"{scene.name}: plan_many of {n} with the verdict {label}: {1e3 * wall / n:.2f} ms per query, "
                      f"SR {100 * sr:.1f} %", flush=True)
    finally:
        RoadmapRouter.verdict = lazy


if __name__ == "__main__":
    raise SystemExit(main())
