"""Why does the plain descent fail: a dead end of the field, or a path through an obstacle?

The field alone (no straight segment first, no replanning: the benchmark's `pc_noadapt`) plans the
first N pairs of the 1,000-pair set (seed 12345) of each scene with its shipped model (and others), and each
failure is counted by its first cause (``PlanResult.failure``): ``stalled`` (the branches never met:
a minimum of T, the dead end the global anchors address) or ``collides`` (they met, and the exact
check found the path in collision: the field cut a corner).

Measured (1,000 pairs, the shipped models of commit 497e23f, `benchmarks/results/descent_failures.md`):
the manipulators' failures are paths that collide, not dead ends: arm6 165 collide / 47 stall,
ur5_single 125 / 8, ur5_dual 170 / 9, the drone 544 / 13; where the anchors raised the plain descent
the stalls are the larger share or close to it (arm4 42 / 132, the piano 274 / 323, the bear 196 / 155).
On arm6 neither the roadmap's anchors and directions nor a longer budget raised it
(docs/global_structure.md).

Each colliding path is densified and checked sample by sample: on arm6 the shipped field's colliding
paths have a median 15 % of their samples in contact, 64 mm deep into an obstacle (a third of the contacts
self-contact), so the field's optimum goes through obstacles, which the speed model's floor d_min / d_max
= 0.1 makes only ten times slower than free motion. ``--model LABEL=PATH`` (repeatable, one scene) puts
other fields beside the shipped one: trained with ``contact_speed=0.02`` arm6's colliding paths fell
from 165 to 58 (4 mm deep) at the shipped step count while its stalls rose from 47 to 201
(``contact_speed_failures.md``; ur5_single 125 -> 37 and 8 -> 99): the field learned that the obstacle is
slow, not the way round it.

    python benchmarks/probes/descent_failures.py --pairs 1000 arm4_crafted arm6_crafted ur5_single_cabinet
    python benchmarks/probes/descent_failures.py --pairs 1000 arm6_crafted --model c=runs/c/pc.pt --out contact_speed_failures

``--tasks``: a generated cell's task queries (``CELL_tasks.json`` beside the scene file, ``pc-drake cell``)
instead of the random pairs. On cell 0 (``pc-drake cell 0``, trained with the default settings on one
thread: 14.5 minutes) its plain descent solved 2 of the 12 task queries; all 10 failures converged in
17-36 steps on paths 1.06-1.14x the straight segment's length, with 2-16 % of their samples in contact
(9 % and 63 mm deep at the median, no self-contact): the field's optimum crosses the shelves' boards, as
on the manipulators (``benchmarks/results/task_failures.md``):

    python benchmarks/probes/descent_failures.py --tasks runs/cells/cell_0.yaml --out task_failures

The last column is the field's own speed, 1 / |dT/ds| towards the query's goal, at the colliding paths'
samples in contact, against the speed it was trained to there: where it matches, the field is right and
the speed model prices the crossing cheaply; where it is higher, the field has not learned the obstacle.
On cell 0 it is 0.10 (trained to 0.1) on 300 random pairs and 0.45 on the task queries, whose paths cross
the shelves' boards; twice the Fourier scale (0.55), feature grids (0.77), fine-tunes at
``contact_speed=0.02`` (0.31, 0.35 with the roadmap's directions) and mined samples (0.40,
``mined_finetune.py``) do not teach the field the boards (``ft_task_failures.md``, ``thin_walls_tasks.md``,
``mined_tasks.md``, ``mined_random.md``). Nor do reach starts (``data.reach_fraction=0.15``, 4,000 steps
with and without on cells 0 and 1, the 48 task queries of ``pc-drake cell N --poses 4``): 11 / 22 solved
against 10 / 20, cell 0's boards at 0.47 against 0.50; cell 1's crossings are learned at the trained 0.11-0.12
(``reach_tasks_cell0.md``, ``reach_tasks_cell1.md``).
"""

from __future__ import annotations

import argparse
import collections
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from pc_drake.planning import PlannerConfig, TimeFieldPlanner, make_test_pairs
from pc_drake.planning.result import Failure
from pc_drake.scene import Scene
from pc_drake.scene.cells import load_tasks
from pc_drake.provenance import git_commit

OUT = Path(__file__).resolve().parents[1] / "results" / "descent_failures.md"
OUTCOMES = ("solved", "collides", "stalled", "other")


def contact_along(scene: Scene, path: np.ndarray, field=None, goal: np.ndarray | None = None) -> tuple[float, ...]:
    """Of a path densified at the scene's resolution: the share of its samples in contact, the
    share of those that are self-contact, the deepest penetration of an obstacle (m, >= 0), and with
    ``field`` (a backend's ``NumpyTimeField``) the field's own speed 1 / |dT/ds| towards ``goal`` at the
    samples in contact, their median (NaN without)."""
    samples, _ = scene.densify(path)
    bad = samples[~np.asarray(scene.is_free(samples, exact=True))]
    if not len(bad):
        return 0.0, 0.0, 0.0, float("nan")
    clear = scene.clearance(bad, influence=scene.d_max)
    learned = float("nan")
    if field is not None:
        xs = scene.to_normalized(bad)
        _, grad, _ = field.value_and_grad(xs, np.repeat(scene.to_normalized(goal)[None], len(xs), 0))
        learned = float(np.median(1.0 / np.maximum(np.linalg.norm(grad, axis=1), 1e-12)))
    return (len(bad) / len(samples), float(np.mean(clear.self < 0)), float(max(0.0, -clear.environment.min())),
            learned)


