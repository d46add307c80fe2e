"""Probe: where the roadmap route comes among the replanning rounds for a descent whose path collides
(``PlannerConfig.route_after_rounds``: after that many rounds; None: after all five), on the same
``plan_many`` batch, side by side in one process.

    python benchmarks/probes/route_after_rounds.py [scenes ...] [--queries 1000] [--rounds 2] [--after none 1 2 3]

Per scene and setting: ``plan_many`` of the held-out pairs (seed 54321) with the default planner, the
settings taking turns ``--rounds`` times (the order reversed every other round): ms per query amortized
in each run, SR, the mean length of the successes, the pairs that another tier solved than with the first
setting and the median ratio of their lengths to the first setting's, the successes by stage, and the replanned successes that the
dense exact check rejects (must be 0). Output: ``benchmarks/results/route_after_rounds.md``.
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("DRAKE_NUM_THREADS", "1")  # before pydrake is imported: one-thread checks

import numpy as np  # noqa: E402
import torch  # noqa: E402

from pc_drake.planning import PlannerConfig, TimeFieldPlanner, make_test_pairs  # noqa: E402
from pc_drake.provenance import git_commit  # noqa: E402
from pc_drake.scene import Scene  # noqa: E402

DEFAULT = ["arm4_crafted", "arm6_crafted", "ur5_single_cabinet", "ur5_dual_cabinet", "panda_cabinet"]


def _setting(text: str) -> int | None:
    return None if text.lower() == "none" else int(text)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="*", default=DEFAULT)
    parser.add_argument("--queries", type=int, default=1000)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--after", type=_setting, nargs="+", default=[None, 1, 2, 3])
    args = parser.parse_args()
    torch.set_num_threads(1)
    print(f"`python benchmarks/probes/route_after_rounds.py {' '.join(args.scenes)} --queries {args.queries}` "
          f"({time.strftime('%Y-%m-%d %H:%M')}, commit {git_commit()}, one thread; plan_many of the held-out pairs, "
          f"seed 54321, {args.rounds} rounds)\n")
    print("| scene | route after rounds | ms per query (each run) | median | SR % | mean length | "
          f"pairs solved by another tier than with {args.after[0]}: their length / its (median) | "
          "successes by stage | false successes |\n" + "|---" * 9 + "|")
    for name in args.scenes:
        scene = Scene.load(name)
        pairs = make_test_pairs(scene, args.queries, seed=54321)
        planner = TimeFieldPlanner.load(scene, config=PlannerConfig())
        planner.plan_many(pairs.q_start[:8], pairs.q_goal[:8])  # warm-up
        runs = {a: [] for a in args.after}
        last = {}
        for r in range(args.rounds):
            for after in (args.after if r % 2 == 0 else args.after[::-1]):
                planner.config.route_after_rounds = after
                t = time.perf_counter()
                results = planner.plan_many(pairs.q_start, pairs.q_goal)
                runs[after].append(1e3 * (time.perf_counter() - t) / len(results))
                last[after] = results
        reference = last[args.after[0]]
        for after, results in last.items():
            ok = [res for res in results if res.success]
            stages: dict = {}
            for res in ok:
                stages[res.stage] = stages.get(res.stage, 0) + 1
            changed = [res.length / ref.length for res, ref in zip(results, reference)
                       if res.success and ref.success and res.stage != ref.stage and ref.length > 0]
            false = sum(int(not scene.check_path(res.path, exact=True).free) for res in ok if res.replanned)
            print(f"| {name} | {after} | {' / '.join(f'{t:.2f}' for t in runs[after])} | {np.median(runs[after]):.2f} | "
                  f"{100 * len(ok) / len(results):.1f} | {np.mean([res.length for res in ok]):.3f} | "
                  f"{len(changed)}: {np.median(changed) if changed else float('nan'):.3f} | "
                  f"{', '.join(f'{k} {v}' for k, v in sorted(stages.items()))} | {false} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
