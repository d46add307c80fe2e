"""Scene difficulty and exact-geometry throughput, per scene.

Reports the collision-free fraction of the planning box, the share of random free
(start, goal) pairs whose straight segment collides (the paper's "challenging" pairs),
and the throughput (configurations per second) of Drake's boolean check (both cores,
the checker's parallel batch call) and of exact clearance (serial and over worker
processes). Usage::

    python benchmarks/scene_stats.py [SCENE ...] [--samples 20000] [--pairs 1000] [--out scene_stats]

Results: ``benchmarks/results/scene_stats.{md,json}`` (docs/scenes.md shows the table).
"""

from __future__ import annotations

import argparse
import platform
import time
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from pc_drake.benchmark.report import write_report
from pc_drake.scene import Scene, list_scenes

RESULTS = Path(__file__).resolve().parent / "results"


def stats(name: str, samples: int, pairs: int, seed: int) -> dict:
    scene = Scene.load(name)
    rng = np.random.default_rng(seed)
    q = scene.sample_uniform(samples, rng)
    scene.is_free(q[:100])
    t0 = time.perf_counter()
    free = scene.is_free(q)
    t_check = time.perf_counter() - t0
    qs, qg = scene.sample_pairs(pairs, rng)
    challenging = scene.segment_collides(qs, qg)
    n_clear = min(samples, 4000)
    t0 = time.perf_counter()
    scene.clearance(q[:1000], workers=1)
    t_serial = time.perf_counter() - t0
    scene.clearance(q[:n_clear], workers=2)  # warm the worker pool
    t0 = time.perf_counter()
    scene.clearance(q[:n_clear], workers=2)
    t_par = time.perf_counter() - t0
    return {
        "scene": name, "dof": scene.dof, "free_fraction": float(free.mean()),
        "challenging_fraction": float(challenging.mean()), "pairs": pairs,
        "check_per_s": samples / t_check, "clearance_per_s_serial": 1000 / t_serial,
        "clearance_per_s_2proc": n_clear / t_par,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="*", default=None)
    parser.add_argument("--samples", type=int, default=20000)
    parser.add_argument("--pairs", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default="scene_stats", help="results stem under benchmarks/results/")
    args = parser.parse_args()
    names = args.scenes or list_scenes("manipulator")
    rows = [stats(n, args.samples, args.pairs, args.seed) for n in tqdm(names, desc="scenes", unit="scene")]
    lines = ["| scene | dof | free fraction of the box | challenging pairs | check cfg/s (2 threads) | "
             "clearance cfg/s (1 proc) | clearance cfg/s (2 proc) |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['scene']} | {r['dof']} | {r['free_fraction']:.1%} | {r['challenging_fraction']:.1%} | "
                     f"{r['check_per_s']:,.0f} | {r['clearance_per_s_serial']:,.0f} | "
                     f"{r['clearance_per_s_2proc']:,.0f} |")
    lines += ["", f"{args.samples:,} uniform configurations of the planning box per scene (free: no self-contact and "
              f"at least `d_min` from the environment, by the exact Drake checker); {args.pairs:,} random free pairs, "
              "\"challenging\" when their straight segment collides at the scene's `path_resolution`. Throughput of "
              "Drake's boolean check (the checker's parallel batch call) and of exact clearance (one process, two "
              f"worker processes), on {platform.processor() or platform.machine()}, 2 cores, nothing else running. "
              f"`python benchmarks/scene_stats.py --samples {args.samples} --pairs {args.pairs}`."]
    write_report(RESULTS / args.out, lines, rows)


if __name__ == "__main__":
    main()
