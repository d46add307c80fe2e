"""The 1,000-pair tables of every planning scene in one table: pc with its roadmap tier against
the same tables before it (read from git at ``--before``), RRT-Connect on every pair.

Reads ``benchmarks/results/bench1000_<scene>.json`` (manipulators) and
``benchmarks/results/rigid/<scene>_pc1000.json`` (rigid robots); writes
``benchmarks/results/global_summary.{md,json}`` and the README's compact ``global_headline.{md,json}``.

    python benchmarks/global_summary.py --before 35db31f
"""

from __future__ import annotations

import argparse
import json
import subprocess
from pathlib import Path

from pc_drake.benchmark.report import write_report

ROOT = Path(__file__).resolve().parent
RESULTS = ROOT / "results"
MANIPULATORS = ["arm4_crafted", "arm6_crafted", "ur5_single_cabinet", "ur5_dual_cabinet"]
RIGID = ["se2_line_fixed", "se2_triangle_fixed", "se2_line_cluttered", "se2_triangle_cluttered",
         "se2_apartment_mobile_base", "se2_apartment_bear", "se3_apartment_bird", "se2_house_piano",
         "se2_house_toy_car", "se3_house_drone"]
PAPER = {"arm4_crafted": "99.4 / 97.3", "arm6_crafted": "99.8 / 98.7", "ur5_single_cabinet": "99.6 / 96.0",
         "ur5_dual_cabinet": "97.9 / 87.9", "se2_line_fixed": "99.9 / 99.7", "se2_triangle_fixed": "100 / 100",
         "se2_line_cluttered": "99.8 / 99.5", "se2_triangle_cluttered": "99.6 / 99.1"}
TARGET = {**{s: 0.99 for s in MANIPULATORS}, **{s: 0.97 for s in RIGID}}


def table_path(scene: str) -> Path:
    return RESULTS / (f"bench1000_{scene}.json" if scene in MANIPULATORS else f"rigid/{scene}_pc1000.json")


def _before(scene: str, rev: str) -> dict | None:
    rel = table_path(scene).relative_to(ROOT.parent)
    out = subprocess.run(["git", "show", f"{rev}:{rel}"], capture_output=True, text=True, cwd=ROOT.parent)
    return json.loads(out.stdout) if out.returncode == 0 else None


def _pct(v):
    return "-" if v is None else f"{100 * v:.1f}"


