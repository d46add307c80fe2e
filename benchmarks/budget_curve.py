"""Budget or method? SR against training wall time, the shipped recipe unchanged.

For a scene, pc is trained with the recipe of its shipped model (``models/<scene>/pc.json``:
network, data, threads; the paper's losses, no roadmap anchors unless ``--anchors``) for each
budget in ``--minutes``, into ``runs/budget/<scene>/<label>/`` (resumable: a finished model is
reused). Each model is then scored on the benchmark's 1,000-pair set (seed 12345, never seen in
training): the plain descent on all 1,000 pairs, the full planner (descent, adaptive rounds,
roadmap route) and the paper's planner on the first ``--planner-pairs``, every success verified
by the exact Drake check; and its field fidelity (``pc_drake.benchmark.fidelity``, FMM on up to
four joints). The shipped model is the row "shipped".

Results: ``benchmarks/results/budget_<scene>.{md,json,png}``.

    OMP_NUM_THREADS=1 python benchmarks/budget_curve.py se2_line_cluttered --minutes 5 20
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch

from pc_drake.benchmark import verify
from pc_drake.benchmark.fidelity import MAX_FMM_DOF, fmm_fidelity, roadmap_fidelity
from pc_drake.benchmark.report import write_report
from pc_drake.data.roadmap import default_roadmap_path, load_roadmap
from pc_drake.model.io import default_model_path
from pc_drake.paths import DATA_HOME
from pc_drake.planning import PlannerConfig, TimeFieldPlanner, make_test_pairs
from pc_drake.scene import Scene
from pc_drake.pipeline import train
from pc_drake.provenance import git_commit

RESULTS = Path(__file__).resolve().parent / "results"
RECIPE_KEYS = ("batch_size", "lr", "lr_min", "weight_decay", "warmup_steps", "lambda_m", "lambda_o", "constraint_start",
               "constraint_batch", "threads", "seed", "data", "model", "steps")


def shipped_recipe(scene_name: str, anchors: bool) -> dict:
    settings = json.loads(default_model_path(scene_name, "pc").with_suffix(".json").read_text())["settings"]
    recipe = {k: settings[k] for k in RECIPE_KEYS if k in settings}
    recipe["model"] = {k: v for k, v in recipe["model"].items() if k != "dof"}
    # the budget binds, not the recipe's step cap (20,000 for the 2D maps: an 80-minute budget would
    # otherwise stop at that cap after about 40 minutes)
    recipe["steps"] = 10_000_000
    recipe["anchor_weight"] = 0.5 if anchors else 0.0
    recipe["build_roadmap"] = anchors  # the paper's recipe spends nothing on a roadmap (the planner uses the shipped one)
    return recipe


def score(scene, model_path: Path | None, pairs, planner_pairs: int, roadmap) -> dict:
    row = {}
    descent = TimeFieldPlanner.load(scene, "pc", path=model_path, config=PlannerConfig(adaptive=False, straight_first=False))
    ok = []
    for qs, qg in zip(pairs.q_start, pairs.q_goal):  # one query at a time, as the benchmark harness plans
        r = descent.plan(qs, qg)
        ok.append(r.success and verify(scene, r.path, qs, qg)[0])
    row["descent_sr"] = float(np.mean(ok))
    for label, config in (("planner", PlannerConfig()), ("paper_planner", PlannerConfig.paper())):
        planner = TimeFieldPlanner(scene, descent.model, config, roadmap=roadmap)
        good, times = [], []
        for i in range(planner_pairs):
            t0 = time.perf_counter()
            r = planner.plan(pairs.q_start[i], pairs.q_goal[i])
            times.append(time.perf_counter() - t0)
            good.append(r.success and verify(scene, r.path, pairs.q_start[i], pairs.q_goal[i])[0])
        row[f"{label}_sr"] = float(np.mean(good))
        row[f"{label}_time_median_ms"] = float(np.median(times) * 1e3)
    if scene.dof <= MAX_FMM_DOF:
        f = fmm_fidelity(scene, descent.model, starts=10)
        row["fmm_rel_error"], row["fmm_spearman"] = f["rel_error_median"], f["spearman_median"]
    if roadmap is not None:
        f = roadmap_fidelity(roadmap, descent.model, starts=10)
        row["roadmap_rel_error"], row["roadmap_spearman"] = f["rel_error_median"], f["spearman_median"]
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("scene")
    parser.add_argument("--minutes", type=float, nargs="+", default=[5, 10, 20, 40, 80])
    parser.add_argument("--anchors", action="store_true", help="train with the roadmap anchors (anchor_weight 0.5)")
    parser.add_argument("--planner-pairs", type=int, default=200)
    parser.add_argument("--score-threads", type=int, default=1)
    args = parser.parse_args()
    scene = Scene.load(args.scene)
    pairs = make_test_pairs(scene, 1000, seed=12345)
    roadmap_file = default_roadmap_path(scene.name)
    roadmap = load_roadmap(roadmap_file, scene) if roadmap_file.is_file() else None
    out = RESULTS / f"budget_{scene.name}"
    rows = {r["label"]: r for r in (json.loads(out.with_suffix(".json").read_text())["rows"]
                                    if out.with_suffix(".json").is_file() else [])}
    tag = "anchors" if args.anchors else "paper"
    jobs = [("shipped", None)] + [(f"{tag}_{m:g}min", m) for m in args.minutes]
    for label, minutes in jobs:
        if label in rows:
            continue
        path = None
        wall = json.loads(default_model_path(scene.name, "pc").with_suffix(".json").read_text())["training"]["wall_time_s"]
        if minutes is not None:
            folder = DATA_HOME / "runs" / "budget" / scene.name / label
            path = folder / "pc.pt"
            if not path.is_file():
                train(scene, "pc", minutes=minutes, overrides=shipped_recipe(scene.name, args.anchors),
                      out=path, run_dir=folder / "run", resume=(folder / "run" / "checkpoint.pt").is_file())
            wall = json.loads(path.with_suffix(".json").read_text())["training"]["wall_time_s"]
        torch.set_num_threads(args.score_threads)
        row = {"label": label, "recipe": tag if minutes is not None else "shipped", "budget_min": minutes,
               "train_wall_min": wall / 60.0, "model": str(path or default_model_path(scene.name, "pc")),
               "pairs": len(pairs.q_start), "planner_pairs": args.planner_pairs,
               **score(scene, path, pairs, args.planner_pairs, roadmap),
               "date": time.strftime("%Y-%m-%d %H:%M"), "git_commit": git_commit()}
        rows[label] = row
        print(row, flush=True)
        _report(out, scene, rows)


def _report(out: Path, scene, rows: dict) -> None:
    ordered = sorted(rows.values(), key=lambda r: (r["recipe"] != "shipped", r["recipe"], r["train_wall_min"]))
    lines = ["| model | recipe | training wall (min) | plain descent SR % (1,000 pairs) | planner SR % | paper's planner SR % | "
             "planner / paper ms (median) | FMM rel. error / Spearman | roadmap rel. error / Spearman |",
             "|---|---|---|---|---|---|---|---|---|"]

    def pair(r, a, b):
        return "-" if r.get(a) is None else f"{r[a]:.3f} / {r[b]:.3f}"

    for r in ordered:
        lines.append(f"| {r['label']} | {r['recipe']} | {r['train_wall_min']:.1f} | {100 * r['descent_sr']:.1f} | "
                     f"{100 * r['planner_sr']:.1f} | {100 * r['paper_planner_sr']:.1f} | "
                     f"{r['planner_time_median_ms']:.0f} / {r['paper_planner_time_median_ms']:.0f} | "
                     f"{pair(r, 'fmm_rel_error', 'fmm_spearman')} | {pair(r, 'roadmap_rel_error', 'roadmap_spearman')} |")
    first = ordered[0]
    lines += ["", f"{scene.name}: plain descent on the 1,000 benchmark pairs (seed 12345), the planners on the first "
              f"{first['planner_pairs']}; every success verified by the exact Drake check. Trained with the shipped "
              "model's recipe (one thread; `python benchmarks/budget_curve.py`); each budget is its own training (the "
              "learning-rate schedule spans the budget). Timings: one thread, with other work on the second core."]
    write_report(out, lines, ordered, quiet=True)
    _plot(out.with_suffix(".png"), scene.name, ordered)


def _plot(path: Path, name: str, rows: list[dict]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for recipe, marker in (("paper", "o"), ("anchors", "s")):
        rs = sorted((r for r in rows if r["recipe"] == recipe), key=lambda r: r["train_wall_min"])
        if not rs:
            continue
        t = [r["train_wall_min"] for r in rs]
        ax.plot(t, [100 * r["descent_sr"] for r in rs], marker=marker, label=f"{recipe}: plain descent")
        ax.plot(t, [100 * r["planner_sr"] for r in rs], marker=marker, linestyle="--", label=f"{recipe}: planner")
        ax.plot(t, [100 * r["paper_planner_sr"] for r in rs], marker=marker, linestyle=":",
                label=f"{recipe}: paper's planner")
    for r in rows:
        if r["recipe"] == "shipped":
            ax.scatter([r["train_wall_min"]] * 3, [100 * r["descent_sr"], 100 * r["planner_sr"], 100 * r["paper_planner_sr"]],
                       color="k", marker="x", label="shipped model", zorder=5)
    ax.set_xlabel("training wall time (min, one thread)")
    ax.set_ylabel("SR % (held-out pairs)")
    ax.set_ylim(0, 101)
    ax.set_title(f"{name}: SR against training budget")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    main()