def contact_target(scene: Scene, manifest: dict) -> float:
    """The speed the field was trained to in contact: its ``contact_speed`` or the floor d_min / d_max."""
    speed = (manifest.get("settings") or {}).get("contact_speed")
    return float(speed) if speed is not None else scene.d_min / scene.d_max


def queries(scene: Scene, pairs: int, tasks: bool) -> tuple[np.ndarray, np.ndarray]:
    """The first ``pairs`` benchmark pairs, or with ``tasks`` the cell's task queries (all of them)."""
    if tasks:
        _, q_start, q_goal = load_tasks(Path(scene.config.path).with_name(f"{scene.name}_tasks.json"), scene)
        return q_start, q_goal
    test = make_test_pairs(scene, 1000, seed=12345)
    return test.q_start[:pairs], test.q_goal[:pairs]


def outcomes(scene: Scene, pairs: int, model: str | None = None, tasks: bool = False
             ) -> tuple[collections.Counter, np.ndarray, float]:
    """Counts of ``OUTCOMES`` for the plain descent on the first ``pairs`` benchmark pairs (or the task
    queries), ``contact_along`` of each colliding path ``(K, 4)`` and the speed the field was trained to in
    contact."""
    planner = TimeFieldPlanner.load(scene, "pc", path=model, config=PlannerConfig(adaptive=False, straight_first=False))
    field = planner.backends.pick(1).field
    q_start, q_goal = queries(scene, pairs, tasks)
    count: collections.Counter = collections.Counter()
    contact = []
    for i in tqdm(range(len(q_start)), desc=f"descent {scene.name}", unit="pair"):
        r = planner.plan(q_start[i], q_goal[i])
        if r.success:
            count["solved"] += 1
        elif r.failure is Failure.COLLIDES:
            count["collides"] += 1
            contact.append(contact_along(scene, r.path, field, q_goal[i]))
        elif r.failure is Failure.STALLED:
            count["stalled"] += 1
        else:
            count["other"] += 1
    return count, np.array(contact).reshape(-1, 4), contact_target(scene, planner.manifest)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="+")
    parser.add_argument("--pairs", type=int, default=1000)
    parser.add_argument("--model", action="append", default=[], metavar="LABEL=PATH",
                        help="also this model file (one scene; repeatable); 'shipped' is always a row")
    parser.add_argument("--out", default=OUT.stem, help="results file stem under benchmarks/results/")
    parser.add_argument("--tasks", action="store_true",
                        help="the task queries of generated cells (SCENE: the cell's .yaml) instead of random pairs")
    args = parser.parse_args()
    models: list[tuple[str, str | None]] = [("shipped", None)]
    for m in args.model:
        label, sep, path = m.partition("=")
        if not (sep and label and path):
            parser.error(f"--model takes LABEL=PATH, got {m!r}")
        models.append((label, path))
    if args.model and len(args.scenes) != 1:
        parser.error("--model takes one scene")
    args.out = args.out.removesuffix(".md")
    if not args.out or "/" in args.out:
        parser.error("--out is a file stem under benchmarks/results/ (no '/')")
    torch.set_num_threads(1)
    rows = []
    for name in args.scenes:
        scene = Scene.load(name)
        for label, path in models:
            count, contact, target = outcomes(scene, args.pairs, path, args.tasks)
            rows.append((name, label, sum(count.values()), count, contact, target))
    lines = [f"`python benchmarks/probes/descent_failures.py {'--tasks' if args.tasks else f'--pairs {args.pairs}'} "
             f"{' '.join(args.scenes)}" + "".join(f" --model {m}" for m in args.model)
             + f"` (commit {git_commit()}, one thread)", "",
             "| scene | model | pairs | " + " | ".join(OUTCOMES) + " | failures that collide % | colliding paths: "
             "samples in contact, median % | of those self-contact % | deepest penetration, median (mm) | "
             "the field's speed there, median (trained to) |",
             "|---|---|---|" + "---|" * (len(OUTCOMES) + 5)]
    for name, label, n, c, contact, target in rows:
        failed = n - c["solved"]
        share = f"{100.0 * c['collides'] / failed:.0f}" if failed else "-"
        depth = (f"{100 * np.median(contact[:, 0]):.0f} | {100 * contact[:, 1].mean():.0f} | "
                 f"{1000 * np.median(contact[:, 2]):.0f} | {np.nanmedian(contact[:, 3]):.2f} ({target:g})"
                 if len(contact) else f"- | - | - | - ({target:g})")
        lines.append(f"| {name} | {label} | {n} | " + " | ".join(str(c[o]) for o in OUTCOMES)
                     + f" | {share} | {depth} |")
    which = ("the cell's task queries (home to reach poses inside shelves and cages, and between them)" if args.tasks
             else "the first pairs of the 1,000-pair benchmark set (seed 12345)")
    lines += ["", f"The pc field alone (no straight segment first, no replanning), {which}; 'collides': the branches "
              "met and the exact Drake check found the path in collision; 'stalled': they never met (a minimum of T). "
              "Of each colliding path, "
              "densified at the scene's path resolution: the share of its samples in contact (self-contact or "
              "closer than d_min to an obstacle), the share of those in self-contact (averaged over the paths), "
              "and how deep it went into an obstacle (0 where only its own links touched); the field's own speed "
              "1 / |dT/ds| towards the query's goal at the samples in contact (the median of each path's median), "
              "against the speed it was trained to there (the contact speed, or the floor d_min / d_max)."]
    out = OUT.with_name(f"{args.out}.md")
    out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
