"""Probe: how well the components of the ends' nearest roadmap nodes foretell the fast fail's verdict.

    python benchmarks/probes/nearest_apart.py [scenes ...] [--queries 1000] [--seed 54321] [--nearest 1 4 16]

Per scene: every held-out pair whose straight segment collides gets the roadmap router's exact
``verdict``; per verdict, the pairs and the share of them whose ends' ``k`` nearest nodes lie in
disjoint sets of components (no segment checked; k = 1 is ``RoadmapRouter.nearest_apart``, the hint
that decides which descents get an early verdict, ``PlannerConfig.verdict_after``). A hint that holds
for a 'same' pair spends a verdict on a descent that goes on; one that fails for a 'components' pair
lets a descent go on that fails anyway. Output: ``benchmarks/results/nearest_apart.md`` and ``.json``.
"""

from __future__ import annotations

import argparse
import collections
import os
from pathlib import Path

os.environ.setdefault("DRAKE_NUM_THREADS", "1")  # before pydrake is imported: one-thread checks

import numpy as np  # noqa: E402
from tqdm import tqdm  # noqa: E402

from pc_drake.benchmark.report import write_report  # noqa: E402
from pc_drake.planning import PlannerConfig, TimeFieldPlanner, make_test_pairs  # noqa: E402
from pc_drake.scene import Scene  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
DEFAULT = ["arm4_crafted", "arm6_crafted", "ur5_single_cabinet", "ur5_dual_cabinet", "se2_house_piano"]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="*", default=DEFAULT)
    parser.add_argument("--queries", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=54321)
    parser.add_argument("--nearest", type=int, nargs="+", default=[1, 4, 16])
    parser.add_argument("--out", default="nearest_apart")
    args = parser.parse_args()
    ks = args.nearest
    lines = ["# The ends' nearest roadmap nodes against the fast fail's verdict", "",
             "| scene | verdict | pairs | " + " | ".join(f"nearest {k} apart %" for k in ks) + " |",
             "|---|---|---|" + "---|" * len(ks)]
    rows = []
    for name in args.scenes:
        scene = Scene.load(name)
        pairs = make_test_pairs(scene, args.queries, seed=args.seed)
        planner = TimeFieldPlanner.load(scene, config=PlannerConfig(workers=1))
        router = planner.router
        if router is None:
            raise SystemExit(f"{name}: no roadmap beside its model")
        rm = router.roadmap
        apart = collections.defaultdict(list)
        todo = np.nonzero(scene.segment_collides(pairs.q_start, pairs.q_goal))[0]
        for i in tqdm(todo, desc=f"{name} verdicts", leave=False):
            xs, xg = scene.to_normalized(pairs.q_start[i]), scene.to_normalized(pairs.q_goal[i])
            hints = []
            for k in ks:
                comps = [set(rm.component[np.atleast_1d(rm.tree.query(x, k=k)[1])].tolist()) for x in (xs, xg)]
                hints.append(not (comps[0] & comps[1]))
            if 1 in ks and hints[ks.index(1)] != router.nearest_apart(xs, xg):
                raise SystemExit(f"{name}: nearest_apart disagrees with the nearest nodes' components, pair {i}")
            apart[router.verdict(xs, xg)].append(hints)
        for verdict, hints in sorted(apart.items()):
            share = np.mean(hints, axis=0)
            lines.append(f"| {name} | {verdict} | {len(hints)} | " + " | ".join(f"{100 * x:.1f}" for x in share) + " |")
            rows.append({"scene": name, "verdict": verdict, "pairs": len(hints),
                         "apart": {str(k): float(x) for k, x in zip(ks, share)}})
            print(lines[-1], flush=True)
    lines += ["", f"Held-out pairs (seed {args.seed}) whose straight segment collides; 'nearest k apart': the "
              "components of the start's k nearest roadmap nodes and of the goal's have none in common. "
              f"`python benchmarks/probes/nearest_apart.py {' '.join(args.scenes)} --queries {args.queries} "
              f"--seed {args.seed} --nearest {' '.join(map(str, ks))}`."]
    write_report(ROOT / "benchmarks" / "results" / args.out, lines, rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
