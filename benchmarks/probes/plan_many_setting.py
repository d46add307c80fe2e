"""Probe: ``plan_many``'s cost against the value of one integer ``PlannerConfig`` setting.

    python benchmarks/probes/plan_many_setting.py SETTING [scenes ...] [--values 1 8] [--queries 1000]
        [--rounds 3] [--workers 2] [--out NAME]

Per scene: ``plan_many`` of held-out pairs (seed 54321) with the default planner at each value of
``SETTING``, the values taking turns ``--rounds`` times in one process; the median run's wall time per
query, its descent and replanning thread time per query (the early verdicts count in the
replanning), SR, and the pairs whose paths are identical to the first value's. Output:
``benchmarks/results/<NAME>.md`` and ``.json`` (NAME: the setting's name unless ``--out``).

Decisions made with it: ``verdict_after`` (``verdict_after.py``) and ``replan_batch``: 8 (`--values 1 8 32`, the
failed queries' roadmap routes replanned side by side with their shortcut checks in shared calls;
``benchmarks/results/replan_batch.md``).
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


def parser_for(setting: str | None, default_values: list[int], *aliases: str) -> argparse.ArgumentParser:
    """The probe's arguments (``setting`` None: the setting is the first argument; ``aliases``: other
    names of ``--values``)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    if setting is None:
        parser.add_argument("setting", help="an integer PlannerConfig field, e.g. replan_batch")
    parser.add_argument("scenes", nargs="*", default=DEFAULT)
    parser.add_argument("--values", *aliases, dest="values", type=int, nargs="+", default=default_values)
    parser.add_argument("--queries", type=int, default=1000)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", default=None)
    return parser


def probe(setting: str, args: argparse.Namespace, command: str) -> int:
    """Run the probe for ``setting`` with parsed ``args``; ``command``: how to repeat it (for the report)."""
    if setting not in PlannerConfig.__dataclass_fields__:
        raise SystemExit(f"error: {setting!r} is not a PlannerConfig setting")
    torch.set_num_threads(1)
    lines = [f"# plan_many against {setting}", "",
             f"| scene | {setting} | ms a query (median run) | runs | descent | replanning | SR % | "
             "paths identical to the first's |", "|---|---|---|---|---|---|---|---|"]
    rows = []
    for name in args.scenes:
        scene = Scene.load(name)
        pairs = make_test_pairs(scene, args.queries, seed=54321)
        planners = {v: TimeFieldPlanner.load(scene, config=PlannerConfig(workers=args.workers, **{setting: v}))
                    for v in args.values}
        for planner in planners.values():
            planner.plan_many(pairs.q_start[:8], pairs.q_goal[:8])  # compiled, warm
        runs: dict = {v: [] for v in args.values}
        for _ in range(args.rounds):
            for v, planner in planners.items():
                t0 = time.perf_counter()
                results = planner.plan_many(pairs.q_start, pairs.q_goal)
                runs[v].append((time.perf_counter() - t0, results))
        first = None
        for v, tries in runs.items():
            wall, results = sorted(tries, key=lambda t: t[0])[len(tries) // 2]
            n = len(results)
            paths = [r.path for r in results]
            first = first or paths
            same = sum(np.array_equal(p, q) for p, q in zip(paths, first))
            row = {"scene": name, setting: v, "per_query_ms": 1e3 * wall / n,
                   "runs_ms": [1e3 * t / n for t, _ in tries], "descent_ms": 1e3 * results[0].descent_time_s,
                   "replan_ms": 1e3 * sum(r.replan_time_s for r in results) / n,
                   "sr": float(np.mean([r.success for r in results])), "identical": int(same)}
            rows.append(row)
            lines.append(f"| {name} | {v} | {row['per_query_ms']:.2f} | "
                         f"{' / '.join(f'{x:.2f}' for x in row['runs_ms'])} | {row['descent_ms']:.2f} | "
                         f"{row['replan_ms']:.2f} | {100 * row['sr']:.1f} | {same} of {n} |")
            print(lines[-1], flush=True)
    lines += ["", f"Held-out pairs (seed 54321), {args.workers} worker thread(s), the values taking turns "
              f"{args.rounds} times in one process; descent and replanning: thread time per query (the early verdicts "
              f"count in the replanning). `{command} {' '.join(args.scenes)} --values {' '.join(map(str, args.values))} "
              f"--queries {args.queries} --rounds {args.rounds} --workers {args.workers}`."]
    write_report(ROOT / "benchmarks" / "results" / (args.out or setting), lines, rows)
    return 0


def main() -> int:
    args = parser_for(None, [1, 8]).parse_args()
    return probe(args.setting, args, f"python benchmarks/probes/plan_many_setting.py {args.setting}")


if __name__ == "__main__":
    raise SystemExit(main())
