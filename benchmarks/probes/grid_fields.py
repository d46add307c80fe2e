"""Probe: is the piano's plain descent limited by the field's values or by how it is descended?

    python benchmarks/probes/grid_fields.py [--scene se2_house_piano] [--fit-minutes 8] [--pairs 200]
        [--model LABEL=PATH ...]

1. Fits the scene's network (the shipped model's shape) by regression alone on the grid's FMM travel
   times (``pc_drake.data.grid_times.grid_anchors``: no PDE loss), ``--fit-minutes`` on one thread,
   and saves it under ``runs/grid_fields/`` (skip with ``--fit-minutes 0``).
2. For that field, the shipped one and every ``--model``: the median relative error of T against the
   FMM times of grid anchors drawn from other sources (seed 99, never fitted), and plain descent
   (``PlannerConfig(adaptive=False)``) on the first ``--pairs`` held-out pairs (seed 12345), each
   query's outcome: the straight segment, a converged descent that passes the exact check, a
   converged descent whose path collides, a descent that stalled.

Output: ``benchmarks/results/grid_fields.md``.
"""

from __future__ import annotations

import argparse
import collections
import math
import shutil
import time
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from pc_drake.data.grid_times import GridAnchorConfig, grid_anchors
from pc_drake.model.io import default_model_path, load_time_field, save_time_field
from pc_drake.model.time_field import TimeField
from pc_drake.planning import PlannerConfig, TimeFieldPlanner, make_test_pairs
from pc_drake.provenance import git_commit
from pc_drake.scene import Scene

ROOT = Path(__file__).resolve().parents[2]


def fit_by_regression(scene: Scene, minutes: float, out: Path) -> Path:
    """The shipped network's shape fitted to grid FMM times alone (relative squared error)."""
    shipped, _ = load_time_field(default_model_path(scene.name), scene=scene)
    data = grid_anchors(scene, GridAnchorConfig(seed=0))
    model = TimeField(shipped.config)
    opt = torch.optim.Adam(model.parameters(), lr=2e-3)
    xs, xg, tt = (torch.from_numpy(a) for a in (data.xs, data.xg, data.time))
    gen = torch.Generator().manual_seed(0)
    t0, step = time.time(), 0
    bar = tqdm(desc="regression fit", unit="step")
    while time.time() - t0 < minutes * 60:
        frac = min(1.0, (time.time() - t0) / (minutes * 60))
        for group in opt.param_groups:
            group["lr"] = 5e-5 + 0.5 * (2e-3 - 5e-5) * (1 + math.cos(math.pi * frac))
        idx = torch.randint(0, len(tt), (4096,), generator=gen)
        loss = (((model.travel_time(xs[idx], xg[idx]) - tt[idx]) / tt[idx]) ** 2).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
        step += 1
        bar.update()
        if step % 100 == 0:
            bar.set_postfix(loss=f"{loss.item():.4f}")
    bar.close()
    path = save_time_field(out / "pc.pt", model, scene=scene, method="pc",
                           manifest={"training": {"steps": step, "wall_time_s": time.time() - t0,
                                                  "final_loss": float(loss), "recipe": "grid FMM regression, no PDE"}})
    shutil.copy(default_model_path(scene.name).with_name("roadmap.npz"), out / "roadmap.npz")
    return path


def value_error(model, reference) -> float:
    with torch.no_grad():
        T = model.travel_time(torch.from_numpy(reference.xs), torch.from_numpy(reference.xg)).numpy()
    return float(np.median(np.abs(T - reference.time) / reference.time))


def outcomes(scene: Scene, path: Path | None, pairs, n: int) -> collections.Counter:
    planner = TimeFieldPlanner.load(scene, "pc", path=path, config=PlannerConfig(adaptive=False))
    count = collections.Counter()
    for i in tqdm(range(n), desc=f"descent {path or 'shipped'}", unit="pair"):
        r = planner.plan(pairs.q_start[i], pairs.q_goal[i])
        count[r.stage if r.success else r.failure.name.lower()] += 1
    return count


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", default="se2_house_piano")
    parser.add_argument("--fit-minutes", type=float, default=8.0)
    parser.add_argument("--pairs", type=int, default=200)
    parser.add_argument("--model", action="append", default=[], metavar="LABEL=PATH")
    args = parser.parse_args()
    torch.set_num_threads(1)
    scene = Scene.load(args.scene)
    models: dict[str, Path | None] = {"shipped (PDE)": None}
    if args.fit_minutes > 0:
        models["FMM regression, no PDE"] = fit_by_regression(scene, args.fit_minutes, ROOT / "runs" / "grid_fields" / scene.name)
    for item in args.model:
        label, path = item.split("=", 1)
        models[label] = Path(path)
    reference = grid_anchors(scene, GridAnchorConfig(seed=99, sources=20, goals=2500), progress=False)
    pairs = make_test_pairs(scene, 1000, seed=12345)
    lines = [f"# Field values against descent on {scene.name} (commit {git_commit()})", "",
             "| model | T median relative error vs FMM | straight | descent | collides | stalled | plain descent SR % |",
             "|---|---|---|---|---|---|---|"]
    for label, path in models.items():
        model, _ = load_time_field(path or default_model_path(scene.name), scene=scene)
        c = outcomes(scene, path, pairs, args.pairs)
        sr = 100.0 * (c["straight"] + c["descent"]) / args.pairs
        lines.append(f"| {label} | {value_error(model, reference):.3f} | {c['straight']} | {c['descent']} | "
                     f"{c['collides']} | {c['stalled']} | {sr:.1f} |")
    lines += ["", f"`python benchmarks/probes/grid_fields.py --scene {args.scene} --fit-minutes {args.fit_minutes:g} "
              f"--pairs {args.pairs}" + "".join(f" --model {m}" for m in args.model) + "`: the first "
              f"{args.pairs} held-out pairs (seed 12345), plain descent with the straight segment first, every "
              "success passing the exact Drake check; the relative error over 50,000 pairs of grid cells from 20 "
              "FMM sources that no field was fitted to (seed 99). One torch thread."]
    out = ROOT / "benchmarks" / "results" / "grid_fields.md"
    out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
