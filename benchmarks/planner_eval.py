"""PC-Planner's success figures on a scene, measured with the exact Drake path check.

For a trained model (default: the shipped ``models/<scene>/<method>.pt``) on N random free
pairs (fixed seed): SR and CSR with and without adaptive replanning, how many queries were
replanned and what that cost, path length against the straight-line lower bound, the
single-query latency (median, p95; one query at a time) and the amortized time per query
when all N are planned as one batch. Writes JSON and Markdown under ``benchmarks/results``.

    python benchmarks/planner_eval.py arm4_crafted [--pairs 1000] [--latency-queries 100]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch

from pc_drake.planning import PlannerConfig, TimeFieldPlanner, make_test_pairs, summarize
from pc_drake.scene import Scene
from pc_drake.provenance import git_commit, machine_info

RESULTS = Path(__file__).resolve().parent / "results"


def run(scene_name: str, method: str, pairs_n: int, latency_queries: int, seed: int, model: str | None,
        adaptive_pairs: int | None = None) -> dict:
    torch.set_num_threads(2)
    scene = Scene.load(scene_name)
    pairs = make_test_pairs(scene, pairs_n, seed=seed)
    straight = np.linalg.norm(pairs.q_goal - pairs.q_start, axis=1)
    out = {"scene": scene_name, "method": method, "pairs": pairs_n, "seed": seed,
           "challenging": int(pairs.challenging.sum()), "date": time.strftime("%Y-%m-%d %H:%M"),
           "git_commit": git_commit(), "machine": machine_info()}
    for adaptive in (False, True):
        planner = TimeFieldPlanner.load(scene, method, path=model, config=PlannerConfig(adaptive=adaptive))
        out["model_manifest_training"] = planner.manifest.get("training", {})
        n = min(pairs_n, adaptive_pairs or pairs_n) if adaptive else pairs_n
        t0 = time.perf_counter()
        results = planner.plan_many(pairs.q_start[:n], pairs.q_goal[:n])
        wall = time.perf_counter() - t0
        stats = summarize(results, pairs.challenging[:n])
        ok = np.array([r.success for r in results])
        lengths = np.array([r.length for r in results])
        stats["amortized_ms_per_query"] = wall / n * 1e3
        stats["amortized_descent_ms_per_query"] = float(np.mean([r.descent_time_s for r in results]) * 1e3)
        stats["length_over_straight_mean"] = (float(np.mean(lengths[ok] / np.maximum(straight[:n][ok], 1e-9)))
                                              if ok.any() else None)
        # every reported success re-verified by the exact checker, independently of the planner
        stats["successes_failing_exact_check"] = int(sum(not scene.check_path(r.path).free for r in results if r.success))
        out["adaptive" if adaptive else "no_adaptive"] = stats
        # single-query latency, one query at a time
        times, replanned_times, descent_times = [], [], []
        for i in range(min(latency_queries, pairs_n)):
            t0 = time.perf_counter()
            r = planner.plan(pairs.q_start[i], pairs.q_goal[i])
            (replanned_times if r.replanned else times).append(time.perf_counter() - t0)
            descent_times.append(r.descent_time_s)
        stats["single_query_descent_ms_median"] = float(np.median(descent_times) * 1e3)
        all_times = np.array(times + replanned_times) * 1e3
        stats["single_query_ms_median"] = float(np.median(all_times))
        stats["single_query_ms_p95"] = float(np.percentile(all_times, 95))
        stats["single_query_ms_median_not_replanned"] = float(np.median(times) * 1e3) if times else None
        stats["single_query_ms_median_replanned"] = float(np.median(replanned_times) * 1e3) if replanned_times else None
    return out


def markdown(rows: list[dict]) -> str:
    lines = ["| scene | adaptive | pairs | SR | CSR | replanned (rescued) | length / straight | amortized ms/query | "
             "single-query ms median (p95) | of which descent, median | successes failing exact check |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        for key in ("no_adaptive", "adaptive"):
            s = r[key]
            lines.append(
                f"| {r['scene']} | {'yes' if key == 'adaptive' else 'no'} | {s['pairs']} | {s['sr']:.1%} | {s['csr']:.1%} | "
                f"{s['replanned']} ({s['replanned_success']}) | {s['length_over_straight_mean'] or float('nan'):.3f} | "
                f"{s['amortized_ms_per_query']:.1f} | {s['single_query_ms_median']:.1f} ({s['single_query_ms_p95']:.1f}) | "
                f"{s['single_query_descent_ms_median']:.1f} | {s['successes_failing_exact_check']} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="+")
    parser.add_argument("--method", default="pc")
    parser.add_argument("--model", default=None, help="model file (default: the shipped one)")
    parser.add_argument("--pairs", type=int, default=1000)
    parser.add_argument("--latency-queries", type=int, default=100)
    parser.add_argument("--adaptive-pairs", type=int, default=None,
                        help="run the adaptive variant on only the first N pairs (it is slow on failures)")
    parser.add_argument("--seed", type=int, default=12345)
    parser.add_argument("--name", default="planner_eval", help="output file stem under benchmarks/results")
    args = parser.parse_args()
    rows = [run(s, args.method, args.pairs, args.latency_queries, args.seed, args.model, args.adaptive_pairs)
            for s in args.scenes]
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / f"{args.name}.json").write_text(json.dumps(rows, indent=2, default=str))
    text = markdown(rows)
    (RESULTS / f"{args.name}.md").write_text(
        f"# {args.name}\n\n`python benchmarks/planner_eval.py {' '.join(args.scenes)} --pairs {args.pairs} "
        f"--adaptive-pairs {args.adaptive_pairs} --latency-queries {args.latency_queries}` "
        f"({rows[0]['date']}, commit {rows[0]['git_commit']}, {rows[0]['machine']['processor']}, "
        f"{rows[0]['machine']['cpu_count']} cores)\n\n{text}\n")
    print(text)


if __name__ == "__main__":
    main()
