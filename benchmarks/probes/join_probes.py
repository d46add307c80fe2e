"""Do the straight joins' quarter-point probes pay, and do they change any path?

With ``straight_joins`` the descent tries, every ``join_every`` steps, to join its two branches by a
straight segment that the certificates prove free. ``planner.JOIN_PROBES`` has the certificates try
the join's quarter points first (all active branch pairs in one call) and walk only the joins whose
points they prove. This probe plans the benchmark's first N held-out pairs (seed 12345) one at a time
with the default planner, with and without the probes, the two taking the queries in turn (the order
alternating), and reports the median and mean query time and whether every result is identical.

    python benchmarks/probes/join_probes.py ur5_dual_cabinet arm6_crafted --pairs 100
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("DRAKE_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import torch  # noqa: E402

import pc_drake.planning.planner as planner_module  # noqa: E402
from pc_drake.planning import TimeFieldPlanner, make_test_pairs  # noqa: E402
from pc_drake.scene import Scene  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="+")
    parser.add_argument("--pairs", type=int, default=100)
    args = parser.parse_args()
    torch.set_num_threads(1)
    probes = {"probes": planner_module.JOIN_PROBES, "walk every join": ()}
    for name in args.scenes:
        scene = Scene.load(name)
        pairs = make_test_pairs(scene, args.pairs, seed=12345)
        planner = TimeFieldPlanner.load(scene)
        planner.plan(pairs.q_start[0], pairs.q_goal[0])  # warm-up
        times = {k: [] for k in probes}
        results = {k: [] for k in probes}
        for i in range(args.pairs):
            for label in (list(probes) if i % 2 == 0 else list(probes)[::-1]):
                planner_module.JOIN_PROBES = probes[label]
                t = time.perf_counter()
                results[label].append(planner.plan(pairs.q_start[i], pairs.q_goal[i]))
                times[label].append(time.perf_counter() - t)
        planner_module.JOIN_PROBES = probes["probes"]
        a, b = results.values()
        same = sum(x.success == y.success and x.stage == y.stage and np.array_equal(x.path, y.path) for x, y in zip(a, b))
        for label, t in times.items():
            print(f"{name}: {label}: median {1e3 * np.median(t):.2f} ms, mean {1e3 * np.mean(t):.2f} ms, "
                  f"SR {100 * np.mean([r.success for r in results[label]]):.0f} %", flush=True)
        print(f"{name}: identical results {same} of {args.pairs}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
