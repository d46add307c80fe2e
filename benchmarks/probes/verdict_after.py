"""Probe: ``plan_many``'s cost against the step of the fast fail's early verdict.

    python benchmarks/probes/verdict_after.py [scenes ...] [--after 0 32 64] [--queries 1000] [--rounds 3] [--workers 2]

Per scene: ``plan_many`` of held-out pairs (seed 54321) with the default planner at each
``PlannerConfig.verdict_after`` (0: the verdict only in the replanning), the settings taking turns
``--rounds`` times in one process; the median run's wall time per query, its descent and replanning
thread time per query (the early verdicts count in the replanning), SR, and the pairs whose paths are
identical to the first setting's. An early verdict stops the descents that would fail anyway and costs
a verdict for every query still descending at that step, those that then succeed included.
Output: ``benchmarks/results/verdict_after.md`` and ``.json``.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

os.environ.setdefault("DRAKE_NUM_THREADS", "1")  # before pydrake is imported: one-thread checks

import numpy as np  # noqa: E402
import torch  # noqa: E402

from pc_drake.benchmark.report import write_report  # noqa: E402
from pc_drake.planning import PlannerConfig, TimeFieldPlanner, make_test_pairs  # noqa: E402
from pc_drake.scene import Scene  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
DEFAULT = ["arm4_crafted", "arm6_crafted", "ur5_single_cabinet", "ur5_dual_cabinet"]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="*", default=DEFAULT)
    parser.add_argument("--after", type=int, nargs="+", default=[0, 32, 64])
    parser.add_argument("--queries", type=int, default=1000)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", default="verdict_after")
    args = parser.parse_args()
    torch.set_num_threads(1)
    lines = ["# plan_many against the step of the early verdict", "",
             "| scene | verdict_after | ms a query (median run) | runs | descent | replanning | SR % | "
             "paths identical to the first's |", "|---|---|---|---|---|---|---|---|"]
    rows = []
    for name in args.scenes:
        scene = Scene.load(name)
        pairs = make_test_pairs(scene, args.queries, seed=54321)
        planners = {a: TimeFieldPlanner.load(scene, config=PlannerConfig(workers=args.workers, verdict_after=a))
                    for a in args.after}
        for planner in planners.values():
            planner.plan_many(pairs.q_start[:8], pairs.q_goal[:8])  # compiled, warm
        runs: dict = {a: [] for a in args.after}
        for _ in range(args.rounds):
            for a, planner in planners.items():
                t0 = time.perf_counter()
                results = planner.plan_many(pairs.q_start, pairs.q_goal)
                runs[a].append((time.perf_counter() - t0, results))
        first = None
        for a, tries in runs.items():
            wall, results = sorted(tries, key=lambda t: t[0])[len(tries) // 2]
            n = len(results)
            paths = [r.path for r in results]
            first = first or paths
            same = sum(np.array_equal(p, q) for p, q in zip(paths, first))
            row = {"scene": name, "verdict_after": a, "per_query_ms": 1e3 * wall / n,
                   "runs_ms": [1e3 * t / n for t, _ in tries], "descent_ms": 1e3 * results[0].descent_time_s,
                   "replan_ms": 1e3 * sum(r.replan_time_s for r in results) / n,
                   "sr": float(np.mean([r.success for r in results])), "identical": int(same)}
            rows.append(row)
            lines.append(f"| {name} | {a} | {row['per_query_ms']:.2f} | "
                         f"{' / '.join(f'{x:.2f}' for x in row['runs_ms'])} | {row['descent_ms']:.2f} | "
                         f"{row['replan_ms']:.2f} | {100 * row['sr']:.1f} | {same} of {n} |")
            print(lines[-1], flush=True)
    lines += ["", f"Held-out pairs (seed 54321), {args.workers} worker thread(s), the settings taking turns "
              f"{args.rounds} times in one process; descent and replanning: thread time per query (the early verdicts "
              "count in the replanning). `python benchmarks/probes/verdict_after.py "
              f"{' '.join(args.scenes)} --after {' '.join(map(str, args.after))} --queries {args.queries} "
              f"--rounds {args.rounds} --workers {args.workers}`."]
    write_report(ROOT / "benchmarks" / "results" / args.out, lines, rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
