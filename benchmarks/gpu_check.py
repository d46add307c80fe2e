"""Batched planning and training throughput on a GPU (or, without one, on the CPU, for comparison):
a short prepared check to run whenever a GPU is at hand. Nothing depends on it.

    python benchmarks/gpu_check.py [--scene arm6_crafted] [--batch 1000] [--steps 200] [--device cuda]

Records, on the device: the batched descent of ``--batch`` held-out queries (torch backend,
amortized ms per query, with and without the exact checks on the CPU), and training steps per
second of the shipped recipe on ``--steps`` steps (fresh data of 20,000 pairs). Writes
benchmarks/results/gpu_check_<device>.{json,md}.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    from pc_drake.benchmark.report import write_report
    from pc_drake.planning import PlannerConfig, TimeFieldPlanner, make_test_pairs
    from pc_drake.planning.descent import bidirectional_descent
    from pc_drake.provenance import git_commit, machine_info
    from pc_drake.scene import Scene
    from pc_drake.training import Trainer, train_config_for

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", default="arm6_crafted")
    parser.add_argument("--batch", type=int, default=1000)
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--device", default="cuda" if torch.cuda.is_available() else "cpu")
    args = parser.parse_args()
    device = torch.device(args.device)
    scene = Scene.load(args.scene)
    pairs = make_test_pairs(scene, args.batch, seed=54321)
    planner = TimeFieldPlanner.load(scene, config=PlannerConfig(adaptive=False, straight_first=False,
                                                                backend="torch"), device=device)
    xs = torch.as_tensor(scene.to_normalized(pairs.q_start), dtype=torch.float32, device=device)
    xg = torch.as_tensor(scene.to_normalized(pairs.q_goal), dtype=torch.float32, device=device)
    bidirectional_descent(planner.model, xs[:8], xg[:8])  # warm-up
    if device.type == "cuda":
        torch.cuda.synchronize()
    t0 = time.perf_counter()
    bidirectional_descent(planner.model, xs, xg)
    if device.type == "cuda":
        torch.cuda.synchronize()
    descent_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    results = planner.plan_many(pairs.q_start, pairs.q_goal)
    plan_s = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as run_dir:
        config = train_config_for(scene, "pc", {"steps": args.steps, "data": {"num_pairs": 20000}})
        trainer = Trainer(scene, config, run_dir, device=device, progress=False)
        t0 = time.perf_counter()
        summary = trainer.fit()
        train_s = time.perf_counter() - t0
    row = {"device": str(device), "name": torch.cuda.get_device_name() if device.type == "cuda" else "cpu",
           "scene": args.scene, "batch": args.batch, "descent_ms_per_query": 1e3 * descent_s / args.batch,
           "plan_many_ms_per_query": 1e3 * plan_s / args.batch,
           "sr": float(np.mean([r.success for r in results])), "train_steps": summary["steps"],
           "train_steps_per_s": summary["steps"] / train_s, "commit": git_commit(), "machine": machine_info()}
    print(json.dumps(row))
    lines = [f"`python benchmarks/gpu_check.py --scene {args.scene} --batch {args.batch} --steps {args.steps} "
             f"--device {args.device}` ({time.strftime('%Y-%m-%d %H:%M')}, {row['name']})", "",
             "| batched descent (ms / query) | plan_many incl. exact checks (ms / query) | SR % | training steps / s |",
             "|---|---|---|---|",
             f"| {row['descent_ms_per_query']:.3f} | {row['plan_many_ms_per_query']:.2f} | {100 * row['sr']:.1f} | "
             f"{row['train_steps_per_s']:.1f} |"]
    write_report(str(ROOT / "benchmarks" / "results" / f"gpu_check_{device.type}"), lines, [row])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
