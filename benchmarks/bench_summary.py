"""One compact table from the committed ``benchmarks/results/bench_<scene>.json`` files: per scene
and method, SR / CSR on all pairs and on the solvable ones, length over the best path, median time.

    python benchmarks/bench_summary.py > benchmarks/results/bench_summary.md
"""

from __future__ import annotations

import json
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "results"
SCENES = ["arm4_crafted", "arm6_crafted", "ur5_single_cabinet", "ur5_dual_cabinet"]


def pct(v):
    return "-" if v is None else f"{100 * v:.1f}"


def main() -> int:
    print("| scene | method | SR % | CSR % | SR % (solvable) | CSR % (solvable) | length / best | time median (ms) |")
    print("|---|---|---|---|---|---|---|---|")
    for scene in SCENES:
        path = RESULTS / f"bench_{scene}.json"
        if not path.is_file():
            continue
        res = json.loads(path.read_text())
        for name, entry in res["methods"].items():
            if "summary" not in entry:
                print(f"| {scene} | {name} | n/a |  |  |  |  |  |")
                continue
            s = entry["summary"]
            lb = "-" if s["length_over_best"] is None else f"{s['length_over_best']:.3f}"
            print(f"| {scene} | {name} | {pct(s['sr'])} | {pct(s['csr'])} | {pct(s['sr_solvable'])} | "
                  f"{pct(s['csr_solvable'])} | {lb} | {s['time_median_ms']:.1f} |")
    print(f"\n{res['pairs']} pairs per scene (seed {res['seed']}), {res['time_limit_s']:g} s per query for the sampling "
          "planners, every success verified by the exact Drake path check; 'solvable' = solved by at least one method.")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
