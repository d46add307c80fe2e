"""Which descent backend for a batch of how many rows? The descent's cost per row by backend and
batch size, on held-out pairs (seed 54321), torch on one and on two threads. Decided:
``PlannerConfig.numpy_max_batch`` 1024, the compiled descent up to a thousand rows on a CPU (it was 64).

    python benchmarks/probes/descent_backends.py [arm6_crafted ur5_single_cabinet] [--rows 1 16 300 1000 2000]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from pc_drake.planning import PlannerConfig, TimeFieldPlanner, make_test_pairs
from pc_drake.scene import Scene


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="*", default=["arm6_crafted", "ur5_single_cabinet"])
    parser.add_argument("--rows", type=int, nargs="+", default=[1, 16, 300, 1000, 2000])
    args = parser.parse_args()
    print("| scene | backend | rows | ms per row | mean iterations |\n|---|---|---|---|---|")
    for name in args.scenes:
        scene = Scene.load(name)
        pairs = make_test_pairs(scene, max(args.rows), seed=54321)
        xs, xg = scene.to_normalized(pairs.q_start), scene.to_normalized(pairs.q_goal)
        for label, backend, threads in (("compiled", "compiled", 1), ("torch, 1 thread", "torch", 1),
                                        ("torch, 2 threads", "torch", 2)):
            torch.set_num_threads(threads)
            planner = TimeFieldPlanner.load(scene, config=PlannerConfig(adaptive=False, backend=backend))
            run = planner.backends.pick(1)
            run.descend(xs[:4], xg[:4], alpha=0.02, tol=0.04, max_iters=300, patience=40)  # warm-up
            for rows in args.rows:
                t0 = time.perf_counter()
                r = run.descend(xs[:rows], xg[:rows], alpha=0.02, tol=0.04, max_iters=300, patience=40)
                wall = time.perf_counter() - t0
                print(f"| {name} | {label} | {rows} | {1e3 * wall / rows:.3f} | {np.mean(r.iterations):.1f} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
