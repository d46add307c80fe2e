"""Runs ``pc-drake demo`` (the scene's tour, shipped model, HTML recording) for every scene and
reports what the demo prints: plan time, path length, motion duration, tracking error, minimum
simulated clearance, wall time.

    python benchmarks/demo_all.py [--out benchmarks/results/demo]   # writes demo.{md,json} + HTML
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import time
from pathlib import Path

import numpy as np

from pc_drake.execution import run_demo
from pc_drake.scene import list_scenes

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="*")
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "demo"))
    parser.add_argument("--html-dir", default=str(ROOT / "runs" / "demo"), help="where the HTML pages go")
    args = parser.parse_args()
    rows = []
    for name in args.scenes or list_scenes("manipulator"):
        result = run_demo(name, html=Path(args.html_dir) / f"{name}.html")
        r = result.report
        ok = [p for p in r.plans if p["status"] >= 0]
        rows.append({
            "scene": name, "success": r.success, "goals": r.goals, "goals_reached": r.goals_reached,
            "plan_ms_median": float(np.median([1e3 * p["plan_time_s"] for p in r.plans])),
            "timing_ms_median": float(np.median([1e3 * p["timing_time_s"] for p in ok])) if ok else None,
            "path_length_total": float(sum(p["path_length"] for p in ok)),
            "motion_s_total": float(sum(p["duration"] for p in ok)),
            "sim_time_s": r.sim_time_s, "sim_wall_s": r.wall_time_s, "total_wall_s": result.total_time_s,
            "tracking_error_max": r.tracking_error_max, "final_error": r.final_error,
            "min_clearance_env_cm": 100 * r.min_clearance_environment, "min_clearance_self_cm": 100 * r.min_clearance_self,
            "html_mb": (result.html.stat().st_size / 1e6) if result.html else None,
        })
        print(f"{name}: {r.summary()}\n", flush=True)
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True).stdout.strip()
    head = (f"`python benchmarks/demo_all.py` ({time.strftime('%Y-%m-%d %H:%M')}, commit {commit}, "
            f"{platform.machine()}, 2 cores)\n\n")
    cols = ["scene", "success", "goals_reached", "goals", "plan_ms_median", "timing_ms_median", "path_length_total",
            "motion_s_total", "sim_wall_s", "total_wall_s", "tracking_error_max", "final_error",
            "min_clearance_env_cm", "min_clearance_self_cm", "html_mb"]
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for row in rows:
        lines.append("| " + " | ".join(f"{row[c]:.3g}" if isinstance(row[c], float) else str(row[c]) for c in cols) + " |")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.with_suffix(".md").write_text(head + "\n".join(lines) + "\n")
    out.with_suffix(".json").write_text(json.dumps({"commit": commit, "rows": rows}, indent=2))
    print(head + "\n".join(lines))
    return 0 if all(r["success"] for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
