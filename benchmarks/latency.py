"""Single-query planning latency and where it goes, side by side in one run, one query at a time:

- ``default``: the planner users call (``PlannerConfig()``: the straight segment first, the
  numba-compiled descent, adaptive replanning, the roadmap tier and, for these single queries, the
  pocket escape);
- ``uncertified``: the default planner with every exact check asked of Drake
  (``PlannerConfig(certificates=False)``: the default before clearance certificates);
- ``before``: the planner without the straight segment first, with the NumPy descent and without
  certificates, fast fail and pocket escape (``PlannerConfig.before_fast_path()``), i.e. the planner
  before them;
- ``descent``: the plain descent (compiled; no straight segment, no replanning): the field alone;
- ``float64``: the default planner with the compiled network in float64 (``compiled_precision``;
  the default is float32);
- ``no fast fail``: the default planner that replans pairs whose ends reach different roadmap
  components anyway (``PlannerConfig(fast_fail=False)``);
- ``no proofs``: the default planner without collision proofs (``PlannerConfig(collision_proofs=False)``:
  configurations that a point of the robot's shapes proves colliding are asked of Drake too);
- ``no early verdict``: the default planner whose descents run to their end before the fast fail's
  verdict (``PlannerConfig(verdict_after=0)``);
- ``python joins``: the default planner whose stretches of descent and straight joins run as a Python
  loop around the kernels instead of one compiled loop (``PlannerConfig(compiled_joins=False)``: the
  same plans bit for bit, the default before ``planning.compiled_joins``);
- ``rrt_connect``: OMPL's RRT-Connect (5 s limit), for reference;

and ``plan_many`` of ``--batch`` queries (amortized per query): the default planner on ``--workers``
threads (default: every core; ``PlannerConfig.workers``) and on one, the default replanning its failed
queries one at a time (``PlannerConfig(replan_batch=1)``) on ``--workers`` threads, and the variants above
on ``--workers`` threads (those three rows take turns ``--batch-runs`` times, the median run reported;
the variants run once). Per planner:
median / p95 of the whole query and the median of its parts (descent, exact checks, replanning,
the rest: Python), SR, and false successes (a success that the dense exact check rejects; must be 0).
The queries are the benchmark's held-out pairs (seed 12345), the same for every planner, and the
planners take them in turn (query by query, the order rotating), so that the machine's drift during
the run weighs on every planner alike.

    python benchmarks/latency.py [scenes ...] [--queries 200] [--batch 1000] [--threads 1] [--workers N]

Run it on an idle machine: these machines differ by up to 4x from day to day, so compare only
figures of one run. Drake's collision checks run on one thread too (``DRAKE_NUM_THREADS=1``).
"""

from __future__ import annotations

import os

os.environ.setdefault("DRAKE_NUM_THREADS", "1")  # before pydrake is imported: one-thread checks

import argparse  # noqa: E402
import json
import time
from pathlib import Path

import numpy as np
import torch

from pc_drake.benchmark.methods import make_method
from pc_drake.benchmark.report import write_report
from pc_drake.planning import PlannerConfig, TimeFieldPlanner, make_test_pairs
from pc_drake.provenance import git_commit, machine_info
from pc_drake.scene import Scene, list_scenes

ROOT = Path(__file__).resolve().parents[1]
PLANNERS = {"default": PlannerConfig, "uncertified": lambda: PlannerConfig(certificates=False),
            "before": PlannerConfig.before_fast_path,
            "descent": lambda: PlannerConfig(adaptive=False, straight_first=False),
            "float64": lambda: PlannerConfig(compiled_precision="float64"),
            "no fast fail": lambda: PlannerConfig(fast_fail=False),
            "no proofs": lambda: PlannerConfig(collision_proofs=False),
            "no early verdict": lambda: PlannerConfig(verdict_after=0),
            "python joins": lambda: PlannerConfig(compiled_joins=False)}
TARGET_MS = {"ur5_dual_cabinet": 4.0}


def _ms(values) -> float:
    return 1e3 * float(np.median(values))


