"""The shipped models and how they scored, from their manifests (``models/<scene>/<method>.json``).

Per scene and method: the training (steps, wall time of the fitting, the data and the roadmap, and
their total; final loss and, where the manifest records it, the trivial field's loss on the same data)
and the evaluation the training ran on 100 held-out random
free pairs (seed 12345, every success verified by the exact Drake check): the plain descent and the
planner. Nothing is measured here; the figures are those the trainings recorded.

Results: ``benchmarks/results/shipped_models.{md,json}``.

    python benchmarks/shipped_models.py [--methods pc ntfields pntfields]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from pc_drake.benchmark.report import write_report
from pc_drake.data.roadmap import read_roadmap_info
from pc_drake.paths import SHIPPED_MODELS_DIR
from pc_drake.pipeline import TRAINING_COSTS
from pc_drake.scene import list_scenes

RESULTS = Path(__file__).resolve().parent / "results"


def roadmap_minutes(scene: str, manifest: dict) -> float | None:
    """The roadmap's share of the training time: what the training spent on it (build, anchors,
    direction anchors, Bellman tables) where it built one, else the build time recorded in the shipped
    ``roadmap.npz`` (built by ``pc-drake roadmap`` for a model trained without one); None without one."""
    info = manifest.get("roadmap") or {}
    if info.get("build_s") is not None:
        return sum(info.get(k) or 0.0 for k in ("build_s", "anchor_s", "direction_s", "bellman_s")) / 60.0
    path = SHIPPED_MODELS_DIR / scene / "roadmap.npz"
    if not path.is_file():
        return None
    built = read_roadmap_info(path).get("build_s")
    return None if built is None else built / 60.0


def row(scene: str, method: str, manifest: dict) -> dict:
    t, e = manifest.get("training") or {}, manifest.get("evaluation") or {}
    plain, planner = e.get("no_adaptive") or {}, e.get("adaptive") or {}
    # a refined model: the model it was warm-started from is part of its training (its steps, fitting and data)
    before = {k: v for k, v in (manifest.get("warm_start") or {}).items() if k in TRAINING_COSTS}
    fit = ((t.get("wall_time_s") or 0.0) + before.get("wall_time_s", 0.0)) / 60.0
    data = ((t.get("data_seconds") or 0.0) + before.get("data_seconds", 0.0)) / 60.0
    steps = None if t.get("steps") is None else t["steps"] + before.get("steps", 0)
    road = roadmap_minutes(scene, manifest) if method == "pc" else None
    return {"scene": scene, "method": method, "dof": (manifest.get("model_config") or {}).get("dof"),
            "steps": steps, "stages": 2 if before else 1, "wall_min": fit, "data_min": data, "roadmap_min": road,
            "total_min": fit + data + (road or 0.0),
            "final_loss": t.get("final_speed_loss", t.get("final_loss")), "trivial_loss": t.get("trivial_speed_loss"),
            "eval_pairs": e.get("pairs"), "descent_sr": plain.get("sr"), "descent_csr": plain.get("csr"),
            "planner_sr": planner.get("sr"), "planner_csr": planner.get("csr"),
            "trained_at": manifest.get("trained_at"), "git_commit": manifest.get("git_commit")}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--methods", nargs="+", default=["pc"])
    args = parser.parse_args()
    rows = []
    for scene in list_scenes():
        for method in args.methods:
            path = SHIPPED_MODELS_DIR / scene / f"{method}.json"
            if path.is_file():
                rows.append(row(scene, method, json.loads(path.read_text())))

    def pct(*values):
        return " / ".join("-" if v is None or v != v else f"{100 * v:.0f}" for v in values)

    lines = ["| scene | method | dof | steps | fitting wall (min) | data (min) | roadmap (min) | total (min) | "
             "final loss (trivial field) | plain descent SR / CSR % | planner SR / CSR % |", "|---" * 11 + "|"]
    for r in rows:
        loss = "-" if r["final_loss"] is None else f"{r['final_loss']:.3f}" + (
            f" ({r['trivial_loss']:.3f})" if r["trivial_loss"] is not None else "")
        steps = "-" if r["steps"] is None else f"{r['steps']:,}" + (" (2 stages)" if r["stages"] == 2 else "")
        road = "-" if r["roadmap_min"] is None else f"{r['roadmap_min']:.1f}"
        lines.append(f"| {r['scene']} | {r['method']} | {r['dof']} | {steps} | {r['wall_min']:.1f} | {r['data_min']:.1f} | "
                     f"{road} | {r['total_min']:.1f} | {loss} | "
                     f"{pct(r['descent_sr'], r['descent_csr'])} | {pct(r['planner_sr'], r['planner_csr'])} |")
    lines += ["", "From each shipped model's manifest (`models/<scene>/<method>.json`): the evaluation its training "
              "ran on 100 held-out random free pairs (seed 12345), every success verified by the exact Drake check "
              "(CSR: on the pairs whose straight segment collides; none on the manifold); \"planner\" is the planner "
              "of the training's time (adaptive replanning on). The fitting's wall time is the manifest's "
              "`training.wall_time_s`, the data's its `training.data_seconds`; the roadmap's is what the training "
              "spent on it (build and anchors) or, for a model trained without one, the build time recorded in the "
              "shipped `roadmap.npz` (`pc-drake roadmap`); the total is the three together, the time from a scene "
              "to its planner (each on this machine's 2 cores, at the time it was made). A model of two stages (a "
              "recipe with `refine` in `benchmarks/trainings.yaml`: warm-started from a first model) counts both "
              "stages' steps, fitting and data (the first's from its `warm_start` record). The trivial field's loss "
              "(speed 1 everywhere, on the same data) is recorded by the trainings made since it was added to the manifest. "
              "`python benchmarks/shipped_models.py`."]
    write_report(RESULTS / "shipped_models", lines, rows)


if __name__ == "__main__":
    main()
