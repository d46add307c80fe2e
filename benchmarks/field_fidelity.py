"""Field fidelity of the shipped time fields, without planning (``pc_drake.benchmark.fidelity``).

For every scene and every shipped model (pc, ntfields, pntfields; or the files given with
``--model LABEL=PATH``), the learned T(s, .) from 10 random free starts against:
FMM travel times on a grid with the scene's speed model (scenes of up to four joints) and the
roadmap's shortest-path travel times (every scene with a ``models/<scene>/roadmap.npz``).
Reported: median relative error and median Spearman rank correlation over the starts.

Results: ``benchmarks/results/field_fidelity.{md,json}`` (rows merged by scene and model).

    OMP_NUM_THREADS=1 python benchmarks/field_fidelity.py                     # every scene
    python benchmarks/field_fidelity.py se2_house_piano --model se2_house_piano:anchors=runs/anchors/se2_house_piano/pc.pt
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import torch

from pc_drake.benchmark.fidelity import MAX_FMM_DOF, fmm_fidelity, roadmap_fidelity
from pc_drake.benchmark.report import write_report
from pc_drake.data.roadmap import default_roadmap_path, load_roadmap
from pc_drake.model.io import default_model_path, load_time_field
from pc_drake.scene import Scene, list_scenes
from pc_drake.provenance import git_commit

OUT = Path(__file__).resolve().parent / "results" / "field_fidelity"
METHODS = ("pc", "ntfields", "pntfields")


def _fmt(v, digits=3):
    return "-" if v is None else f"{v:.{digits}f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("scenes", nargs="*", help="default: every built-in scene")
    parser.add_argument("--model", action="append", default=[], metavar="SCENE:LABEL=PATH",
                        help="evaluate this model file of SCENE too (LABEL in the table)")
    parser.add_argument("--starts", type=int, default=10)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    extra: dict[str, dict[str, str]] = {}
    for item in args.model:
        where, path = item.split("=", 1)
        scene_name, label = where.split(":", 1)
        extra.setdefault(scene_name, {})[label] = path
    mine = {}
    for name in args.scenes or list_scenes():
        scene = Scene.load(name)
        roadmap_file = default_roadmap_path(name)
        roadmap = load_roadmap(roadmap_file, scene) if roadmap_file.is_file() else None
        models = {m: default_model_path(name, m) for m in METHODS if default_model_path(name, m).is_file()}
        models.update({label: Path(p) for label, p in extra.get(name, {}).items()})
        for label, path in models.items():
            model, manifest = load_time_field(path, scene=scene)
            row = {"scene": name, "model": label, "file": str(path), "dof": scene.dof,
                   "trained": manifest.get("training", {}).get("wall_time_s"),
                   "anchors": manifest.get("settings", {}).get("anchor_weight", 0.0) if manifest.get("roadmap") else 0.0,
                   "date": time.strftime("%Y-%m-%d %H:%M"), "git_commit": git_commit()}
            if scene.dof <= MAX_FMM_DOF:
                row["fmm"] = fmm_fidelity(scene, model, starts=args.starts)
            if roadmap is not None:
                row["roadmap"] = roadmap_fidelity(roadmap, model, starts=args.starts)
            mine[(name, label)] = row
            print(name, label, {k: (row[k]["rel_error_median"], row[k]["spearman_median"])
                                for k in ("fmm", "roadmap") if k in row}, flush=True)
    path = OUT.with_suffix(".json")
    rows = {(r["scene"], r["model"]): r for r in (json.loads(path.read_text())["rows"] if path.is_file() else [])}
    rows.update(mine)
    lines = ["| scene | dof | model | anchors | FMM rel. error | FMM Spearman | roadmap rel. error | roadmap Spearman | "
             "commit |", "|---|---|---|---|---|---|---|---|---|"]
    for r in sorted(rows.values(), key=lambda r: (r["scene"], r["model"])):
        f, g = r.get("fmm") or {}, r.get("roadmap") or {}
        lines.append(f"| {r['scene']} | {r['dof']} | {r['model']} | {r['anchors']:g} | {_fmt(f.get('rel_error_median'))} | "
                     f"{_fmt(f.get('spearman_median'))} | {_fmt(g.get('rel_error_median'))} | "
                     f"{_fmt(g.get('spearman_median'))} | {r['git_commit']} |")
    lines += ["", f"Median over {args.starts} random free starts (seed 777) of the median relative error |T - T*| / T* "
              "and of Spearman's rank correlation between the learned T(s, .) and the reference T*(s, .): FMM on a "
              "grid of about 250,000 cells with the scene's speed model (up to 4 joints), and the roadmap's shortest "
              "paths (`models/<scene>/roadmap.npz`). `python benchmarks/field_fidelity.py`."]
    write_report(OUT, lines, list(rows.values()))


if __name__ == "__main__":
    main()
