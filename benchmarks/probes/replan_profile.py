"""Probe: where ``plan_many``'s replanning time goes, per outcome and inside the roadmap route.

    python benchmarks/probes/replan_profile.py [scenes ...] [--queries 1000]

Per scene: ``plan_many`` of the held-out pairs (seed 54321) with the default planner under cProfile,
one thread; the replanned queries grouped by outcome (their stage, or why they failed) with their
count and mean replanning time, and the cumulative seconds of the route's parts (attachments,
Dijkstra, the greedy shortcut, the partial shortcuts) and of the adaptive rounds' candidate descents.
cProfile slows the Python parts; the shares are what it is for. Prints only.
"""

from __future__ import annotations

import argparse
import cProfile
import collections
import os
import pstats
import time

os.environ.setdefault("DRAKE_NUM_THREADS", "1")  # before pydrake is imported: one-thread checks

import numpy as np  # noqa: E402
import torch  # noqa: E402

from pc_drake.planning import PlannerConfig, TimeFieldPlanner, make_test_pairs  # noqa: E402
from pc_drake.scene import Scene  # noqa: E402

PARTS = {"route (its own steps)": "roadmap_route.py:route_steps", "attachment checks": "_check_candidates",
         "A* search": "_route_chain", "greedy shortcut (its own steps)": "shorten_steps",
         "partial shortcuts (their own steps)": "shortcut.py:partial_shortcut_steps",
         "checks shared by the queries replanned side by side": "lockstep.py:_verdicts",
         "adaptive round candidates": "_through_candidates", "fast-fail verdicts": "verdict"}
"""The parts timed (``file:function`` or ``function``). The route and its shortcuts are routines
(``lockstep``): their cumulative times leave out the checks they request, which run in ``_verdicts``."""


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="*", default=["arm4_crafted"])
    parser.add_argument("--queries", type=int, default=1000)
    args = parser.parse_args()
    torch.set_num_threads(1)
    for name in args.scenes:
        scene = Scene.load(name)
        pairs = make_test_pairs(scene, args.queries, seed=54321)
        planner = TimeFieldPlanner.load(scene, config=PlannerConfig())
        planner.plan_many(pairs.q_start[:8], pairs.q_goal[:8])  # compiled and warm
        planner = TimeFieldPlanner.load(scene, config=PlannerConfig())
        profile = cProfile.Profile()
        t0 = time.perf_counter()
        profile.enable()
        results = planner.plan_many(pairs.q_start, pairs.q_goal)
        profile.disable()
        wall = time.perf_counter() - t0
        r0 = results[0]
        print(f"\n{name}: {args.queries} queries, {1e3 * wall / args.queries:.2f} ms a query under cProfile "
              f"(descent {1e3 * r0.descent_time_s:.2f}, checks {1e3 * r0.check_time_s:.2f}, replanning "
              f"{1e3 * sum(r.replan_time_s for r in results) / args.queries:.2f})")
        groups = collections.defaultdict(list)
        for r in results:
            if r.replanned:
                groups[r.stage or f"failed: {r.failure.value}"].append(r.replan_time_s)
        for key, times in sorted(groups.items(), key=lambda kv: -sum(kv[1])):
            print(f"  {key}: {len(times)} queries, {sum(times):.2f} s, {1e3 * np.mean(times):.1f} ms each")
        stats = pstats.Stats(profile).stats
        for part, pattern in PARTS.items():
            file_fn = pattern.split(":")
            hits = [(v[3], v[1]) for (f, _, fn), v in stats.items()
                    if fn == file_fn[-1] and (len(file_fn) == 1 or f.endswith(file_fn[0]))]
            if hits:
                print(f"  {part}: {sum(h[0] for h in hits):.2f} s cumulative in {sum(h[1] for h in hits)} calls")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
