"""Random work cells from scene file to trained planner: training time, SR on random pairs and on
task queries, next to RRT-Connect's.

For each cell (``pc-drake cell SEED --out DIR``, then ``pc-drake train DIR/cell_SEED.yaml``), or any scene file, with
its model beside the scene file: the training's time (roadmap, data, fitting) and final speed loss
against the trivial field's from the manifest; then RRT-Connect (``--time-limit`` s per query),
the plain descent (``pc_noadapt``) and the default planner (``pc``) on ``--pairs`` random free pairs
(seed 12345) and on the cell's task queries (home to reach poses inside shelves and cages and back,
and between reach poses). Every success passes the harness's exact check. Run with nothing else on
the machine:

    python benchmarks/cells.py runs/cells/cell_0.yaml runs/cells/cell_1.yaml [--pairs 100]

Writes ``benchmarks/results/cells.{md,json}`` (merged: a cell's row replaces its older one; with ``--fresh``,
every older row of that cell).
"""

from __future__ import annotations

import argparse
import fcntl
import json
from pathlib import Path

import numpy as np

from pc_drake.benchmark.harness import LocalPlanners
from pc_drake.files import write_json_atomic, write_text_atomic
from pc_drake.model.io import default_model_path
from pc_drake.planning import make_test_pairs
from pc_drake.scene import Scene
from pc_drake.scene.cells import load_tasks

RESULTS = Path(__file__).resolve().parent / "results"
METHODS = ("rrt_connect", "pc_noadapt", "pc")


def _sr(records, mask=None) -> float:
    ok = np.array([r["success"] for r in records], dtype=bool)
    mask = np.ones(len(ok), dtype=bool) if mask is None else mask
    return float(ok[mask].mean()) if mask.any() else float("nan")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("cells", nargs="+", help="cell scene files, each trained (its model beside it)")
    parser.add_argument("--pairs", type=int, default=100)
    parser.add_argument("--time-limit", type=float, default=5.0)
    parser.add_argument("--out", default="cells", help="results file stem under benchmarks/results/ (default cells)")
    parser.add_argument("--fresh", action="store_true",
                        help="this run's cells replace every earlier row of the same cell, whatever folder it was "
                             "trained in (by default only the row of the same cell and folder)")
    args = parser.parse_args()
    rows = []
    for path in args.cells:
        scene = Scene.load(path)
        label = Path(path).resolve().parent.name  # the folder: two copies of a cell trained differently
        manifest = json.loads(default_model_path(scene, "pc").with_suffix(".json").read_text())
        t, road = manifest["training"], manifest.get("roadmap") or {}
        pairs = make_test_pairs(scene, args.pairs)
        tasks_file = Path(path).with_name(f"{scene.name}_tasks.json")
        names, t_start, t_goal = (load_tasks(tasks_file, scene) if tasks_file.is_file()
                                  else ([], np.zeros((0, scene.dof)), np.zeros((0, scene.dof))))
        planners = LocalPlanners(scene, time_limit=args.time_limit, seed=0, fmm_cells=0)
        records = {}
        for method in METHODS:
            records[method] = {
                "random": list(planners.plan(method, range(len(pairs.q_start)), pairs.q_start, pairs.q_goal)),
                "tasks": list(planners.plan(method, range(len(names)), t_start, t_goal)) if names else []}
            planners.close(method)
        spent = (road.get("build_s") or 0.0) + road.get("anchor_s", 0.0) + road.get("direction_s", 0.0)
        row = {"scene": scene.name, "label": label,
               "training_min": (spent + t["wall_time_s"] + (t.get("data_seconds") or 0.0)) / 60.0,
               "roadmap_min": (road.get("build_s") or 0.0) / 60.0, "data_min": (t.get("data_seconds") or 0.0) / 60.0,
               "steps": t["steps"], "final_speed_loss": t.get("final_speed_loss"),
               "trivial_speed_loss": t.get("trivial_speed_loss"), "pairs": len(pairs.q_start), "tasks": len(names),
               "challenging": int(pairs.challenging.sum())}
        for kind in ("random", "tasks"):
            solvable = np.array([r["success"] for r in records["rrt_connect"][kind]], dtype=bool)
            row[f"{kind}_rrt_solvable"] = int(solvable.sum())
            for method in METHODS:
                recs = records[method][kind]
                row[f"{kind}_{method}_sr"] = _sr(recs)
                row[f"{kind}_{method}_sr_solvable"] = _sr(recs, solvable)
                row[f"{kind}_{method}_median_ms"] = (1e3 * float(np.median([r["time_s"] for r in recs])) if recs
                                                     else float("nan"))
            row[f"{kind}_failed"] = [names[r["pair"]] if kind == "tasks" else r["pair"]
                                     for r in records["pc"][kind] if not r["success"]]
            row[f"{kind}_pc_pocket"] = sum(r["success"] and r["info"].get("stage") == "pocket"
                                           for r in records["pc"][kind])
        hard = pairs.challenging.astype(bool)  # the pairs whose straight segment collides
        solvable = np.array([r["success"] for r in records["rrt_connect"]["random"]], dtype=bool)
        row["challenging_rrt_solvable"] = int((hard & solvable).sum())
        for method in METHODS:
            row[f"challenging_{method}_sr"] = _sr(records[method]["random"], hard)
            row[f"challenging_{method}_sr_solvable"] = _sr(records[method]["random"], hard & solvable)
        rows.append(row)
        print(json.dumps({k: v for k, v in row.items() if not k.endswith("failed")}))
    RESULTS.mkdir(exist_ok=True)
    with open(RESULTS / f".{args.out}.lock", "w") as lock:  # two runs side by side merge their rows in turn
        fcntl.flock(lock, fcntl.LOCK_EX)
        _merge_and_write(rows, args)


