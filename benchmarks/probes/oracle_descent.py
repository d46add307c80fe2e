"""Probe: does the planner's descent rule pass the scene's doorways when the field is exact?

    python benchmarks/probes/oracle_descent.py [--scene se2_house_piano] [--pairs 200] [--model LABEL=PATH ...]

The descent of the planner steps each branch by ``alpha * S`` along -grad T and stops a branch whose gap
has not shrunk for ``patience`` iterations. Here the field is the grid's FMM solution itself
(``pc_drake.data.grid_times``: the exact Drake check and the speed model at every cell centre of the
normalized box, |grad T| = 1 / S* solved from the goal's cell): from the start, step by
``alpha * S*(cell)`` along the cell's -grad T* (central differences) until within ``tol`` of the goal,
with the planner's patience rule, then with no patience (``--max-iters``), and check the path with the
exact Drake check. If the exact field's descent solves the held-out pairs, the rule is sound and what
the learned field's plain descent misses is the field's; if it does not, the rule caps every field.

Beside it, the learned fields' plain descent (``PlannerConfig(adaptive=False, straight_first=False)``,
the tables' ``pc_noadapt``) on the same pairs: the shipped model and every ``--model``.

Output: ``benchmarks/results/oracle_descent.md`` (one section per scene, replaced when rerun).
"""

from __future__ import annotations

import argparse
import collections
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from pc_drake.data.grid_times import GridAnchorConfig, descent_directions, grid_cells_per_joint, grid_speeds, travel_times_from
from pc_drake.planning import PlannerConfig, TimeFieldPlanner, make_test_pairs
from pc_drake.provenance import git_commit
from pc_drake.scene import Scene

ROOT = Path(__file__).resolve().parents[2]
OUT = ROOT / "benchmarks" / "results" / "oracle_descent.md"


def cell_of(x: np.ndarray, cells: int) -> tuple:
    """The grid cell holding the normalized point ``x``."""
    return tuple(np.clip(np.floor((x + 0.5) * cells).astype(int), 0, cells - 1))


def oracle_descent(free, speed, T, xs, xg, *, alpha: float, tol: float, max_iters: int, patience: int | None):
    """Descend the grid field ``T`` (times to the goal's cell) from ``xs``: (path, outcome) with outcome
    'reached', 'stalled' (the patience rule) or 'iterations' (``max_iters`` spent)."""
    cells = free.shape[0]
    x, path = xs.copy(), [xs.copy()]
    best, best_it = np.linalg.norm(xg - x), 0
    for it in range(1, max_iters + 1):
        c = cell_of(x, cells)
        d = descent_directions(T, np.array([c]))[0]
        s = speed[c] if free[c] else 0.0
        x = np.clip(x + alpha * s * d, -0.5, 0.5)
        path.append(x.copy())
        gap = np.linalg.norm(xg - x)
        if gap < tol:
            path.append(xg.copy())
            return np.array(path), "reached"
        if gap < best - 0.25 * alpha:
            best, best_it = gap, it
        if patience is not None and it - best_it > patience:
            return np.array(path), "stalled"
    return np.array(path), "iterations"


def exact_rows(scene, free, speed, pairs, n, config: PlannerConfig, max_iters: int) -> dict[str, collections.Counter]:
    cells = free.shape[0]
    rows = {"exact field, planner's patience": collections.Counter(),
            f"exact field, no patience ({max_iters} steps)": collections.Counter()}
    for i in tqdm(range(n), desc=f"exact-field descent {scene.name}", unit="pair"):
        xs, xg = scene.to_normalized(pairs.q_start[i]), scene.to_normalized(pairs.q_goal[i])
        T = travel_times_from(free, speed, cell_of(xg, cells))
        start_cell = cell_of(xs, cells)
        for (label, counter), (patience, iters) in zip(rows.items(), [(config.patience, config.max_iters), (None, max_iters)]):
            if T is None or not np.isfinite(T[start_cell]):
                counter["not connected on the grid"] += 1
                continue
            path, outcome = oracle_descent(free, speed, T, xs, xg, alpha=config.alpha, tol=config.tol,
                                           max_iters=iters, patience=patience)
            if outcome == "reached":
                ok = bool(scene.paths_free([scene.from_normalized(path)])[0])
                outcome = "reached, free" if ok else "reached, collides"
            counter[outcome] += 1
    return rows


def learned_rows(scene, models: dict[str, Path | None], pairs, n) -> dict[str, collections.Counter]:
    rows = {}
    for label, path in models.items():
        planner = TimeFieldPlanner.load(scene, "pc", path=path, config=PlannerConfig(adaptive=False, straight_first=False))
        count = collections.Counter()
        for i in tqdm(range(n), desc=f"plain descent {label}", unit="pair"):
            r = planner.plan(pairs.q_start[i], pairs.q_goal[i])
            count["reached, free" if r.success else r.failure.name.lower()] += 1
        rows[f"learned: {label}"] = count
    return rows


def write(scene_name: str, section: list[str]) -> None:
    text = OUT.read_text() if OUT.exists() else "# The descent rule on exact fields\n"
    parts = text.split("\n## ")
    kept = [parts[0].rstrip()] + ["## " + p.rstrip() for p in parts[1:] if not p.startswith(scene_name + " ")]
    OUT.write_text("\n\n".join(kept + ["\n".join(section)]) + "\n")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", default="se2_house_piano")
    parser.add_argument("--pairs", type=int, default=200)
    parser.add_argument("--max-iters", type=int, default=3000)
    parser.add_argument("--model", action="append", default=[], metavar="LABEL=PATH")
    args = parser.parse_args()
    torch.set_num_threads(1)
    scene = Scene.load(args.scene)
    config = PlannerConfig()
    cells = grid_cells_per_joint(scene.dof, GridAnchorConfig().cells)
    free, speed = grid_speeds(scene, cells)
    pairs = make_test_pairs(scene, 1000, seed=12345)
    models: dict[str, Path | None] = {"shipped": None}
    for item in args.model:
        label, path = item.split("=", 1)
        models[label] = Path(path)
    rows = exact_rows(scene, free, speed, pairs, args.pairs, config, args.max_iters)
    rows.update(learned_rows(scene, models, pairs, args.pairs))
    outcomes = sorted({k for c in rows.values() for k in c})
    section = [f"## {scene.name} (commit {git_commit()})", "",
               "| descent | SR % | " + " | ".join(outcomes) + " |", "|---|---|" + "---|" * len(outcomes)]
    for label, c in rows.items():
        cells_of_row = " | ".join(str(c[o]) for o in outcomes)
        section.append(f"| {label} | {100.0 * c['reached, free'] / args.pairs:.1f} | {cells_of_row} |")
    section += ["", f"`python benchmarks/probes/oracle_descent.py --scene {scene.name} --pairs {args.pairs}"
                + "".join(f" --model {m}" for m in args.model) + f"`: the first {args.pairs} held-out pairs (seed 12345). "
                f"Exact field: the FMM times to the goal's cell on the {cells}-per-joint grid, one branch from the start, "
                f"steps of alpha * S* (alpha {config.alpha}, tol {config.tol}) along the cell's -grad T*, the planner's "
                f"patience ({config.patience} iterations without the gap shrinking by alpha / 4, at most {config.max_iters} "
                f"steps) or none; 'free': the path passes the exact Drake check. Learned: the planner's plain descent "
                "(no adaptive replanning, no straight segment first), every success passing the exact check. One torch thread."]
    write(scene.name, section)
    print("\n".join(section))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
