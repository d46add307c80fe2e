"""Probe: where the descent's steps go, by the fast fail's verdict and the query's outcome.

    python benchmarks/probes/early_verdict.py [scenes ...] [--queries 1000] [--seed 54321] [--after 32]

Per scene: ``plan_many`` of held-out pairs with the default planner and the verdict only in the
replanning (``PlannerConfig.verdict_after=0``, as before the early verdict), then the roadmap router's
``verdict`` of every pair whose straight segment collides. Per verdict and outcome: the pairs, their
descent steps (mean, max) and their share of all the descent's steps; and how many pairs with the
verdict 'components' the planner solved at all, and those solved after ``--after`` descent steps with
both ends reaching a component of ``verdict_min_component`` nodes or more (the ones an early verdict
at that step would lose). Output: ``benchmarks/results/early_verdict.md`` and ``.json``.
"""

from __future__ import annotations

import argparse
import collections
import os
from pathlib import Path

os.environ.setdefault("DRAKE_NUM_THREADS", "1")  # before pydrake is imported: one-thread checks

import numpy as np  # noqa: E402
import torch  # noqa: E402
from tqdm import tqdm  # noqa: E402

from pc_drake.benchmark.report import write_report  # noqa: E402
from pc_drake.planning import PlannerConfig, TimeFieldPlanner, make_test_pairs  # noqa: E402
from pc_drake.scene import Scene  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
DEFAULT = ["arm4_crafted", "arm6_crafted", "ur5_single_cabinet", "ur5_dual_cabinet"]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="*", default=DEFAULT)
    parser.add_argument("--queries", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=54321)
    parser.add_argument("--after", type=int, default=PlannerConfig().verdict_after,
                        help="the step of the early verdict whose losses to count")
    parser.add_argument("--min-component", type=int, default=PlannerConfig().verdict_min_component,
                        help="the smallest component both ends must reach for the early verdict to stop a descent")
    parser.add_argument("--out", default="early_verdict")
    args = parser.parse_args()
    torch.set_num_threads(1)
    lines = ["# Descent steps by the fast fail's verdict and the outcome", "",
             "| scene | verdict | outcome | pairs | descent steps mean / max | share of the descent's steps |",
             "|---|---|---|---|---|---|"]
    losses, rows = [], []
    for name in args.scenes:
        scene = Scene.load(name)
        pairs = make_test_pairs(scene, args.queries, seed=args.seed)
        planner = TimeFieldPlanner.load(scene, config=PlannerConfig(workers=1, verdict_after=0))
        if planner.router is None:
            raise SystemExit(f"{name}: no roadmap beside its model, no verdict to probe")
        results = planner.plan_many(pairs.q_start, pairs.q_goal)
        groups = collections.defaultdict(list)
        total = sum(r.iterations for r in results)
        router, solved, lost = planner.router, [], 0
        for i, r in enumerate(tqdm(results, desc=f"{name} verdicts", leave=False)):
            if r.stage == "straight":
                continue
            xs, xg = scene.to_normalized(pairs.q_start[i]), scene.to_normalized(pairs.q_goal[i])
            verdict = router.verdict(xs, xg)
            groups[(verdict, r.stage if r.success else "failed")].append(r.iterations)
            if verdict == "components" and r.success:
                reach = min(router.reach(xs), router.reach(xg))
                solved.append((r.iterations, reach))
                lost += r.iterations > args.after and reach >= args.min_component
        for (verdict, outcome), steps in sorted(groups.items(), key=lambda kv: -sum(kv[1])):
            lines.append(f"| {name} | {verdict} | {outcome} | {len(steps)} | {np.mean(steps):.1f} / {max(steps)} | "
                         f"{sum(steps) / max(total, 1):.2f} |")
            rows.append({"scene": name, "verdict": verdict, "outcome": outcome, "pairs": len(steps),
                         "steps": [int(x) for x in steps], "share": sum(steps) / max(total, 1)})
        losses.append(f"{name}: {len(solved)} of the {sum(len(s) for (v, _), s in groups.items() if v == 'components')} "
                      "pairs with the verdict 'components' solved (descent steps, nodes of the smaller side's largest "
                      f"component reached: {sorted(solved)}); lost at step {args.after} with components of "
                      f"{args.min_component} nodes or more: {lost}")
        print(losses[-1], flush=True)
    lines += ["", "Solved although the verdict is 'components' (what an early verdict at step "
              f"{args.after} would lose: those solved after it whose ends both reach a component of "
              f"{args.min_component} nodes or more):", ""] + [f"- {x}" for x in losses]
    lines += ["", f"Held-out pairs (seed {args.seed}), the default planner with `verdict_after=0`, one thread; the "
              "verdict of every pair whose straight segment collides; outcome: the planner's stage, or failed. "
              f"`python benchmarks/probes/early_verdict.py {' '.join(args.scenes)} --queries {args.queries} "
              f"--seed {args.seed} --after {args.after} --min-component {args.min_component}`."]
    write_report(ROOT / "benchmarks" / "results" / args.out, lines, rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
