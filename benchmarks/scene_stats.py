"""Scene difficulty and exact-geometry throughput, per scene.

Reports the collision-free fraction of the planning box, the share of random free
(start, goal) pairs whose straight segment collides (the paper's "challenging" pairs),
and the throughput (configurations per second) of Drake's boolean check (both cores,
the checker's parallel batch call) and of exact clearance (serial and over worker
processes). Usage::

    python benchmarks/scene_stats.py [SCENE ...] [--samples 20000] [--pairs 1000] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import numpy as np

from pc_drake.scene import Scene, list_scenes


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
    parser.add_argument("--json", default=None)
    args = parser.parse_args()
    rows = [stats(n, args.samples, args.pairs, args.seed) for n in (args.scenes or list_scenes("manipulator"))]
    print("| scene | dof | free fraction | challenging pairs | check cfg/s (2 threads) | clearance cfg/s (1 proc) | "
          "clearance cfg/s (2 proc) |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['scene']} | {r['dof']} | {r['free_fraction']:.1%} | {r['challenging_fraction']:.1%} | "
              f"{r['check_per_s']:,.0f} | {r['clearance_per_s_serial']:,.0f} | {r['clearance_per_s_2proc']:,.0f} |")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"machine": platform.processor() or platform.machine(), "date": time.strftime("%Y-%m-%d"),
                       "rows": rows}, f, indent=2)


if __name__ == "__main__":
    main()
