"""SADF accuracy and speed against Drake's exact queries (paper: SADF tables).

For a trained ``models/<scene>/sadf.pt``: mean absolute error on held-out configurations
(all, and near obstacles: exact distance below d_max), collision agreement with Drake at the
d_min margin, the paper's alternative ground-truth definition (min over 1,024 dense surface
points of the point distance) against the exact geometric one, and the time per batch of
10 / 100 / 1,000 / 10,000 configurations against the exact clearance and the boolean check.

    python benchmarks/sadf_eval.py arm4_crafted [--configs 1000]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch

from pc_drake.sadf.train import load_sadf, point_definition_distance, sample_training_configs
from pc_drake.benchmark.report import write_report
from pc_drake.scene import Scene
from pc_drake.provenance import git_commit, machine_info

ROOT = Path(__file__).resolve().parents[1]


def _time(fn, repeats=3):
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return float(np.median(out))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="+")
    parser.add_argument("--configs", type=int, default=1000)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "sadf_eval"))
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    rows = []
    for name in args.scenes:
        scene = Scene.load(name)
        field = load_sadf(scene)
        rng = np.random.default_rng(2024)
        q = sample_training_configs(scene, args.configs, rng, scene.d_max)
        exact = np.minimum(scene.clearance(q, influence=0.3).environment, 0.3)
        pred = field.distance(q)
        near = exact < scene.d_max
        sub = q[:100]
        paper_def = point_definition_distance(scene, sub, field.shapes, 0.3)
        row = {"scene": name, "configs": args.configs,
               "mae_all_cm": 100 * float(np.abs(pred - exact).mean()),
               "mae_near_cm": 100 * float(np.abs(pred - exact)[near].mean()),
               "agreement_at_d_min": float(np.mean((pred >= scene.d_min) == (exact >= scene.d_min))),
               "agreement_is_free": float(np.mean(field.is_free(q) == (exact >= scene.d_min))),
               "paper_definition_vs_exact_mae_cm": 100 * float(np.abs(paper_def - exact[:100]).mean()),
               "ms": {}}
        qu = scene.sample_uniform(args.configs, rng)  # uniform held-out configurations too
        exact_u = scene.clearance(qu, influence=0.3).environment
        row["agreement_uniform"] = float(np.mean(field.is_free(qu) == (exact_u >= scene.d_min)))
        qt = scene.sample_uniform(10000, rng)
        for n in (10, 100, 1000, 10000):
            row["ms"][str(n)] = {
                "sadf": 1e3 * _time(lambda: field.distance(qt[:n])),
                "sadf_to_d_max": 1e3 * _time(lambda: field.distance(qt[:n], cutoff=scene.d_max)),
                "sadf_is_free": 1e3 * _time(lambda: field.is_free(qt[:n])),
                "exact_clearance": 1e3 * _time(lambda: scene.clearance(qt[:n], influence=scene.d_max * 1.5)),
                "boolean_check": 1e3 * _time(lambda: scene.is_free(qt[:n])),
            }
        t = row["ms"]["10000"]
        row["speedup_vs_exact_at_10000"] = t["exact_clearance"] / t["sadf"]
        row["speedup_to_d_max_vs_exact_at_10000"] = t["exact_clearance"] / t["sadf_to_d_max"]
        row["speedup_is_free_vs_boolean_at_10000"] = t["boolean_check"] / t["sadf_is_free"]
        rows.append(row)
        print(json.dumps(row, indent=1), flush=True)
    head = (f"`python benchmarks/sadf_eval.py {' '.join(args.scenes)}` ({time.strftime('%Y-%m-%d %H:%M')}, "
            f"commit {git_commit()}, {machine_info()['cpu_count']} cores, torch threads {args.threads})")
    lines = [head, "", "Held-out configurations concentrated near obstacles (as in training), and uniform ones; "
             "timings on 10,000 uniform "
             "configurations. *SADF to d_max*: distance clipped at d_max (what the speed model needs), links "
             "certainly beyond it skipped by the exact box bound; *SADF free*: the collision check at d_min the same "
             "way, against Drake's boolean check.", "",
             "| scene | MAE all (cm) | MAE near (cm) | agreement at d_min | agreement, is_free | agreement, uniform | "
             "paper definition vs exact MAE (cm) | "
             "10k cfg: SADF ms | SADF to d_max ms | exact clearance ms | speed-up (full / to d_max) | SADF free ms | "
             "boolean ms | speed-up |", "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        t = r["ms"]["10000"]
        lines.append(f"| {r['scene']} | {r['mae_all_cm']:.2f} | {r['mae_near_cm']:.2f} | {100 * r['agreement_at_d_min']:.1f} % | "
                     f"{100 * r['agreement_is_free']:.1f} % | {100 * r['agreement_uniform']:.1f} % | "
                     f"{r['paper_definition_vs_exact_mae_cm']:.2f} | {t['sadf']:.0f} | {t['sadf_to_d_max']:.0f} | "
                     f"{t['exact_clearance']:.0f} | {r['speedup_vs_exact_at_10000']:.2f}x / "
                     f"{r['speedup_to_d_max_vs_exact_at_10000']:.2f}x | {t['sadf_is_free']:.0f} | "
                     f"{t['boolean_check']:.0f} | {r['speedup_is_free_vs_boolean_at_10000']:.2f}x |")
    write_report(args.out, lines, rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