def _time_planners(scene, planners: dict, pairs, count: int) -> dict:
    """Every planner on every query, interleaved: query i goes to each planner in turn (the order
    rotating with i), so that a machine that speeds up or slows down during the run weighs on all
    of them alike. Returns, per planner label, its medians, SR, false successes and stages."""
    for planner in planners.values():
        planner.plan(pairs.q_start[0], pairs.q_goal[0])  # warm-up (kernels, caches)
        if planner.config.collision_proofs and scene.prover is not None:  # its kernel too, which one query may miss
            scene.prover.proves_collision(pairs.q_start[:1])
    labels = list(planners)
    runs = {label: {"total": [], "descent": [], "check": [], "replan": [], "ok": [], "false": 0, "stages": {}}
            for label in labels}
    for i in range(count):
        for j in range(len(labels)):
            label = labels[(i + j) % len(labels)]
            run = runs[label]
            t0 = time.perf_counter()
            r = planners[label].plan(pairs.q_start[i], pairs.q_goal[i])
            run["total"].append(time.perf_counter() - t0)
            run["descent"].append(r.descent_time_s)
            run["check"].append(r.check_time_s)
            run["replan"].append(r.replan_time_s)
            run["ok"].append(r.success)
            if r.success:
                run["stages"][r.stage] = run["stages"].get(r.stage, 0) + 1
                # the dense check, Drake on every sample, after the clock
                run["false"] += int(not scene.check_path(r.path, exact=True).free)
    out = {}
    for label, run in runs.items():
        rest = np.array(run["total"]) - sum(np.array(run[k]) for k in ("descent", "check", "replan"))
        out[label] = {"median_ms": _ms(run["total"]), "p95_ms": 1e3 * float(np.percentile(run["total"], 95)),
                      **{f"{k}_median_ms": _ms(run[k]) for k in ("descent", "check", "replan")},
                      "rest_median_ms": _ms(rest), "sr": float(np.mean(run["ok"])), "false_successes": run["false"],
                      "stages": run["stages"]}
    return out


def _time_rrt(scene, pairs, count: int) -> dict:
    method = make_method(scene, "rrt_connect", time_limit=5.0, seed=0)
    total, ok = [], []
    for i in range(count):
        out = method.plan(pairs.q_start[i], pairs.q_goal[i])
        total.append(out.time_s)
        ok.append(bool(out.claimed) and scene.check_path(np.asarray(out.path), exact=True).free)
    return {"median_ms": _ms(total), "p95_ms": 1e3 * float(np.percentile(total, 95)), "sr": float(np.mean(ok))}


def _time_batch(scene, pairs_many, config: PlannerConfig) -> dict:
    return _time_batches(scene, pairs_many, {"one": config}, 1)["one"]


