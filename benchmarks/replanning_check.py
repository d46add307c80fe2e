"""Adaptive replanning with the exact oracle: candidate detours checked coarse to fine
(``ExactOracle(first_stride=16)``, the default) against every sample in one pass
(``first_stride=1``, the earlier behaviour), same queries, same run.

The queries are the ones the shipped ``pc`` model replanned in the 1,000-pair benchmark
(``benchmarks/results/bench1000_<scene>.json``): the first ``--queries`` of them. The verdicts
must be identical (the check is exact either way); the script fails otherwise.

    python benchmarks/replanning_check.py [scenes ...] [--queries 40] [--threads 1]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch

from pc_drake.planning import PlannerConfig, TimeFieldPlanner, make_test_pairs
from pc_drake.planning.planner import ExactOracle
from pc_drake.benchmark.report import write_report
from pc_drake.scene import Scene, list_scenes
from pc_drake.provenance import git_commit

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"


def replanned_pairs(scene_name: str, n: int) -> list[int]:
    records = json.loads((RESULTS / f"bench1000_{scene_name}.json").read_text())["methods"]["pc"]["records"]
    return [r["pair"] for r in records if (r.get("info") or {}).get("replanned")][:n]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="*")
    parser.add_argument("--queries", type=int, default=40)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--out", default=str(RESULTS / "replanning_check"))
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    rows = []
    for name in args.scenes or list_scenes("manipulator"):
        scene = Scene.load(name)
        idx = replanned_pairs(name, args.queries)
        pairs = make_test_pairs(scene, 1000)
        row = {"scene": name, "queries": len(idx)}
        verdicts = {}
        for stride in (1, 16):
            planner = TimeFieldPlanner.load(scene, config=PlannerConfig(adaptive=True),
                                            oracle=ExactOracle(scene, first_stride=stride))
            times, ok = [], []
            for i in idx:  # one query at a time: per-query latency
                t = time.perf_counter()
                r = planner.plan(pairs.q_start[i], pairs.q_goal[i])
                times.append(time.perf_counter() - t)
                ok.append(r.success)
            verdicts[stride] = ok
            row[f"stride_{stride}"] = {"median_ms": 1e3 * float(np.median(times)), "mean_ms": 1e3 * float(np.mean(times)),
                                       "p95_ms": 1e3 * float(np.percentile(times, 95)), "rescued": int(np.sum(ok))}
        if verdicts[1] != verdicts[16]:
            raise SystemExit(f"{name}: the coarse-to-fine check changed a verdict")
        row["speedup_mean"] = row["stride_1"]["mean_ms"] / row["stride_16"]["mean_ms"]
        rows.append(row)
        print(json.dumps(row), flush=True)
    lines = [f"`python benchmarks/replanning_check.py` ({time.strftime('%Y-%m-%d %H:%M')}, commit {git_commit()}, "
             f"torch threads {args.threads}, one query at a time)", "",
             "Queries the shipped pc replanned in the 1,000-pair benchmark; adaptive replanning with the exact "
             "oracle checking each candidate detour at every sample in one pass, or coarse to fine (every 16th "
             "sample first, stopping at a collision). Same verdicts (checked).", "",
             "| scene | queries | rescued | one pass: median / mean / p95 ms | coarse to fine: median / mean / p95 ms | "
             "speed-up (mean) |", "|---|---|---|---|---|---|"]
    for r in rows:
        a, b = r["stride_1"], r["stride_16"]
        lines.append(f"| {r['scene']} | {r['queries']} | {b['rescued']} | {a['median_ms']:.0f} / {a['mean_ms']:.0f} / "
                     f"{a['p95_ms']:.0f} | {b['median_ms']:.0f} / {b['mean_ms']:.0f} / {b['p95_ms']:.0f} | "
                     f"{r['speedup_mean']:.2f}x |")
    write_report(args.out, lines, rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
