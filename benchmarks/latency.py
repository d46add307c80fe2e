"""Single-query planning latency, torch vs the NumPy fast path (``PlannerConfig.backend``):
median and p95 of the whole query (descent + exact path check) and of the descent alone, one
query at a time, plain descent (no adaptive replanning), same pairs for both backends.

    python benchmarks/latency.py [scenes ...] [--queries 100] [--threads 1]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch

from pc_drake.planning import PlannerConfig, TimeFieldPlanner, make_test_pairs
from pc_drake.benchmark.report import write_report
from pc_drake.scene import Scene, list_scenes
from pc_drake.provenance import git_commit, machine_info

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="*")
    parser.add_argument("--queries", type=int, default=100)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "latency"))
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    rows = []
    for name in args.scenes or list_scenes("manipulator"):
        scene = Scene.load(name)
        pairs = make_test_pairs(scene, args.queries, seed=12345)
        row = {"scene": name}
        for backend in ("torch", "numpy"):
            planner = TimeFieldPlanner.load(scene, config=PlannerConfig(adaptive=False, backend=backend))
            planner.plan(pairs.q_start[0], pairs.q_goal[0])  # warm-up
            total, descent, ok = [], [], []
            for i in range(args.queries):
                t0 = time.perf_counter()
                r = planner.plan(pairs.q_start[i], pairs.q_goal[i])
                total.append(time.perf_counter() - t0)
                descent.append(r.descent_time_s)
                ok.append(r.success)
            row[backend] = {"median_ms": 1e3 * float(np.median(total)), "p95_ms": 1e3 * float(np.percentile(total, 95)),
                            "descent_median_ms": 1e3 * float(np.median(descent)), "sr": float(np.mean(ok))}
        rows.append(row)
        print(json.dumps(row), flush=True)
    head = (f"`python benchmarks/latency.py --queries {args.queries} --threads {args.threads}` "
            f"({time.strftime('%Y-%m-%d %H:%M')}, commit {git_commit()}, {machine_info()['cpu_count']} cores)")
    lines = [head, "", "| scene | backend | query median (ms) | p95 (ms) | descent median (ms) | SR (plain descent) |",
             "|---|---|---|---|---|---|"]
    for r in rows:
        for b in ("torch", "numpy"):
            x = r[b]
            lines.append(f"| {r['scene']} | {b} | {x['median_ms']:.1f} | {x['p95_ms']:.1f} | {x['descent_median_ms']:.1f} | "
                         f"{100 * x['sr']:.0f} % |")
    write_report(args.out, lines, rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
