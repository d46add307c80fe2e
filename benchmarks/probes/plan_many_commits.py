"""Probe: ``plan_many`` of the default planner at two commits, on the same held-out pairs, the two
taking turns (each run in its own process; the checkout of ``--base`` is a temporary git worktree).

    python benchmarks/probes/plan_many_commits.py --base COMMIT [scenes ...] [--queries 1000] [--rounds 2] [--workers 1]
        [--single]

``--single``: one query at a time (``plan``) instead, the median query's time in each run.

Per scene: ms per query amortized in each run (the model and the roadmap loaded and the descent
compiled before the clock starts), SR, the pairs whose paths are identical bit for bit at both
commits (and among the pairs both solve), the changed solved paths' lengths, and the routed pairs'
mean replanning time. The shipped models and roadmaps are this
checkout's, for both commits. Output: ``benchmarks/results/plan_many_commits.md``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
DEFAULT = ["arm4_crafted", "ur5_dual_cabinet", "se2_line_cluttered", "se2_house_piano"]

_WORKER = r"""
import json, os, sys, time
os.environ.setdefault("DRAKE_NUM_THREADS", "1")
import numpy as np, torch
torch.set_num_threads(1)
from pc_drake.planning import PlannerConfig, TimeFieldPlanner, make_test_pairs
from pc_drake.scene import Scene
name, n, models, out, workers = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4], int(sys.argv[5])
single = sys.argv[6] == "1"
scene = Scene.load(name)
pairs = make_test_pairs(scene, n, seed=54321)
model = os.path.join(models, name, "pc.pt")
config = PlannerConfig(workers=workers)
TimeFieldPlanner.load(scene, path=model, config=config).plan_many(pairs.q_start[:8], pairs.q_goal[:8])  # compiled, warm
planner = TimeFieldPlanner.load(scene, path=model, config=config)
if single:  # one query at a time: the median query
    res, times = [], []
    for a, b in zip(pairs.q_start, pairs.q_goal):
        t0 = time.perf_counter()
        res.append(planner.plan(a, b))
        times.append(time.perf_counter() - t0)
    wall = n * float(np.median(times))
else:
    t0 = time.perf_counter()
    res = planner.plan_many(pairs.q_start, pairs.q_goal)
    wall = time.perf_counter() - t0
routed = [r.replan_time_s for r in res if r.stage == "roadmap"]
np.savez(out, *[r.path for r in res], success=np.array([r.success for r in res]))
print(json.dumps({"ms": 1e3 * wall / n, "sr": float(np.mean([r.success for r in res])), "routed": len(routed),
                  "route_ms": 1e3 * float(np.mean(routed)) if routed else float("nan")}))
"""


def _run(tree: Path, scene: str, n: int, out: Path, workers: int, single: bool = False) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree), OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    proc = subprocess.run([sys.executable, "-c", _WORKER, scene, str(n), str(ROOT / "models"), str(out), str(workers),
                           "1" if single else "0"],
                          env=env, cwd=tree, capture_output=True, text=True)
    if proc.returncode:
        raise SystemExit(f"{scene} at {tree}: {proc.stderr.strip().splitlines()[-1]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _length(path: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="*", default=DEFAULT)
    parser.add_argument("--base", required=True, help="the commit to compare this checkout against")
    parser.add_argument("--queries", type=int, default=1000)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--out", default="plan_many_commits")
    parser.add_argument("--workers", type=int, default=1, help="plan_many's worker threads (PlannerConfig.workers)")
    parser.add_argument("--single", action="store_true", help="one query at a time (plan): the median query")
    args = parser.parse_args()
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True).stdout.strip()
    dirty = subprocess.run(["git", "status", "--porcelain", "pc_drake"], cwd=ROOT, capture_output=True, text=True).stdout
    label = head + ("-dirty" if dirty.strip() else "")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        base_tree = Path(tmp) / "base"
        subprocess.run(["git", "worktree", "add", "--detach", str(base_tree), args.base], cwd=ROOT, check=True,
                       capture_output=True)
        try:
            for scene in args.scenes:
                runs = {"base": [], "head": []}
                paths, solved = {}, {}
                for r in range(args.rounds):
                    for side in (("base", "head") if r % 2 == 0 else ("head", "base")):
                        out = Path(tmp) / f"{side}.npz"
                        runs[side].append(_run(base_tree if side == "base" else ROOT, scene, args.queries, out, args.workers,
                                               args.single))
                        with np.load(out) as f:
                            paths[side] = [f[f"arr_{i}"] for i in range(args.queries)]
                            solved[side] = f["success"]
                        print(scene, side, runs[side][-1], flush=True)
                same = sum(np.array_equal(a, b) for a, b in zip(paths["base"], paths["head"]))
                both = np.nonzero(solved["base"] & solved["head"])[0]
                same_solved = sum(np.array_equal(paths["base"][i], paths["head"][i]) for i in both)
                ratio = [_length(paths["head"][i]) / _length(paths["base"][i]) for i in both
                         if not np.array_equal(paths["base"][i], paths["head"][i]) and _length(paths["base"][i]) > 0]
                med = {s: float(np.median([x["ms"] for x in v])) for s, v in runs.items()}
                rows.append((scene, med["base"], med["head"], runs["base"][-1]["sr"], runs["head"][-1]["sr"], same,
                             f"{same_solved} / {len(both)}", runs["base"][-1]["routed"], runs["base"][-1]["route_ms"],
                             runs["head"][-1]["route_ms"], ratio))
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(base_tree)], cwd=ROOT, capture_output=True)
    what = "one query at a time" if args.single else "plan_many"
    lines = [f"# {what}: {args.base} against {label}", "",
             f"| scene | queries | {'median query' if args.single else 'ms a query'} (ms, median of runs) base / this | "
             "speed-up | SR % base / this | identical paths | "
             "identical / solved at both | routed pairs | route ms base / this | "
             "changed solved paths' length this / base (median, mean, min, max) |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for scene, mb, mh, sb, sh, same, same_solved, nr, rb, rh, ratio in rows:
        change = (f"{np.median(ratio):.3f}, {np.mean(ratio):.3f}, {np.min(ratio):.3f}, {np.max(ratio):.3f}"
                  if ratio else "-")
        lines.append(f"| {scene} | {args.queries} | {mb:.2f} / {mh:.2f} | x{mb / mh:.2f} | {100 * sb:.1f} / {100 * sh:.1f} | "
                     f"{same} | {same_solved} | {nr} | {rb:.1f} / {rh:.1f} | {change} |")
    how = "one query at a time (`plan`), each run's median query" if args.single else f"on {args.workers} worker thread(s)"
    lines += ["", f"Held-out pairs (seed 54321), the default planner {how}, the two commits "
              f"taking turns {args.rounds} times per scene (each run its own process, the descent compiled before the "
              "clock starts). "
              f"`python benchmarks/probes/plan_many_commits.py --base {args.base} {' '.join(args.scenes)} "
              f"--queries {args.queries} --rounds {args.rounds}" + (f" --workers {args.workers}" if args.workers != 1 else "")
              + (" --single" if args.single else "") + "`."]
    path = ROOT / "benchmarks" / "results" / f"{args.out}.md"
    path.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
