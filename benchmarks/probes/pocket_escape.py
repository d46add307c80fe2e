"""Probe: the pocket escape (``PlannerConfig.pocket_escape_s``) against the planner without it.

    python benchmarks/probes/pocket_escape.py SCENE_OR_CELL.yaml ... [--pairs 100] [--seconds 2]

Per scene, one query at a time on one thread: the default planner without the pocket escape ('no escape')
and with it for ``--seconds``, taking turns on each query, on the first ``--pairs`` held-out pairs of the benchmark set (seed
12345) and, for a generated cell (``CELL_tasks.json`` beside its scene file), on its task queries. A success
counts only when the exact check passes at half the scene's path resolution with every sample asked of
Drake, and the path joins the query's ends. Reports SR, the median, 95th percentile, mean and maximum of
the time a query, and the queries the escape rescued (stage ``pocket``), in ``benchmarks/results/OUT.md``.

Decided: on for calls of one query (1 s), off for batches (``PlannerConfig.pocket_escape_batches``).
``--pairs 200 runs/cells_base/cell_0.yaml runs/cells_base/cell_1.yaml arm6_crafted
--out pocket_escape_cells`` and ``--pairs 200 ur5_single_cabinet ur5_dual_cabinet se2_house_piano
se3_house_drone --out pocket_escape_shipped``: on cell 0's 48 task queries 48 solved against 44; on the
random pairs the same SR, median and p95, the mean up to 4x where ends in closed pockets spend the budget
(which would multiply in a batch of random pairs).
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

os.environ.setdefault("DRAKE_NUM_THREADS", "1")  # before pydrake is imported: one-thread checks

import numpy as np  # noqa: E402
import torch  # noqa: E402
from tqdm.auto import tqdm  # noqa: E402

from pc_drake.planning import PlannerConfig, TimeFieldPlanner, make_test_pairs  # noqa: E402
from pc_drake.provenance import git_commit  # noqa: E402
from pc_drake.scene import Scene  # noqa: E402
from pc_drake.scene.cells import load_tasks  # noqa: E402

RESULTS = Path(__file__).resolve().parents[1] / "results"


def verified(scene: Scene, path: np.ndarray, qs: np.ndarray, qg: np.ndarray) -> bool:
    """The path joins the ends and every sample at half the path resolution is free (Drake asked)."""
    return (len(path) >= 2 and np.allclose(path[0], qs) and np.allclose(path[-1], qg)
            and scene.check_path(path, scene.path_resolution / 2, exact=True).free)


def run(scene: Scene, planners: dict[str, TimeFieldPlanner], starts: np.ndarray, goals: np.ndarray, what: str) -> dict:
    out = {label: {"ok": [], "t": [], "pocket": 0} for label in planners}
    for qs, qg in tqdm(list(zip(starts, goals)), desc=f"{scene.name} {what}", unit="query"):
        for label, planner in planners.items():
            t0 = time.perf_counter()
            r = planner.plan(qs, qg)
            out[label]["t"].append(time.perf_counter() - t0)
            ok = bool(r.success) and verified(scene, r.path, qs, qg)
            out[label]["ok"].append(ok)
            out[label]["pocket"] += int(ok and r.stage == "pocket")
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="+")
    parser.add_argument("--pairs", type=int, default=100)
    parser.add_argument("--seconds", type=float, default=2.0, help="pocket_escape_s of the escaping planner")
    parser.add_argument("--out", default="pocket_escape", help="results file stem under benchmarks/results/")
    args = parser.parse_args()
    torch.set_num_threads(1)
    lines = [f"`python benchmarks/probes/pocket_escape.py {' '.join(args.scenes)} --pairs {args.pairs} --seconds "
             f"{args.seconds:g}` (commit {git_commit()}, one thread)", "",
             "| scene | queries | planner | SR % | median ms | p95 ms | mean ms | max ms | rescued by the escape |",
             "|---|---|---|---|---|---|---|---|---|"]
    for name in args.scenes:
        scene = Scene.load(name)
        escaping = PlannerConfig(pocket_escape_s=args.seconds)
        planners = {"no escape": TimeFieldPlanner.load(scene, config=PlannerConfig(pocket_escape_s=0.0)),
                    f"escape {args.seconds:g} s": TimeFieldPlanner.load(scene, config=escaping)}
        sets = []
        pairs = make_test_pairs(scene, args.pairs)
        sets.append((f"{args.pairs} random pairs", pairs.q_start, pairs.q_goal))
        tasks = Path(name).with_name(f"{scene.name}_tasks.json") if name.endswith(".yaml") else None
        if tasks is not None and tasks.is_file():
            names, starts, goals = load_tasks(tasks, scene)
            sets.append((f"{len(names)} task queries", starts, goals))
        for what, starts, goals in sets:
            out = run(scene, planners, starts, goals, what)
            for label, o in out.items():
                t = 1e3 * np.array(o["t"])
                lines.append(f"| {name} | {what} | {label} | {100 * np.mean(o['ok']):.1f} | {np.median(t):.1f} | "
                             f"{np.percentile(t, 95):.0f} | {t.mean():.1f} | {t.max():.0f} | {o['pocket']} |")
    lines += ["", "One query at a time, the two planners taking turns on each; a success counts only where the path "
              "joins the query's ends and every sample at half the path resolution passes Drake's exact check."]
    text = "\n".join(lines) + "\n"
    (RESULTS / f"{args.out.removesuffix('.md')}.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
