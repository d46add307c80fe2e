"""Time-field design probe: network variants trained for the same number of steps on one scene.

Every variant is the shipped recipe (method ``pc``, 100,000 pairs, constraints on for the second
half) with a few network settings changed; all are planned on the same held-out pairs (the
training's own evaluation, seed 12345), with and without adaptive replanning, every success
verified by the exact Drake path check. Rows carry the wall time, so equal steps and equal
minutes can both be read off. Models go to ``runs/field_design/<scene>/<variant>.pt``; results to
``benchmarks/results/field_design_<scene>.{json,md}``, merged with earlier rows (two copies can
probe different variants side by side, one torch thread each).

    OMP_NUM_THREADS=1 nohup python benchmarks/field_design.py se2_line_cluttered \
        --variants base fourier3 --steps 2000 > runs/field_design.log 2>&1 &
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from pc_drake.benchmark.report import write_report
from pc_drake.model.time_field import TimeField, TimeFieldConfig
from pc_drake.paths import DATA_HOME
from pc_drake.scene import Scene
from pc_drake.pipeline import train

RESULTS = Path(__file__).resolve().parent / "results"

VARIANTS: dict[str, dict] = {
    "base": {},
    "fourier3": {"model": {"fourier_scale": 3.0}},
    "fourier6": {"model": {"fourier_scale": 6.0}},
    "fourier10": {"model": {"fourier_scale": 10.0}},
    "fourier6_f64": {"model": {"fourier_scale": 6.0, "fourier_features": 64}},
    "fourier3_f64": {"model": {"fourier_scale": 3.0, "fourier_features": 64}},
    "fourier3_w128": {"model": {"fourier_scale": 3.0, "width": 128}},
    "fourier6_w128": {"model": {"fourier_scale": 6.0, "width": 128}},
    "fourier3_deep": {"model": {"fourier_scale": 3.0, "encoder_blocks": 3, "generator_blocks": 3}},
}


def _describe(settings: dict) -> str:
    flat = [f"{k}={v}" for section in settings.values() for k, v in section.items()]
    return ", ".join(flat) or "shipped design"


def _ms(row: dict) -> str:
    if "ms_adaptive" not in row:  # rows written before the times were recorded
        return "-"
    return f"{row['ms_adaptive']:.0f}, {row['ms_plain']:.1f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("scene")
    parser.add_argument("--variants", nargs="+", default=["base", "fourier3"], choices=sorted(VARIANTS))
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--pairs", type=int, default=200, help="held-out pairs planned per variant")
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    scene = Scene.load(args.scene)
    out = RESULTS / f"field_design_{scene.name}"
    for name in args.variants:
        settings = {**VARIANTS[name], "threads": args.threads, "eval_pairs": args.pairs}
        path, manifest = train(scene, "pc", steps=args.steps, overrides=settings,
                               out=DATA_HOME / "runs" / "field_design" / scene.name / f"{name}.pt",
                               run_dir=DATA_HOME / "runs" / "field_design" / scene.name / name)
        ev = manifest["evaluation"]
        row = {"variant": name, "settings": _describe(VARIANTS[name]), "steps": manifest["training"]["steps"],
               "minutes": manifest["training"]["wall_time_s"] / 60,
               "parameters": TimeField(TimeFieldConfig(**manifest["settings"]["model"])).num_parameters(),
               "git_commit": manifest["git_commit"],
               "sr": ev["adaptive"]["sr"], "csr": ev["adaptive"]["csr"],
               "sr_plain": ev["no_adaptive"]["sr"], "csr_plain": ev["no_adaptive"]["csr"],
               "pairs": ev["pairs"], "challenging": ev["adaptive"]["challenging"],
               "ms_adaptive": ev["adaptive"]["time_mean_ms"], "ms_plain": ev["no_adaptive"]["time_mean_ms"]}
        rows = []
        if out.with_suffix(".json").exists():  # re-read: another copy may have written meanwhile
            rows = [r for r in json.loads(out.with_suffix(".json").read_text())["rows"]
                    if not (r["variant"] == name and r["steps"] == row["steps"] and r["pairs"] == row["pairs"])]
        rows.append(row)
        rows.sort(key=lambda r: (r["steps"], list(VARIANTS).index(r["variant"]) if r["variant"] in VARIANTS else 99))
        lines = [f"# Time-field design probe on {scene.name}", "",
                 "`python benchmarks/field_design.py SCENE --variants ... --steps N` (method pc, 100,000 pairs, "
                 "one torch thread; minutes depend on the load of the other core). SR / CSR on the same held-out "
                 "pairs, every success verified by the exact Drake check.", "",
                 "| variant | settings | parameters | steps | minutes | SR / CSR % adaptive | SR / CSR % plain descent | "
                 "ms / query adaptive, plain | pairs |",
                 "|---|---|---|---|---|---|---|---|---|"]
        for r in rows:
            lines.append(f"| {r['variant']} | {r['settings']} | {r['parameters']:,} | {r['steps']:,} | {r['minutes']:.1f} | "
                         f"{100 * r['sr']:.1f} / {100 * r['csr']:.1f} | {100 * r['sr_plain']:.1f} / "
                         f"{100 * r['csr_plain']:.1f} | {_ms(r)} | {r['pairs']} |")
        write_report(out, lines, rows)


if __name__ == "__main__":
    main()
