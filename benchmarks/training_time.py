"""The training-time table: optimizer steps per second of ``ntfields``, ``pntfields`` and ``pc``
(with its constraints on, and off as in its warm-up phase) per scene on these CPUs, measured
on short runs (after a warm-up) with the shipped settings, next to the wall time and steps of
every shipped model (from its manifest).

    python benchmarks/training_time.py [scenes ...] [--steps 60] [--threads 2]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import torch

from pc_drake.model.io import default_model_path
from pc_drake.scene import Scene, list_scenes
from pc_drake.training.config import train_config_for
from pc_drake.provenance import git_commit, machine_info
from pc_drake.training.trainer import Trainer

ROOT = Path(__file__).resolve().parents[1]
VARIANTS = [("ntfields", {}), ("pntfields", {}), ("pc", {"constraint_start": 1.0}), ("pc", {"constraint_start": 0.0})]


def steps_per_second(scene, method: str, extra: dict, steps: int, threads: int, pairs: int) -> float:
    config = train_config_for(scene, method, {"steps": 10 * steps, "threads": threads, "data": {"num_pairs": pairs},
                                              **extra})
    with tempfile.TemporaryDirectory() as tmp:
        trainer = Trainer(scene, config, tmp, progress=False)
        for _ in range(5):
            trainer.train_step()
        t0 = time.perf_counter()
        for _ in range(steps):
            trainer.train_step()
        return steps / (time.perf_counter() - t0)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="*")
    parser.add_argument("--steps", type=int, default=60)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--pairs", type=int, default=150000, help="training pairs (the shipped runs' cached data)")
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "training_time"))
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    rows = []
    for name in args.scenes or list_scenes("manipulator"):
        scene = Scene.load(name)
        row = {"scene": name, "steps_per_s": {}, "shipped": {}}
        for method, extra in VARIANTS:
            key = method if method != "pc" else ("pc (constraints on)" if extra["constraint_start"] == 0.0
                                                 else "pc (warm-up, speed only)")
            row["steps_per_s"][key] = steps_per_second(scene, method, extra, args.steps, args.threads, args.pairs)
            print(f"{name} {key}: {row['steps_per_s'][key]:.1f} steps/s", flush=True)
        for method in ("ntfields", "pntfields", "pc"):
            path = default_model_path(name, method).with_suffix(".json")
            if path.is_file():
                m = json.loads(path.read_text())
                row["shipped"][method] = {"steps": m["training"]["steps"],
                                          "wall_min": m["training"]["wall_time_s"] / 60,
                                          "threads": m["settings"].get("threads"),
                                          "sr": m["evaluation"]["adaptive"]["sr"],
                                          "sr_no_adaptive": m["evaluation"]["no_adaptive"]["sr"]}
        rows.append(row)
    head = (f"`python benchmarks/training_time.py --steps {args.steps} --threads {args.threads}` "
            f"({time.strftime('%Y-%m-%d %H:%M')}, commit {git_commit()}, {machine_info()['cpu_count']} cores)")
    keys = list(rows[0]["steps_per_s"])
    lines = [head, "", "| scene | " + " | ".join(f"{k} steps/s" for k in keys) + " | shipped models: steps, wall min (threads) |",
             "|---|" + "---|" * (len(keys) + 1)]
    for row in rows:
        shipped = "; ".join(f"{m}: {v['steps']:,}, {v['wall_min']:.1f} min ({v['threads']})" for m, v in row["shipped"].items())
        lines.append(f"| {row['scene']} | " + " | ".join(f"{row['steps_per_s'][k]:.1f}" for k in keys) + f" | {shipped} |")
    text = "\n".join(lines) + "\n"
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.with_suffix(".md").write_text(text)
    record = {"machine": machine_info(), "git_commit": git_commit(), "rows": rows}
    out.with_suffix(".json").write_text(json.dumps(record, indent=1))
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
