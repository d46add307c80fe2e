"""Are the pairs that no method solved in a benchmark run solvable at all? Each such pair gets
one long RRT-Connect attempt (default 30 s, six times the benchmark's limit); the path, if
found, is verified by the exact check.

    python benchmarks/unsolved_pairs.py arm4_crafted --run-dir runs/bench/arm4_crafted-n100-s12345-t5 [--time-limit 30]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from pc_drake.benchmark.harness import scored, verify
from pc_drake.benchmark.ompl_planners import OmplMethod
from pc_drake.planning import make_test_pairs
from pc_drake.scene import Scene


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scene")
    parser.add_argument("--time-limit", type=float, default=30.0)
    parser.add_argument("--run-dir", required=True, help="a `pc-drake bench` run folder")
    parser.add_argument("--max-pairs", type=int, default=20)
    args = parser.parse_args()
    run_dir = Path(args.run_dir)
    meta = json.loads((run_dir / "meta.json").read_text())
    solved, n = set(), 0
    for f in run_dir.glob("*.json"):
        if f.name == "meta.json":
            continue
        data = json.loads(f.read_text())
        n = max(n, len(data.get("records", [])))
        solved |= {r["pair"] for r in data.get("records", []) if scored(r)}
    scene = Scene.load(args.scene)
    # the pairs are drawn as a set of meta["pairs"] (older folders did not store it); only the
    # first n were planned (a folder may hold a --first run)
    pairs = make_test_pairs(scene, meta.get("pairs", n), seed=meta["seed"])
    unsolved = [i for i in range(n) if i not in solved][: args.max_pairs]
    planner = OmplMethod(scene, "rrt_connect", time_limit=args.time_limit, seed=1)
    found = 0
    for i in unsolved:
        out = planner.plan(pairs.q_start[i], pairs.q_goal[i])
        ok = out.claimed and verify(scene, out.path, pairs.q_start[i], pairs.q_goal[i])[0]
        found += ok
        print(f"pair {i}: {'SOLVED' if ok else 'no path'} in {out.time_s:.1f} s", flush=True)
    print(f"{args.scene}: {len(unsolved)} pairs unsolved by every method in the run; a {args.time_limit:g} s "
          f"RRT-Connect solved {found} of them")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
