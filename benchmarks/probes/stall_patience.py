"""Do the piano's descents stall because the stopping rule gives up too early?

The bidirectional descent stops a query whose gap |g - s| has not shrunk for ``patience`` iterations
(``PlannerConfig.patience``, 40) or after ``max_iters`` (300). A descent that must first move away
from the other front (round a wall, to a door) could be cut off by that rule even on a good field.
This probe plans the first N pairs of the benchmark's 1,000-pair set (seed 12345) with the plain
descent (no replanning) under three stopping rules, for each model given, and counts the outcomes
(``PlanResult.failure``; 'ok' = success, the exact check passed).

Measured (se2_house_piano, 100 pairs; the shipped model and the one trained with roadmap anchors,
``runs/anchors/se2_house_piano/pc.pt``): patience 40 / 300 / 1,000 with 300 / 600 / 1,500 iterations
solve 27 / 27 / 27 with either model; the anchored model stalls 61 / 56 / 56 times (the rest collide),
the shipped one 72 / 72 / 72. Decided: the stopping rule is not the cause; the stalls are minima of the
learned field (docs/global_structure.md).

    python benchmarks/probes/stall_patience.py se2_house_piano 100 shipped runs/anchors/se2_house_piano/pc.pt
"""

from __future__ import annotations

import argparse
import collections

import torch

from pc_drake.planning import PlannerConfig, TimeFieldPlanner, make_test_pairs
from pc_drake.scene import Scene

RULES = ((40, 300), (300, 600), (1000, 1500))
"""(patience, max_iters) pairs."""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("scene")
    parser.add_argument("pairs", type=int)
    parser.add_argument("models", nargs="+", help="'shipped' or a model file")
    args = parser.parse_args()
    torch.set_num_threads(1)
    scene = Scene.load(args.scene)
    pairs = make_test_pairs(scene, 1000, seed=12345)
    for model in args.models:
        for patience, max_iters in RULES:
            planner = TimeFieldPlanner.load(scene, "pc", path=None if model == "shipped" else model,
                                            config=PlannerConfig(adaptive=False, patience=patience, max_iters=max_iters))
            counts = collections.Counter()
            for i in range(args.pairs):
                r = planner.plan(pairs.q_start[i], pairs.q_goal[i])
                counts["ok" if r.success else r.failure.name.lower()] += 1
            print(f"{model}: patience {patience}, max_iters {max_iters}: {dict(counts)}", flush=True)


if __name__ == "__main__":
    main()
