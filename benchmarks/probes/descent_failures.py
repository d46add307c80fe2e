"""Why does the plain descent fail: a dead end of the field, or a path through an obstacle?

The field alone (no straight segment first, no replanning: the benchmark's `pc_noadapt`) plans the
first N pairs of the 1,000-pair set (seed 12345) of each scene with its shipped model, and each
failure is counted by its first cause (``PlanResult.failure``): ``stalled`` (the branches never met:
a minimum of T, the dead end the global anchors address) or ``collides`` (they met, and the exact
check found the path in collision: the field cut a corner).

Measured (1,000 pairs, the shipped models of commit 497e23f, `benchmarks/results/descent_failures.md`):
the manipulators' failures are paths that collide, not dead ends: arm6 165 collide / 47 stall,
ur5_single 125 / 8, ur5_dual 170 / 9, the drone 544 / 13; where the anchors raised the plain descent
the stalls are the larger share or close to it (arm4 42 / 132, the piano 274 / 323, the bear 196 / 155).
Decided: on arm6, the UR5s and the drone the plain descent is limited by the field's clearance along its
paths, which the roadmap's anchors and directions (travel times and directions between distant
configurations) do not target; on arm6 neither they nor a longer budget raised it
(docs/global_structure.md). The next lever there is clearance, not global structure.

    python benchmarks/probes/descent_failures.py --pairs 1000 arm4_crafted arm6_crafted ur5_single_cabinet
"""

from __future__ import annotations

import argparse
import collections
from pathlib import Path

import torch
from tqdm import tqdm

from pc_drake.planning import PlannerConfig, TimeFieldPlanner, make_test_pairs
from pc_drake.planning.result import Failure
from pc_drake.scene import Scene
from pc_drake.provenance import git_commit

OUT = Path(__file__).resolve().parents[1] / "results" / "descent_failures.md"
OUTCOMES = ("solved", "collides", "stalled", "other")


def outcomes(scene: Scene, pairs: int) -> collections.Counter:
    """Counts of ``OUTCOMES`` for the plain descent on the first ``pairs`` benchmark pairs."""
    planner = TimeFieldPlanner.load(scene, "pc", config=PlannerConfig(adaptive=False, straight_first=False))
    test = make_test_pairs(scene, 1000, seed=12345)
    count: collections.Counter = collections.Counter()
    for i in tqdm(range(pairs), desc=f"descent {scene.name}", unit="pair"):
        r = planner.plan(test.q_start[i], test.q_goal[i])
        if r.success:
            count["solved"] += 1
        elif r.failure is Failure.COLLIDES:
            count["collides"] += 1
        elif r.failure is Failure.STALLED:
            count["stalled"] += 1
        else:
            count["other"] += 1
    return count


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="+")
    parser.add_argument("--pairs", type=int, default=1000)
    args = parser.parse_args()
    torch.set_num_threads(1)
    rows = {name: outcomes(Scene.load(name), args.pairs) for name in args.scenes}
    lines = [f"`python benchmarks/probes/descent_failures.py --pairs {args.pairs} {' '.join(args.scenes)}` "
             f"(commit {git_commit()}, one thread)", "",
             "| scene | pairs | " + " | ".join(OUTCOMES) + " | failures that collide % |",
             "|---|---|" + "---|" * (len(OUTCOMES) + 1)]
    for name, c in rows.items():
        failed = args.pairs - c["solved"]
        share = f"{100.0 * c['collides'] / failed:.0f}" if failed else "-"
        lines.append(f"| {name} | {args.pairs} | " + " | ".join(str(c[o]) for o in OUTCOMES) + f" | {share} |")
    lines += ["", "The shipped pc field alone (no straight segment first, no replanning), the first pairs of the "
              "1,000-pair benchmark set (seed 12345); 'collides': the branches met and the exact Drake check "
              "found the path in collision; 'stalled': they never met (a minimum of T)."]
    OUT.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