def _num(v, digits=3):
    return "-" if v is None else f"{v:.{digits}g}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--before", default="35db31f", help="git revision of the tables before the roadmap tier")
    args = parser.parse_args()
    rows = []
    for scene in MANIPULATORS + RIGID:
        path = table_path(scene)
        if not path.is_file():
            continue
        res = json.loads(path.read_text())
        m = res["methods"]
        pc = m.get("pc", {}).get("summary")
        if pc is None:
            continue
        old = _before(scene, args.before)
        old_pc = (old or {}).get("methods", {}).get("pc", {}).get("summary") or {}
        rrt = m.get("rrt_connect", {}).get("summary") or {}
        descent = (m.get("pc_noadapt") or {}).get("summary") or {}
        old_descent_table = RESULTS / f"rigid/{scene}_descent1000.json"
        if not descent and old_descent_table.is_file():
            descent = json.loads(old_descent_table.read_text())["methods"]["pc_noadapt"]["summary"]
        rows.append({
            "scene": scene, "dof": res["dof"], "pairs": res["pairs"], "commit": res.get("git_commit"),
            "pc_sr": pc["sr"], "pc_csr": pc["csr"], "pc_sr_solvable": pc["sr_solvable"],
            "pc_csr_solvable": pc["csr_solvable"], "solvable": pc["solvable"], "stages": pc.get("stages"),
            "pc_time_median_ms": pc["time_median_ms"], "pc_time_p95_ms": pc["time_p95_ms"],
            "pc_length_over_best_median": pc.get("length_over_best_median"),
            "before_sr": old_pc.get("sr"), "before_time_median_ms": old_pc.get("time_median_ms"),
            "descent_sr": descent.get("sr"), "rrt_connect_sr": rrt.get("sr"),
            "rrt_connect_time_median_ms": rrt.get("time_median_ms"), "target": TARGET[scene],
            "paper": PAPER.get(scene, "92.6-99.8 (3D)" if scene.startswith(("se2_apartment", "se2_house", "se3"))
                               else "-"),
        })
    lines = ["| scene | dof | pc SR / CSR % | pc SR / CSR % on solvable | target | plain descent SR % | "
             "solved by straight / descent / adaptive / roadmap / global / pocket | pc SR % before | RRT-Connect SR % | "
             "pc median ms (before) | RRT-Connect median ms | pc length / best (median) | paper SR / CSR |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        st = r["stages"] or {}
        met = "met" if r["pc_sr_solvable"] is not None and r["pc_sr_solvable"] >= r["target"] else "**missed**"
        ratio = (r["pc_time_median_ms"] / r["before_time_median_ms"]) if r["before_time_median_ms"] else None
        by_stage = " / ".join(str(st.get(k, 0)) for k in ("straight", "descent", "adaptive", "roadmap", "global", "pocket"))
        lines.append(
            f"| {r['scene']} | {r['dof']} | {_pct(r['pc_sr'])} / {_pct(r['pc_csr'])} | "
            f"{_pct(r['pc_sr_solvable'])} / {_pct(r['pc_csr_solvable'])} ({r['solvable']}) | "
            f">= {100 * r['target']:.0f}: {met} | {_pct(r['descent_sr'])} | {by_stage} | "
            f"{_pct(r['before_sr'])} | {_pct(r['rrt_connect_sr'])} | {_num(r['pc_time_median_ms'])} "
            f"({_num(r['before_time_median_ms'])}{'' if ratio is None else f', x{ratio:.2f}'}) | "
            f"{_num(r['rrt_connect_time_median_ms'])} | {_num(r['pc_length_over_best_median'])} | {r['paper']} |")
    lines += ["", "1,000 random free pairs per scene (seed 12345, never seen in training); every success verified by the "
              "exact Drake path check. \"Solvable\" for pc: the pairs that RRT-Connect (10 s rigid, 5 s manipulators) or "
              "another method of the table solved (not pc's own planners: pc_noadapt / pc_paper), count in brackets. "
              f"\"Before\": the same table at commit {args.before} (pc with the paper's rounds and the global round, "
              "no roadmap). pc's times were measured alone on the machine "
              "(`pc-drake bench-suite manipulators1000|rigid1000 --methods ntfields pntfields pc_noadapt pc_paper pc`, "
              "one thread); "
              "every 'before' time was taken with two to four jobs sharing the two cores (up to "
              "2.7x an idle machine's), so the ratios flatter pc: the speed-up measured side by "
              "side on an idle machine is in `benchmarks/results/latency.md` (single queries, against the planner "
              "before the fast path) and `benchmarks/results/tier_latency.md` (the roadmap tier). "
              "`python benchmarks/global_summary.py`."]
    write_report(RESULTS / "global_summary", lines, rows)
    _headline(rows)


def _headline(rows: list[dict]) -> None:
    """The README's compact table: what the planner and the field score now, beside RRT-Connect and the paper."""
    lines = ["| scene | dof | pc SR / CSR % | pc SR / CSR % on solvable pairs | plain descent SR % | RRT-Connect SR % | "
             "pc length / best (median) | paper SR / CSR |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['scene']} | {r['dof']} | {_pct(r['pc_sr'])} / {_pct(r['pc_csr'])} | "
                     f"{_pct(r['pc_sr_solvable'])} / {_pct(r['pc_csr_solvable'])} | {_pct(r['descent_sr'])} | "
                     f"{_pct(r['rrt_connect_sr'])} | {_num(r['pc_length_over_best_median'])} | {r['paper']} |")
    lines += ["", "1,000 random free pairs per scene (seed 12345, never seen in training), RRT-Connect on every pair; every "
              "success verified by the exact Drake path check. pc is the default planner (straight segment, "
              "descent, roadmap tier); the plain descent is the field alone. \"Solvable\": the pairs that RRT-Connect or another "
              "method of the table solved; random free pairs can lie in different connected components, which no "
              "planner joins. The paper's figures are its own scenes' (3D rooms for the apartment and house bodies). "
              "Query times and the tiers' shares: `benchmarks/results/global_summary.md`. "
              "`python benchmarks/global_summary.py`."]
    write_report(RESULTS / "global_headline", lines, rows, quiet=True)


if __name__ == "__main__":
    main()
