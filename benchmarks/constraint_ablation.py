"""Equal-wall-time comparison of training methods (the constraint ablation), one scene.

Trains each listed method for the same wall-clock budget on the same cached pairs and
reports SR/CSR without adaptive replanning on the same held-out pairs (exact Drake check).
Runs the methods one after another (never concurrently: two torch processes on two cores
slow each other down many times over).

    python benchmarks/constraint_ablation.py arm4_crafted --minutes 4 --methods ntfields pc [--pairs 300]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np

from pc_drake.planning import PlannerConfig, TimeFieldPlanner, make_test_pairs
from pc_drake.scene import Scene
from pc_drake.training import Trainer, train_config_for

RESULTS = Path(__file__).resolve().parent / "results"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scene")
    parser.add_argument("--methods", nargs="+", default=["ntfields", "pntfields", "pc"])
    parser.add_argument("--minutes", type=float, default=4.0)
    parser.add_argument("--pairs", type=int, default=300)
    parser.add_argument("--train-pairs", type=int, default=100_000)
    args = parser.parse_args()
    scene = Scene.load(args.scene)
    test = make_test_pairs(scene, args.pairs)
    rows = []
    for method in args.methods:
        config = train_config_for(scene, method, {"minutes": args.minutes, "data": {"num_pairs": args.train_pairs}})
        with tempfile.TemporaryDirectory() as run_dir:
            trainer = Trainer(scene, config, run_dir, progress=False)
            summary = trainer.fit()
        planner = TimeFieldPlanner(scene, trainer.model, PlannerConfig(adaptive=False, straight_first=False))
        results = planner.plan_many(test.q_start, test.q_goal)
        ok = np.array([r.success for r in results])
        row = {"method": method, "minutes": args.minutes, "steps": summary["steps"],
               "final_loss": summary["final_loss"], "sr": float(ok.mean()),
               "csr": float(ok[test.challenging].mean()), "pairs": args.pairs}
        rows.append(row)
        print(json.dumps(row), flush=True)
    RESULTS.mkdir(parents=True, exist_ok=True)
    out = RESULTS / f"constraint_ablation_{args.scene}.json"
    out.write_text(json.dumps({"scene": args.scene, "date": time.strftime("%Y-%m-%d %H:%M"), "rows": rows}, indent=2))


if __name__ == "__main__":
    main()
