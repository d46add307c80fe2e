"""Probe: the global round as the roadmap's backstop (``PlannerConfig.global_backstop``: run it when
the start or the goal found no free attachment to the roadmap) on or off, on the same ``plan_many``
batch, side by side in one process.

    python benchmarks/probes/global_backstop.py [scenes ...] [--queries 1000] [--rounds 2]

Per scene: ``plan_many`` of the held-out pairs (seed 54321) with the default planner, the two
settings taking turns ``--rounds`` times (the order alternating): ms per query amortized in each run,
SR, how many queries the backstop ran for and how many it rescued (stage ``global``), the seconds
its descents and checks took, and the replanned successes that the dense exact check rejects
(must be 0). Output: ``benchmarks/results/global_backstop.md``.
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("DRAKE_NUM_THREADS", "1")  # before pydrake is imported: one-thread checks

import torch  # noqa: E402

from pc_drake.planning import PlannerConfig, TimeFieldPlanner, make_test_pairs  # noqa: E402
from pc_drake.provenance import git_commit  # noqa: E402
from pc_drake.scene import Scene  # noqa: E402

DEFAULT = ["arm4_crafted", "arm6_crafted", "ur5_single_cabinet", "ur5_dual_cabinet", "panda_cabinet"]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="*", default=DEFAULT)
    parser.add_argument("--queries", type=int, default=1000)
    parser.add_argument("--rounds", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(1)
    print(f"`python benchmarks/probes/global_backstop.py {' '.join(args.scenes)} --queries {args.queries}` "
          f"({time.strftime('%Y-%m-%d %H:%M')}, commit {git_commit()}, one thread; plan_many of the held-out pairs, "
          f"seed 54321, {args.rounds} rounds)\n")
    print("| scene | global backstop | ms per query (each run) | SR % | backstop ran / rescued | s in the backstop | "
          "false successes |\n|---|---|---|---|---|---|---|")
    for name in args.scenes:
        scene = Scene.load(name)
        pairs = make_test_pairs(scene, args.queries, seed=54321)
        planner = TimeFieldPlanner.load(scene, config=PlannerConfig())
        rp = planner.replanner
        planner.plan_many(pairs.q_start[:8], pairs.q_goal[:8])  # warm-up
        through = rp._through_candidates
        tally = {"ran": 0, "s": 0.0}

        def timed_through(xs, xg, cand, cost=None):  # only the global round passes its candidates' cost
            t = time.perf_counter()
            out = through(xs, xg, cand, cost)
            if cost is not None:
                tally["ran"] += 1
                tally["s"] += time.perf_counter() - t
            return out

        rp._through_candidates = timed_through
        runs = {on: [] for on in (False, True)}
        last = {}
        for r in range(args.rounds):
            for on in ((False, True) if r % 2 == 0 else (True, False)):
                planner.config.global_backstop = on
                tally.update(ran=0, s=0.0)
                t = time.perf_counter()
                results = planner.plan_many(pairs.q_start, pairs.q_goal)
                runs[on].append(1e3 * (time.perf_counter() - t) / len(results))
                last[on] = (results, tally["ran"], tally["s"])
        for on, (results, ran, seconds) in last.items():
            ok = [res for res in results if res.success]
            rescued = sum(res.stage == "global" for res in ok)
            false = sum(int(not scene.check_path(res.path, exact=True).free) for res in ok if res.replanned)
            print(f"| {name} | {'on' if on else 'off'} | {' / '.join(f'{t:.2f}' for t in runs[on])} | "
                  f"{100 * len(ok) / len(results):.1f} | {ran} / {rescued} | {seconds:.2f} | {false} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