def _merge_and_write(rows: list[dict], args) -> None:
    """This run's rows merged into ``benchmarks/results/OUT.json`` and its table written."""
    out = RESULTS / f"{args.out}.json"
    previous = json.loads(out.read_text()) if out.is_file() else []
    fresh = {(r["scene"], r.get("label")) for r in rows}  # rows of this run replace the same cell's older rows
    if args.fresh:
        scenes = {name for name, _ in fresh}
        fresh |= {(r["scene"], r.get("label")) for r in previous if r["scene"] in scenes}
    rows = [r for r in previous if (r["scene"], r.get("label")) not in fresh] + rows
    write_json_atomic(out, rows, indent=2)
    lines = ["# Random UR5 cells: scene file to trained planner", "",
             "| cell | training min (roadmap / data / total) | steps | final speed loss / trivial field's | "
             "random pairs: SR % RRT-Connect / plain descent / pc | pc on RRT-solvable | "
             "challenging pairs: SR % RRT-Connect / plain descent / pc | plain descent on RRT-solvable challenging | "
             "task queries: SR % RRT-Connect / plain descent / pc | pc on RRT-solvable tasks | "
             "pc successes by the pocket escape (random / tasks) | pc median ms (random / tasks) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    def pct(v):
        return "-" if v != v else f"{100 * v:.0f}"  # NaN: no queries of that kind

    def ms(v):
        return "-" if v != v else f"{v:.0f}"

    nan = float("nan")

    for r in rows:
        lines.append(
            f"| {r['scene']} ({r['label']}) | {r['roadmap_min']:.1f} / {r['data_min']:.1f} / {r['training_min']:.1f} | "
            f"{r['steps']:,} | "
            f"{r['final_speed_loss']:.3f} / {r['trivial_speed_loss']:.3f} | "
            f"{100 * r['random_rrt_connect_sr']:.0f} / {100 * r['random_pc_noadapt_sr']:.0f} / {100 * r['random_pc_sr']:.0f} "
            f"({r['pairs']}) | {pct(r['random_pc_sr_solvable'])} ({r['random_rrt_solvable']}) | "
            f"{pct(r.get('challenging_rrt_connect_sr', nan))} / {pct(r.get('challenging_pc_noadapt_sr', nan))} / "
            f"{pct(r.get('challenging_pc_sr', nan))} ({r['challenging']}) | "
            f"{pct(r.get('challenging_pc_noadapt_sr_solvable', nan))} ({r.get('challenging_rrt_solvable', '-')}) | "
            f"{pct(r['tasks_rrt_connect_sr'])} / {pct(r['tasks_pc_noadapt_sr'])} / {pct(r['tasks_pc_sr'])} "
            f"({r['tasks']}) | {pct(r['tasks_pc_sr_solvable'])} ({r['tasks_rrt_solvable']}) | "
            f"{r.get('random_pc_pocket', '-')} / {r.get('tasks_pc_pocket', '-')} | "
            f"{r['random_pc_median_ms']:.0f} / {ms(r['tasks_pc_median_ms'])} |")
    lines += ["", f"RRT-Connect (OMPL) {args.time_limit:g} s per query; random pairs: seed 12345, never seen in training; "
              "every success verified by the exact Drake path check; challenging pairs: the random pairs whose straight "
              "segment collides. Training: `pc-drake train CELL.yaml` with the "
              "settings in each manifest (the total: the roadmap's build, the data generation and the fitting, from the "
              "manifest). `python benchmarks/cells.py CELL.yaml ...`."]
    write_text_atomic(out.with_suffix(".md"), "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
