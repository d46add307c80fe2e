"""Probe: the planner with a budgeted roadmap (edges left unchecked, checked by the planner when a
route first uses them) against the same roadmap completed (``complete_roadmap``: every edge checked,
the colliding ones dropped), on the same ``plan_many`` batch, side by side in one process.

    git show 1a236e9:models/ur5_dual_cabinet/roadmap.npz > runs/ur5_dual_budgeted.npz
    python benchmarks/probes/checked_roadmap.py ur5_dual_cabinet runs/ur5_dual_budgeted.npz [--queries 1000] [--rounds 2]

(``1a236e9`` shipped ur5_dual's roadmap built with ``--minutes 6``: 25,022 of 79,721 edges unchecked.)
The completion runs first and is timed; then ``plan_many`` of the held-out pairs (seed 54321) with
the default planner on each roadmap, taking turns ``--rounds`` times (the order alternating): ms per
query amortized, SR, the failures by reason, and the replanned successes that the dense exact check
rejects (must be 0). Output: ``benchmarks/results/checked_roadmap.md``.
"""

from __future__ import annotations

import argparse
import os
import time
from collections import Counter

os.environ.setdefault("DRAKE_NUM_THREADS", "1")  # before pydrake is imported: one-thread checks

import numpy as np  # noqa: E402
import torch  # noqa: E402

from pc_drake.data.roadmap import complete_roadmap, load_roadmap  # noqa: E402
from pc_drake.planning import PlannerConfig, TimeFieldPlanner, make_test_pairs  # noqa: E402
from pc_drake.provenance import git_commit  # noqa: E402
from pc_drake.scene import Scene  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scene")
    parser.add_argument("roadmap", help="a budgeted roadmap file of the scene")
    parser.add_argument("--queries", type=int, default=1000)
    parser.add_argument("--rounds", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(1)
    scene = Scene.load(args.scene)
    budgeted = load_roadmap(args.roadmap, scene)
    t0 = time.perf_counter()
    checked = complete_roadmap(scene, budgeted, progress=False)
    completion = time.perf_counter() - t0
    print(f"`python benchmarks/probes/checked_roadmap.py {args.scene} ROADMAP` ({time.strftime('%Y-%m-%d %H:%M')}, "
          f"commit {git_commit()}, one thread; plan_many of {args.queries} held-out pairs, seed 54321, "
          f"{args.rounds} rounds)\n")
    print(f"Budgeted roadmap: {len(budgeted)} nodes, {budgeted.info['edges']:,} edges, "
          f"{budgeted.info['unchecked_edges']:,} unchecked, {budgeted.info['components']} components. Completed in "
          f"{completion:.1f} s: {checked.info['edges']:,} edges, {checked.info['components']} components.\n")
    print("| roadmap | ms per query (each run) | SR % | successes by stage | failures by reason | false successes |\n"
          "|---|---|---|---|---|---|")
    pairs = make_test_pairs(scene, args.queries, seed=54321)
    planners = {label: TimeFieldPlanner.load(scene, config=PlannerConfig(), roadmap=rm)
                for label, rm in (("budgeted", budgeted), ("checked", checked))}
    for planner in planners.values():
        planner.plan_many(pairs.q_start[:8], pairs.q_goal[:8])  # warm-up
    runs = {label: [] for label in planners}
    last = {}
    for r in range(args.rounds):
        for label in (list(planners) if r % 2 == 0 else list(planners)[::-1]):
            t = time.perf_counter()
            last[label] = planners[label].plan_many(pairs.q_start, pairs.q_goal)
            runs[label].append(1e3 * (time.perf_counter() - t) / args.queries)
    for label, results in last.items():
        ok = [res for res in results if res.success]
        stages = Counter(res.stage for res in ok)
        reasons = Counter(res.failure.name for res in results if not res.success)
        false = sum(int(not scene.check_path(res.path, exact=True).free) for res in ok if res.replanned)
        print(f"| {label} | {' / '.join(f'{t:.2f}' for t in runs[label])} | {100 * len(ok) / len(results):.1f} | "
              f"{', '.join(f'{k} {v}' for k, v in sorted(stages.items()))} | "
              f"{', '.join(f'{k} {v}' for k, v in reasons.most_common())} | {false} |", flush=True)
    print(f"\nMedian ms per query: budgeted {np.median(runs['budgeted']):.2f}, checked {np.median(runs['checked']):.2f}.")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
