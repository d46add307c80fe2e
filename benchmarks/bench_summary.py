"""One compact table from committed benchmark JSON files: per scene and method, SR / CSR on all
pairs and on the solvable ones, length over the best path, median time.

    python benchmarks/bench_summary.py --out bench_summary                  # bench_<scene>.json
    python benchmarks/bench_summary.py --pattern 'bench1000_{scene}.json' --out bench1000_summary
    python benchmarks/bench_summary.py --pattern 'rigid/{scene}_all.json' --scenes se2_line_fixed ...
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from pc_drake.benchmark.report import write_report

RESULTS = Path(__file__).resolve().parent / "results"
SCENES = ["arm4_crafted", "arm6_crafted", "ur5_single_cabinet", "ur5_dual_cabinet", "panda_cabinet"]


def pct(v):
    return "-" if v is None else f"{100 * v:.1f}"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pattern", default="bench_{scene}.json", help="file under benchmarks/results, {scene} replaced")
    parser.add_argument("--scenes", nargs="*", default=SCENES)
    parser.add_argument("--out", help="write OUT.md and OUT.json under benchmarks/results instead of printing")
    args = parser.parse_args()
    res = None
    lines = ["| scene | method | SR % | CSR % | SR % (solvable) | CSR % (solvable) | length / best | time median (ms) |",
             "|---|---|---|---|---|---|---|---|"]
    rows = []
    for scene in args.scenes:
        path = RESULTS / args.pattern.format(scene=scene)
        if not path.is_file():
            continue
        res = json.loads(path.read_text())
        for name, entry in res["methods"].items():
            if "summary" not in entry:
                lines.append(f"| {scene} | {name} | n/a |  |  |  |  |  |")
                continue
            s = entry["summary"]
            rows.append({"scene": scene, "method": name, "source": str(path.relative_to(RESULTS)), **s})
            lb = "-" if s["length_over_best"] is None else f"{s['length_over_best']:.3f}"
            lines.append(f"| {scene} | {name} | {pct(s['sr'])} | {pct(s['csr'])} | {pct(s['sr_solvable'])} | "
                         f"{pct(s['csr_solvable'])} | {lb} | {s['time_median_ms']:.1f} |")
    if res is None:
        print("(no result files found)")
        return 1
    lines += ["", f"{res['pairs']} pairs per scene (seed {res['seed']}), {res['time_limit_s']:g} s per query for the "
              "sampling planners, every success verified by the exact Drake path check; 'solvable' = solved by at least "
              "one other method (pc, pc_paper and pc_noadapt do not count for each other). `python "
              f"benchmarks/bench_summary.py --pattern '{args.pattern}'" + (f" --out {args.out}`." if args.out else "`.")]
    if args.out:
        write_report(RESULTS / args.out, lines, rows, quiet=True)
    else:
        print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
