"""Probe: the queries that the paper's rounds ran for after a failed roadmap route, and whether a
farther attachment tier reaches them (``RouteConfig.attach_far``, ``PlannerConfig.rounds_after_route``).

    python benchmarks/probes/attach_tiers.py [--far 64 256 1024] [--tables-at COMMIT]

Per 1,000-pair benchmark table (``benchmarks/results/bench1000_*.json``, ``rigid/*_pc1000.json``): how
many successes of ``pc`` the rounds made (stage ``adaptive``), the pairs on which ``pc`` failed after
its rounds (reason '... no valid detour'), RRT-Connect's verdict on those, and per farthest tier the
route's outcome and time on each (a fresh router, the shipped roadmap; the tiers before it 16 and 64).
Decided: the rounds no longer run after a failed route (they rescued no pair of the tables), and the
route gets a third tier of the nearest 256 nodes. Output: ``benchmarks/results/attach_tiers.md``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import time
from pathlib import Path

os.environ.setdefault("DRAKE_NUM_THREADS", "1")  # before pydrake is imported: one-thread checks

import numpy as np  # noqa: E402

from pc_drake.planning import TimeFieldPlanner, make_test_pairs  # noqa: E402
from pc_drake.planning.roadmap_route import RoadmapRouter, RouteConfig  # noqa: E402
from pc_drake.provenance import git_commit  # noqa: E402
from pc_drake.scene import Scene  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
RESULTS = ROOT / "benchmarks" / "results"


def _tables(commit: str | None) -> list[dict]:
    """The 1,000-pair tables of this checkout, or as committed at ``commit``."""
    files = sorted(RESULTS.glob("bench1000_*.json")) + sorted((RESULTS / "rigid").glob("*_pc1000.json"))
    if commit is None:
        return [json.loads(f.read_text()) for f in files]
    out = []
    for f in files:
        shown = subprocess.run(["git", "show", f"{commit}:{f.relative_to(ROOT)}"], cwd=ROOT, capture_output=True, text=True)
        if shown.returncode == 0:
            out.append(json.loads(shown.stdout))
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--far", type=int, nargs="+", default=[64, 256, 1024])
    parser.add_argument("--tables-at", default=None, help="read the tables as committed at this commit")
    args = parser.parse_args()
    lines = [f"# Attachment tiers on the queries the rounds ran for after a failed route (commit {git_commit()})", "",
             "| scene | table's commit | pc's successes by the rounds | pairs failed after the rounds | RRT-Connect solves | "
             + " | ".join(f"routed with far tier {k} (ms each)" for k in args.far) + " |",
             "|---|---|---|---|---|" + "---|" * len(args.far)]
    for data in _tables(args.tables_at):
        methods = data.get("methods", {})
        if "pc" not in methods:
            continue
        pc = methods["pc"]["records"]
        rrt = methods.get("rrt_connect", {}).get("records")
        by_rounds = sum(1 for r in pc if r["success"] and (r.get("info") or {}).get("stage") == "adaptive")
        failed = [i for i, r in enumerate(pc)
                  if not r["success"] and "no valid detour" in ((r.get("info") or {}).get("reason") or "")]
        cells = []
        if failed:
            scene = Scene.load(data["scene"])
            pairs = make_test_pairs(scene, data["pairs"], seed=data["seed"])
            roadmap = TimeFieldPlanner.load(scene).router.roadmap
            RoadmapRouter(scene, roadmap).route(*scene.to_normalized(np.stack([pairs.q_start[0], pairs.q_goal[0]])))  # warm
            for far in args.far:
                routed, ms = 0, []
                for i in failed:
                    router = RoadmapRouter(scene, roadmap, RouteConfig(attach_far=far))
                    xs, xg = scene.to_normalized(pairs.q_start[i]), scene.to_normalized(pairs.q_goal[i])
                    t0 = time.perf_counter()
                    path = router.route(xs, xg)
                    ms.append(1e3 * (time.perf_counter() - t0))
                    routed += int(path is not None and scene.check_path(scene.from_normalized(path), exact=True).free)
                cells.append(f"{routed} ({np.median(ms):.0f})")
        else:
            cells = ["-"] * len(args.far)
        solved = sum(bool(rrt[i]["success"]) for i in failed) if rrt else "-"
        lines.append(f"| {data['scene']} | {data.get('git_commit', '?')} | {by_rounds} | {len(failed)} | {solved} | "
                     + " | ".join(cells) + " |")
        print(lines[-1], flush=True)
    at = f" --tables-at {args.tables_at}" if args.tables_at else ""
    lines += ["", "Each table's own pairs (its seed); a route counts when its path passes the dense exact check. "
              f"`python benchmarks/probes/attach_tiers.py --far {' '.join(map(str, args.far))}{at}`."]
    out = RESULTS / "attach_tiers.md"
    out.write_text("\n".join(lines) + "\n")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
