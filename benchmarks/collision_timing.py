"""The collision-checking time table (paper: "collision-checking time"): configurations per
batch 10 / 100 / 1,000 / 10,000, time per batch (median of repeats), on both cores where the
library can use them.

Rows: Drake's boolean check (SceneGraphCollisionChecker, 2 threads), Drake's exact clearance
(the speed query: per-pair signed distances, 2 worker processes from 2,000 configurations),
python-fcl boolean collide and distance (robot vs environment, driven from Python, 1 thread;
its geometry is built from the same Drake shapes and its distances are checked against Drake's
here). The learned SADF row is filled by the SADF issue; until then it says so.

    python benchmarks/collision_timing.py [scenes ...] [--repeats 3] [--out benchmarks/results/collision_timing]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from pc_drake.benchmark.fcl_geometry import FclScene
from pc_drake.scene import Scene, list_scenes
from pc_drake.provenance import git_commit, machine_info

ROOT = Path(__file__).resolve().parents[1]
BATCHES = [10, 100, 1000, 10000]


def _median_time(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def run(scene_name: str, repeats: int) -> dict:
    scene = Scene.load(scene_name)
    fcl_scene = FclScene(scene)
    rng = np.random.default_rng(0)
    q_all = scene.sample_uniform(max(BATCHES), rng)
    # agreement of the independent library with Drake's exact distances (where both are positive)
    probe = q_all[:300]
    d_fcl = np.array([fcl_scene.env_distance(q) for q in probe])
    d_drake = scene.clearance(probe, influence=10.0, workers=1).environment
    both = (d_fcl > 1e-4) & (d_drake > 1e-4)
    row = {"scene": scene_name, "dof": scene.dof,
           "fcl_vs_drake_max_abs_m": float(np.abs(d_fcl[both] - d_drake[both]).max()) if both.any() else None,
           "fcl_vs_drake_collision_agreement": float(np.mean((d_fcl <= 0) == (d_drake <= 0))),
           "ms": {}}
    influence = scene.d_max * 1.5
    methods = {
        "drake_boolean": lambda q: scene.is_free(q),
        "drake_clearance": lambda q: scene.clearance(q, influence=influence),
        "fcl_collide": lambda q: [fcl_scene.collides(x) for x in q],
        "fcl_distance": lambda q: [fcl_scene.env_distance(x) for x in q],
    }
    for name, fn in methods.items():
        row["ms"][name] = {}
        fn(q_all[:10])  # warm-up
        for n in BATCHES:
            reps = repeats if n <= 1000 else max(1, repeats // 2)
            row["ms"][name][str(n)] = 1e3 * _median_time(lambda: fn(q_all[:n]), reps)
        print(f"{scene_name} {name}: " + ", ".join(f"{n}: {row['ms'][name][str(n)]:.1f} ms" for n in BATCHES), flush=True)
    row["ms"]["sadf"] = None
    return row


def to_markdown(rows: list[dict], head: str) -> str:
    lines = [head, "", "| scene | method | " + " | ".join(f"{n} cfg (ms)" for n in BATCHES) + " | cfg/s at 10,000 |",
             "|---|---|" + "---|" * (len(BATCHES) + 1)]
    for row in rows:
        for name, by_n in row["ms"].items():
            if by_n is None:
                lines.append(f"| {row['scene']} | {name} | " + " | ".join("-" for _ in BATCHES)
                             + " | not built yet (SADF issue) |")
                continue
            rate = 10000 / (by_n["10000"] / 1e3)
            lines.append(f"| {row['scene']} | {name} | " + " | ".join(f"{by_n[str(n)]:.3g}" for n in BATCHES)
                         + f" | {rate:,.0f} |")
    lines += ["", "python-fcl vs Drake (300 random configurations): "
              + "; ".join(f"{r['scene']}: max |d_fcl - d_drake| = {r['fcl_vs_drake_max_abs_m']:.1e} m, "
                          f"collision agreement {100 * r['fcl_vs_drake_collision_agreement']:.1f} %" for r in rows)]
    return "\n".join(lines) + "\n"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="*")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "collision_timing"))
    args = parser.parse_args()
    rows = [run(name, args.repeats) for name in (args.scenes or list_scenes("manipulator"))]
    head = (f"`python benchmarks/collision_timing.py` ({time.strftime('%Y-%m-%d %H:%M')}, commit {git_commit()}, "
            f"{machine_info()['processor']}, {machine_info()['cpu_count']} cores; median of {args.repeats} repeats)")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.with_suffix(".json").write_text(json.dumps({"machine": machine_info(), "git_commit": git_commit(),
                                                    "rows": rows}, indent=1))
    text = to_markdown(rows, head)
    out.with_suffix(".md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
