"""Probe: the replanning rounds' legs (start to candidate, candidate to goal) with the straight join
tried before their first descent step (``TimeFieldPlanner._descend_legs``, the default) or only after
the first ``join_every`` steps, on the same ``plan_many`` batch, side by side.

    python benchmarks/probes/replan_legs.py [scenes ...] [--queries 1000] [--rounds 2]

Per scene: ``plan_many`` of the held-out pairs (seed 54321) with the default planner, the two sides
taking turns ``--rounds`` times (the order alternating); ms per query amortized in each run, SR, the
mean length of the successes, the successes by stage, and the replanned successes that the dense exact
check rejects (must be 0). Output: ``benchmarks/results/replan_legs.md``.
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("DRAKE_NUM_THREADS", "1")  # before pydrake is imported: one-thread checks

import numpy as np  # noqa: E402
import torch  # noqa: E402

from pc_drake.planning import PlannerConfig, TimeFieldPlanner, make_test_pairs  # noqa: E402
from pc_drake.provenance import git_commit  # noqa: E402
from pc_drake.scene import Scene  # noqa: E402

DEFAULT = ["arm4_crafted", "ur5_single_cabinet", "ur5_dual_cabinet"]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="*", default=DEFAULT)
    parser.add_argument("--queries", type=int, default=1000)
    parser.add_argument("--rounds", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(1)
    print(f"`python benchmarks/probes/replan_legs.py` ({time.strftime('%Y-%m-%d %H:%M')}, commit {git_commit()}, "
          f"one thread; plan_many of {args.queries} held-out pairs per scene, seed 54321, {args.rounds} rounds)\n")
    print("| scene | legs' straight join | ms per query (each run) | SR % | mean length | successes by stage | "
          "false successes |\n|---|---|---|---|---|---|---|")
    for name in args.scenes:
        scene = Scene.load(name)
        pairs = make_test_pairs(scene, args.queries, seed=54321)
        planner = TimeFieldPlanner.load(scene, config=PlannerConfig())
        planner.plan_many(pairs.q_start[:8], pairs.q_goal[:8])  # warm-up
        sides = {"before the first step": planner._descend_legs, "after join_every steps": planner._descend}
        runs = {label: [] for label in sides}
        last = {}
        for r in range(args.rounds):
            for label in (list(sides) if r % 2 == 0 else list(sides)[::-1]):
                planner.replanner.descend = sides[label]
                t0 = time.perf_counter()
                results = planner.plan_many(pairs.q_start, pairs.q_goal)
                runs[label].append(1e3 * (time.perf_counter() - t0) / len(results))
                last[label] = results
        planner.replanner.descend = planner._descend_legs
        for label, results in last.items():
            ok = [res for res in results if res.success]
            stages: dict = {}
            for res in ok:
                stages[res.stage] = stages.get(res.stage, 0) + 1
            false = sum(int(not scene.check_path(res.path, exact=True).free) for res in ok if res.replanned)
            print(f"| {name} | {label} | {' / '.join(f'{t:.2f}' for t in runs[label])} | "
                  f"{100 * len(ok) / len(results):.1f} | {np.mean([res.length for res in ok]):.3f} | "
                  f"{', '.join(f'{k} {v}' for k, v in sorted(stages.items()))} | {false} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
