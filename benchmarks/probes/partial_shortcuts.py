"""Probe: how many random partial shortcuts a roadmap route should get (``RouteConfig.partial_shortcuts``,
24), which of them to check (``RouteConfig.partial_min_gain``, 0.002) and when to stop
(``RouteConfig.partial_patience``: after that many fruitless attempts in a row), its time against its
paths' length, on the same ``plan_many`` batch, side by side in one process.

    python benchmarks/probes/partial_shortcuts.py [scenes ...] [--queries 1000] [--rounds 2] [--attempts 24 12 6 0]
        [--min-gains 0.002] [--patience none 8]

Per scene and setting (each number of attempts with each least gain and each patience): ``plan_many`` of the held-out
pairs (seed 54321) with the default planner, the settings taking turns ``--rounds`` times (the order
reversed every other round); ms per query amortized
(median of the runs), the routed queries' median and mean replanning time, and their paths' median and mean length relative
to the first setting's on the same pairs; SR and the successes that the dense exact check rejects (must
be 0). Output: ``benchmarks/results/partial_shortcuts.md`` (``--out NAME``: ``NAME.md``).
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

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="*", default=["arm4_crafted", "se2_line_cluttered"])
    parser.add_argument("--queries", type=int, default=1000)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--attempts", type=int, nargs="+", default=[24, 12, 6, 0])
    parser.add_argument("--min-gains", type=float, nargs="+", default=[0.002])
    parser.add_argument("--patience", nargs="+", default=["none"],
                        help="fruitless attempts in a row before the shortcuts stop ('none': never)")
    parser.add_argument("--note", default="", help="a line on the run's conditions, added under the table")
    parser.add_argument("--out", default="partial_shortcuts", help="report name under benchmarks/results")
    args = parser.parse_args()
    torch.set_num_threads(1)
    lines = [f"# Partial shortcuts of a roadmap route (commit {git_commit()})", "",
             "| scene | attempts | least gain | patience | ms a query (median of runs) | routed queries | "
             "their replanning ms (median / mean) | their length / first setting's (median / mean) | SR % | rejected |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    patience = [None if p.lower() == "none" else int(p) for p in args.patience]
    for name in args.scenes:
        scene = Scene.load(name)
        pairs = make_test_pairs(scene, args.queries, seed=54321)
        TimeFieldPlanner.load(scene).plan_many(pairs.q_start[:8], pairs.q_goal[:8])  # compiled and warm
        settings = [(k, g, p) for k in args.attempts for g in args.min_gains for p in patience]
        runs = {k: [] for k in settings}
        last = {}
        for r in range(args.rounds):
            order = settings if r % 2 == 0 else settings[::-1]
            for k in order:
                planner = TimeFieldPlanner.load(scene, config=PlannerConfig())
                c = planner.router.config
                c.partial_shortcuts, c.partial_min_gain, c.partial_patience = k
                t0 = time.perf_counter()
                res = planner.plan_many(pairs.q_start, pairs.q_goal)
                runs[k].append(1e3 * (time.perf_counter() - t0) / args.queries)
                last[k] = res
                print(name, k, f"{runs[k][-1]:.2f} ms a query", flush=True)
        first = last[settings[0]]
        for k in settings:
            res = last[k]
            routed = [i for i, r in enumerate(res) if r.stage == "roadmap" and first[i].stage == "roadmap"]
            ratio = [res[i].length / first[i].length for i in routed if first[i].length > 0]
            rejected = sum(int(not scene.check_path(r.path, exact=True).free) for r in res if r.success)
            replan = [res[i].replan_time_s for i in routed]
            lines.append(f"| {name} | {k[0]} | {k[1]:g} | {'-' if k[2] is None else k[2]} | {np.median(runs[k]):.2f} | "
                         f"{len(routed)} | {1e3 * np.median(replan):.1f} / {1e3 * np.mean(replan):.1f} | "
                         f"{np.median(ratio):.3f} / {np.mean(ratio):.3f} | {100 * np.mean([r.success for r in res]):.1f} | "
                         f"{rejected} |")
    lines += ["", f"Held-out pairs (seed 54321), the default planner with `RouteConfig.partial_shortcuts` and "
              f"`partial_min_gain` set, one thread, "
              f"the settings taking turns {args.rounds} times. `python benchmarks/probes/partial_shortcuts.py "
              f"{' '.join(args.scenes)} --queries {args.queries} --rounds {args.rounds} "
              f"--attempts {' '.join(map(str, args.attempts))} --min-gains {' '.join(map(str, args.min_gains))} "
              f"--patience {' '.join(args.patience)}"
              + ("" if args.out == "partial_shortcuts" else f" --out {args.out}")
              + "`. Patience '-': every attempt made."
              + (f" {args.note}" if args.note else "")]
    out = os.path.join(ROOT, "benchmarks", "results", f"{args.out}.md")
    with open(out, "w") as f:
        f.write("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