def _time_batches(scene, pairs_many, configs: dict, runs: int) -> dict:
    """``plan_many`` of the pairs with each planner, ``runs`` times taking turns: per planner the
    median run (its wall time per query) and that run's parts."""
    planners = {label: TimeFieldPlanner.load(scene, config=config) for label, config in configs.items()}
    for planner in planners.values():
        planner.plan_many(pairs_many.q_start[:8], pairs_many.q_goal[:8])  # compiled, warm
    timed: dict = {label: [] for label in planners}
    for _ in range(runs):
        for label, planner in planners.items():
            t0 = time.perf_counter()
            results = planner.plan_many(pairs_many.q_start, pairs_many.q_goal)
            timed[label].append((time.perf_counter() - t0, results))
    out = {}
    for label, tries in timed.items():
        wall, results = sorted(tries, key=lambda t: t[0])[len(tries) // 2]
        n = len(results)
        false_ok = sum(int(not scene.check_path(r.path, exact=True).free) for r in results if r.success)
        out[label] = {"queries": n, "per_query_ms": 1e3 * wall / n, "runs_ms": [1e3 * t / n for t, _ in tries],
                      "descent_ms": 1e3 * results[0].descent_time_s, "check_ms": 1e3 * results[0].check_time_s,
                      "replan_ms": 1e3 * sum(r.replan_time_s for r in results) / n,
                      "sr": float(np.mean([r.success for r in results])), "false_successes": false_ok}
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="*")
    parser.add_argument("--queries", type=int, default=100, help="single queries per scene (0: none)")
    parser.add_argument("--batch", type=int, default=1000, help="queries of the plan_many measurement (0: none)")
    parser.add_argument("--threads", type=int, default=1, help="torch threads (single queries)")
    parser.add_argument("--workers", type=int, default=len(os.sched_getaffinity(0)),
                        help="plan_many's worker threads (default: every core)")
    parser.add_argument("--batch-runs", type=int, default=3,
                        help="runs of the default plan_many rows, taking turns (the median is reported)")
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "latency"))
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    rows = []
    for name in args.scenes or list_scenes("manipulator"):
        scene = Scene.load(name)
        pairs = make_test_pairs(scene, max(1, args.queries), seed=12345)
        row = {"scene": name, "queries": args.queries}
        if args.queries:
            planners = {label: TimeFieldPlanner.load(scene, config=config()) for label, config in PLANNERS.items()}
            row.update(_time_planners(scene, planners, pairs, args.queries))
            row["rrt_connect"] = _time_rrt(scene, pairs, args.queries)
        if args.batch:
            many = make_test_pairs(scene, args.batch, seed=54321)
            w = args.workers
            both = _time_batches(scene, many, {"plan_many": PlannerConfig(workers=w),
                                               "plan_many_one_worker": PlannerConfig(workers=1),
                                               "plan_many_one_at_a_time": PlannerConfig(workers=w, replan_batch=1)},
                                 args.batch_runs)
            row.update(both)
            row["plan_many_uncertified"] = _time_batch(scene, many, PlannerConfig(certificates=False, workers=w))
            row["plan_many_descent"] = _time_batch(scene, many, PlannerConfig(adaptive=False, workers=w))
            row["plan_many_no_fast_fail"] = _time_batch(scene, many, PlannerConfig(fast_fail=False, workers=w))
            row["plan_many_no_proofs"] = _time_batch(scene, many, PlannerConfig(collision_proofs=False, workers=w))
            row["plan_many_no_early_verdict"] = _time_batch(scene, many, PlannerConfig(verdict_after=0, workers=w))
            row["plan_many_python_joins"] = _time_batch(scene, many, PlannerConfig(compiled_joins=False, workers=w))
        rows.append(row)
        print(json.dumps(row), flush=True)
    batch_flags = f" --workers {args.workers} --batch-runs {args.batch_runs}" if args.batch else ""
    head = (f"`python benchmarks/latency.py --queries {args.queries} --batch {args.batch} --threads {args.threads}"
            f"{batch_flags}` ({time.strftime('%Y-%m-%d %H:%M')}, "
            f"commit {git_commit()}, "
            f"{machine_info()['cpu_count']} cores" + (f", single queries one at a time on {args.threads} thread(s)"
                                                      if args.queries else "")
            + (f", plan_many on {args.workers} worker thread(s) and on one" if args.batch else "") + ")")
    lines = [head, ""]
    if args.queries:
        lines += ["| scene | planner | median (ms) | p95 (ms) | descent | exact checks | replanning | rest (Python) | SR % | "
                  "false successes | successes by stage | target |", "|---" * 12 + "|"]
    for r in rows if args.queries else []:
        target = TARGET_MS.get(r["scene"], 2.0)
        for label in (*PLANNERS, "rrt_connect"):
            x = r[label]
            parts = ([f"{x[k + '_median_ms']:.2f}" for k in ("descent", "check", "replan", "rest")]
                     if "descent_median_ms" in x else ["-"] * 4)
            verdict = ""
            if label == "default":
                met = "met" if x["median_ms"] <= target else "missed"
                verdict = (f"<= {target:g} ms: {met}, x{r['before']['median_ms'] / x['median_ms']:.1f} vs before, "
                           f"x{r['uncertified']['median_ms'] / x['median_ms']:.1f} vs uncertified"
                           + (f", x{r['python joins']['median_ms'] / x['median_ms']:.2f} vs python joins"
                              if "python joins" in r else ""))
            stages = ", ".join(f"{k} {v}" for k, v in sorted(x.get("stages", {}).items()))
            lines.append(f"| {r['scene']} | {label} | {x['median_ms']:.2f} | {x['p95_ms']:.1f} | " + " | ".join(parts)
                         + f" | {100 * x['sr']:.1f} | {x.get('false_successes', '-')} | {stages} | {verdict} |")
    if any("plan_many" in r for r in rows):
        lines += ["", "| scene | plan_many of | planner | amortized per query (ms) | descent | exact checks | replanning | "
                  "SR % | false successes | target |", "|---" * 10 + "|"]
        for r in rows:
            for label, name in (("plan_many", f"default, {args.workers} workers"), ("plan_many_one_worker", "default, 1 worker"),
                                ("plan_many_one_at_a_time", "replanning one at a time"),
                                ("plan_many_uncertified", "uncertified"),
                                ("plan_many_no_fast_fail", "no fast fail"), ("plan_many_no_proofs", "no proofs"),
                                ("plan_many_no_early_verdict", "no early verdict"),
                                ("plan_many_python_joins", "python joins"),
                                ("plan_many_descent", "no replanning")):
                b = r.get(label)
                if b:
                    met = "met" if b["per_query_ms"] <= 1.0 else "missed"
                    lines.append(f"| {r['scene']} | {b['queries']} | {name} | {b['per_query_ms']:.2f} | "
                                 f"{b.get('descent_ms', float('nan')):.2f} | {b.get('check_ms', float('nan')):.2f} | "
                                 f"{b.get('replan_ms', float('nan')):.2f} | {100 * b['sr']:.1f} | {b['false_successes']} | "
                                 f"<= 1 ms: {met} |")
    lines += ["", "Medians of the parts do not add up to the median of the whole. `descent`: the batched gradient "
              "descent (with its straight joins); `exact checks`: the straight segment and the descent's path, every sample at "
              "`path_resolution` (the certificates walk each path in order: the sphere cover or the shapes' "
              "bounds; a path's first sample they leave is proved colliding by a point of the robot's shapes or "
              "asked of Drake, `no proofs`: Drake alone; what is still open goes coarse to fine); "
              "`replanning`: adaptive rounds and the "
              "roadmap route with their checks; `rest`: validation, normalization, Python. In `plan_many` the parts "
              "are thread time summed over the workers, per query of the batch; the whole is wall time."]
    write_report(args.out, lines, rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
