"""One table of the rigid-robot scenes: training (from the shipped manifests) and the benchmark
suites of ``benchmarks/suites.yaml``: ``rigid`` (every method but RRT* on 100 pairs),
``rigid_rrtstar`` (RRT* on the first 20 of them beside every other method) and ``rigid1000``
(RRT-Connect and the neural planners on 1,000 pairs), run by ``pc-drake bench-suite NAME``.

    python benchmarks/rigid_summary.py    # benchmarks/results/rigid/summary.{md,json}
"""

from __future__ import annotations

import json
from pathlib import Path

from pc_drake.benchmark.report import write_report

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results" / "rigid"
SCENES = ["se2_line_fixed", "se2_triangle_fixed", "se2_line_cluttered", "se2_triangle_cluttered",
          "se2_apartment_mobile_base", "se2_apartment_bear", "se3_apartment_bird",
          "se2_house_piano", "se2_house_toy_car", "se3_house_drone"]
PAPER = {"se2_line_fixed": "99.9 / 99.7", "se2_triangle_fixed": "100 / 100", "se2_line_cluttered": "99.8 / 99.5",
         "se2_triangle_cluttered": "99.6 / 99.1"}


def pct(x):
    return "-" if x is None else f"{100 * x:.1f}"


def load(path: Path):
    return json.loads(path.read_text()) if path.is_file() else None


def main() -> int:
    lines: list[str] = []
    rows: list[dict] = []
    emit = lines.append
    emit("| scene | dof | training (min, steps) | pc SR / CSR % (100 pairs) | pc, no adaptive | plain descent SR / CSR % "
          "(1,000 pairs) | pc SR / CSR % (1,000 pairs) | NTFields / P-NTFields SR % (1,000 pairs) | best baseline SR % | "
          "RRT* / pc SR %, length / best (first 20 pairs) | solvable pairs | pc length / best | pc median ms | paper SR / CSR |")
    emit("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for scene in SCENES:
        manifest = load(ROOT / "models" / scene / "pc.json")
        small = load(RESULTS / f"{scene}_all.json")
        big = load(RESULTS / f"{scene}_descent1000.json")
        pc1000 = load(RESULTS / f"{scene}_pc1000.json")
        star = load(RESULTS / f"{scene}_rrtstar20.json")
        if manifest is None:
            emit(f"| {scene} | | not trained | | | | | | | | | | | |")
            continue
        t = manifest["training"]
        train = f"{t['wall_time_s'] / 60:.1f}, {t['steps']:,}"
        scale = manifest["settings"]["model"]["fourier_scale"]
        if scale != 1.0:  # its recipe in benchmarks/trainings.yaml (suite rigid_pc)
            train += f", Fourier scale {scale:g}"
        if manifest["settings"].get("anchor_weight"):
            train += f", anchors {manifest['settings']['anchor_weight']:g}"
        cells = ["-"] * 9
        dof = "?"
        if small is not None:
            dof = small["dof"]
            m = small["methods"]
            pc, na = m.get("pc", {}).get("summary"), m.get("pc_noadapt", {}).get("summary")
            base = [(n, e["summary"]["sr"]) for n, e in m.items()
                    if n not in ("pc", "pc_noadapt", "ntfields", "pntfields") and "summary" in e]
            best = max(base, key=lambda x: x[1]) if base else None
            cells[0] = f"{pct(pc['sr'])} / {pct(pc['csr'])}" if pc else "-"
            cells[1] = f"{pct(na['sr'])} / {pct(na['csr'])}" if na else "-"
            cells[5] = f"{best[0]} {pct(best[1])}" if best else "-"
            cells[6] = f"{pc['solvable']} of {pc['pairs']}" if pc else "-"
            cells[7] = f"{pc['length_over_best']:.2f}" if pc and pc["length_over_best"] else "-"
            cells[8] = f"{pc['time_median_ms']:.1f}" if pc else "-"
        if pc1000 is not None and "summary" in pc1000["methods"].get("pc_noadapt", {}):
            big = pc1000  # the plain descent in the 1,000-pair table itself (older tables: a table of its own)
        if big is not None:
            b = big["methods"]["pc_noadapt"]["summary"]
            cells[2] = f"{pct(b['sr'])} / {pct(b['csr'])}"
        if pc1000 is not None:
            b = pc1000["methods"]["pc"]["summary"]
            cells[3] = f"{pct(b['sr'])} / {pct(b['csr'])}"
            nt = [pc1000["methods"].get(m, {}).get("summary") for m in ("ntfields", "pntfields")]
            if any(nt):
                cells[4] = " / ".join(pct(x["sr"]) if x else "-" for x in nt)
        star_cell = "-"
        if star is not None and "summary" in star["methods"].get("rrt_star", {}):
            a, b = star["methods"]["rrt_star"]["summary"], star["methods"]["pc"]["summary"]
            ratio = lambda x: "-" if x["length_over_best"] is None else f"{x['length_over_best']:.2f}"  # noqa: E731
            star_cell = f"{pct(a['sr'])} / {pct(b['sr'])}, {ratio(a)} / {ratio(b)}"
        cells.insert(6, star_cell)
        emit(f"| {scene} | {dof} | {train} | " + " | ".join(cells) + f" | {PAPER.get(scene, '92.6-99.8 (3D)')} |")
        rows.append({"scene": scene, "dof": dof, "training": train, "cells": cells, "paper": PAPER.get(scene, "92.6-99.8 (3D)"),
                     "sources": [f"{scene}_{k}.json" for k in ("all", "descent1000", "pc1000", "rrtstar20")
                                 if (RESULTS / f"{scene}_{k}.json").is_file()]})
    emit("")
    emit("Training: `pc-drake train-suite rigid_pc` (`benchmarks/trainings.yaml`: pc, one thread, 100,000 pairs; "
          "a Fourier scale in the column: trained with that input frequency scale, see "
          "`benchmarks/field_design.py`; anchors: with the roadmap's travel-time anchors at that weight, see "
          "`docs/global_structure.md`); benchmarks: `pc-drake bench-suite rigid`, `rigid_rrtstar` and `rigid1000` "
          "(10 s per query for the sampling planners; RRT*, "
          "which always spends its 10 s, on the first 20 of the 100 pairs only); every "
          "success verified by the exact Drake path check. Lengths are L2 over (m, rad) coordinates. "
          "`python benchmarks/rigid_summary.py`.")
    write_report(RESULTS / "summary", lines, rows, quiet=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
