"""Probe: fine-tune a field on its own training data plus configurations mined from its failed plain descents.

    python benchmarks/probes/mined_finetune.py SCENE INIT.pt OUT.pt MINUTES PAIRS mine|none

The field ``INIT.pt`` plans ``PAIRS`` random free pairs (seed 777: not the benchmarks', the evaluation's
or the training probe's) with its plain descent; the samples of every colliding path that the exact
check rejects (densified at the scene's resolution) are drawn 20,000 times with a 0.004 jitter
(normalized units), given goals as the training data's are, and their speeds computed exactly; they join
30 % of the scene's training pairs (60,000: the warm start's share) and the field is fine-tuned from
``INIT.pt`` for ``MINUTES`` (the mining counts in them), the paper's losses alone (no roadmap terms), one
thread. ``none``: the same fine-tune without the mined rows (the control). Writes ``OUT.pt`` with a small
manifest (its ``settings``, for ``descent_failures.py``'s contact target).

Measured on generated cell 0 (``pc-drake cell 0``, its shipped-recipe field of 14.5 minutes; 8 minutes each,
the two side by side): 310 of the 1,000 plain descents collided, 73,235 samples in contact; the mined field
solves 2 of the 12 task queries as the control does, its speed in the shelves' boards 0.40 against the
control's 0.42 (trained to 0.1), and 218 / 215 of 300 random pairs (``benchmarks/results/mined_tasks.md``,
``mined_random.md``): the random pairs' crossings are not where the task queries cross.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

os.environ.setdefault("DRAKE_NUM_THREADS", "1")  # before pydrake is imported: one-thread checks

import numpy as np  # noqa: E402
import torch  # noqa: E402

from pc_drake.data.pairs import PairData, generate_pairs  # noqa: E402
from pc_drake.model.io import save_time_field  # noqa: E402
from pc_drake.pipeline import _warm_start, descent_probe  # noqa: E402
from pc_drake.planning import PlannerConfig, TimeFieldPlanner, make_test_pairs  # noqa: E402
from pc_drake.planning.result import Failure  # noqa: E402
from pc_drake.scene import Scene  # noqa: E402
from pc_drake.training.config import train_config_for  # noqa: E402
from pc_drake.training.trainer import Trainer  # noqa: E402

MINED_ROWS = 20000
JITTER = 0.004


def mined_rows(scene: Scene, init: str, pairs: int) -> tuple[PairData, int]:
    """The mined starts (normalized) with goals and exact speeds, and how many samples were mined."""
    planner = TimeFieldPlanner.load(scene, "pc", path=init, config=PlannerConfig(adaptive=False, straight_first=False))
    test = make_test_pairs(scene, pairs, seed=777)
    t0 = time.perf_counter()
    keep = []
    for r in planner.plan_many(test.q_start, test.q_goal):
        if r.failure is Failure.COLLIDES:
            x, _ = scene.densify(r.path)
            keep.append(x[~np.asarray(scene.is_free(x))])
    mined = np.concatenate(keep) if keep else np.zeros((0, scene.dof))
    print(f"mined {len(mined)} in-contact samples from {sum(len(k) > 0 for k in keep)} colliding paths of {pairs} "
          f"pairs in {time.perf_counter() - t0:.0f} s", flush=True)
    rng = np.random.default_rng(5)
    pick = rng.choice(len(mined), MINED_ROWS, replace=len(mined) < MINED_ROWS) if len(mined) else np.zeros(0, int)
    xs = scene.to_normalized(mined[pick]) if len(mined) else np.zeros((0, scene.dof))
    xs = np.clip(xs + rng.normal(0, JITTER, xs.shape), -0.5, 0.5)
    xg = np.empty_like(xs)
    todo = np.arange(len(xs))
    diag = np.sqrt(scene.dof)
    while len(todo):  # goals as the training data's: s + a random direction * U(0, 1) * the diagonal, in the box
        d = rng.normal(size=(len(todo), scene.dof))
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        cand = xs[todo] + d * rng.random((len(todo), 1)) * diag
        ok = np.all(np.abs(cand) <= 0.5, axis=1)
        xg[todo[ok]] = cand[ok]
        todo = todo[~ok]
    ss, sg = scene.speed(scene.from_normalized(xs)), scene.speed(scene.from_normalized(xg))
    print(f"mined rows {len(xs)}: start speed median {np.median(ss):.3f}, at the floor {np.mean(ss <= 0.1001):.2f}",
          flush=True)
    return PairData(xs=xs.astype(np.float32), xg=xg.astype(np.float32), speed_s=ss.astype(np.float32),
                    speed_g=sg.astype(np.float32)), len(mined)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scene")
    parser.add_argument("init")
    parser.add_argument("out")
    parser.add_argument("minutes", type=float)
    parser.add_argument("pairs", type=int)
    parser.add_argument("mode", choices=("mine", "none"))
    args = parser.parse_args()
    torch.set_num_threads(1)
    scene = Scene.load(args.scene)
    config = train_config_for(scene, "pc", {"minutes": args.minutes, "build_roadmap": False, "anchor_weight": 0.0,
                                            "data": {"num_pairs": 60000}})
    data = generate_pairs(scene, config.data, progress=False)
    t0 = time.perf_counter()
    mined = 0
    if args.mode == "mine":
        extra, mined = mined_rows(scene, args.init, args.pairs)
        data = PairData(xs=np.concatenate([data.xs, extra.xs]), xg=np.concatenate([data.xg, extra.xg]),
                        speed_s=np.concatenate([data.speed_s, extra.speed_s]),
                        speed_g=np.concatenate([data.speed_g, extra.speed_g]), sampler=data.sampler)
    config.minutes = max(0.5, args.minutes - (time.perf_counter() - t0) / 60.0)  # the mining counts in the budget
    trainer = Trainer(scene, config, Path(args.out).with_suffix(".run"), data=data, progress=False,
                      probe=descent_probe(scene, 50))
    _warm_start(trainer, args.init)
    summary = trainer.fit()
    path = save_time_field(Path(args.out), trainer.model, scene=scene, method="pc",
                           manifest={"training": summary, "settings": trainer.config.to_dict(), "mined": int(mined)})
    print("wrote", path, summary["steps"], "steps, probe SR", [p["sr"] for p in summary["probes"]], flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
