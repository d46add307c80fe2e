"""Serial against `--ray local` on this machine: a 100-pair, 4-method benchmark table and two
trainings, each run both ways by the CLI, side by side in one run; then an estimate for a cluster
of N nodes from the measured per-task costs.

    python benchmarks/ray_scaling.py            # about 15 minutes on 2 cores; nothing else running

Writes benchmarks/results/ray_scaling.{json,md}. Each mode gets a fresh cache folder, so both
generate their training data; the serial trainings use both cores (`--threads 2`, the default of
`pc-drake train`), the Ray tasks one core each.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
OUT = REPO / "benchmarks" / "results"
SCENE, METHODS, PAIRS, LIMIT = "arm4_crafted", "rrt_connect,lazy_prm_star,pc_noadapt,pc", 100, 5.0
TRAIN_SCENES = ["arm4_crafted", "arm6_crafted"]
TRAIN = ["--steps", "400", "--pairs", "20000", "--seed", "0", "--set", "roadmap_minutes=0.5"]
PC_DRAKE = str(Path(sys.executable).with_name("pc-drake"))


def _run(argv: list[str], cache: Path) -> float:
    env = {**os.environ, "PC_DRAKE_CACHE": str(cache)}
    t0 = time.perf_counter()
    subprocess.run([PC_DRAKE, *argv], cwd=REPO, env=env, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def main() -> None:
    work = Path(tempfile.mkdtemp(prefix="ray_scaling_"))
    bench = ["bench", SCENE, "--methods", METHODS, "--pairs", str(PAIRS), "--time-limit", str(LIMIT)]
    rows = {}
    rows["bench serial"] = _run([*bench, "--run-dir", str(work / "b1"), "--json", str(work / "serial.json")],
                                work / "c1")
    rows["bench --ray local"] = _run([*bench, "--run-dir", str(work / "b2"), "--json", str(work / "ray.json"),
                                      "--ray", "local"], work / "c2")
    serial_train = 0.0
    for scene in TRAIN_SCENES:
        serial_train += _run(["train", scene, "--threads", "2", "--out", str(work / "t1" / scene / "pc.pt"),
                              "--run-dir", str(work / "r1" / scene), *TRAIN], work / "c3")
    rows["2 trainings serial (2 threads each)"] = serial_train
    rows["2 trainings train-many --ray local (1 thread each)"] = _run(
        ["train-many", *TRAIN_SCENES, "--out-dir", str(work / "t2"), "--runs-dir", str(work / "r2"), *TRAIN],
        work / "c4")
    serial = json.loads((work / "serial.json").read_text())
    per_query = {m: serial["methods"][m]["summary"]["time_mean_ms"] / 1e3 for m in serial["methods"]}
    same = all([{k: v for k, v in r.items() if k != "time_s"} for r in serial["methods"][m]["records"]] ==
               [{k: v for k, v in r.items() if k != "time_s"}
                for r in json.loads((work / "ray.json").read_text())["methods"][m]["records"]]
               for m in ("pc_noadapt", "pc"))
    task_s = serial_train / len(TRAIN_SCENES)
    result = {"date": time.strftime("%Y-%m-%d %H:%M"), "machine": f"{os.cpu_count()} cores", "wall_s": rows,
              "bench": {"scene": SCENE, "methods": METHODS.split(","), "pairs": PAIRS, "time_limit_s": LIMIT,
                        "mean_query_s": per_query, "neural_records_identical": same},
              "training": {"scenes": TRAIN_SCENES, "args": TRAIN, "serial_task_s": task_s}}
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "ray_scaling.json").write_text(json.dumps(result, indent=1))
    total_query_s = sum(per_query.values()) * PAIRS
    lines = [f"### Serial vs `--ray local` ({result['machine']}, {result['date']})", "",
             "| job | wall time (s) |", "|---|---|"]
    lines += [f"| {k} | {v:.0f} |" for k, v in rows.items()]
    lines += ["", f"Benchmark: {SCENE}, {PAIRS} pairs, methods {METHODS}, time limit {LIMIT:g} s; the records of "
              f"the deterministic neural methods are {'identical' if same else 'NOT identical'} to the serial run's "
              "(time fields aside). Trainings: " + ", ".join(TRAIN_SCENES) + " with `" + " ".join(TRAIN) + "`.", "",
              "Estimate for N nodes of C cores (one worker per core; a worker's start, about 5 s, and the slowest "
              f"chunk on top): the table's {total_query_s:.0f} s of planning take about {total_query_s:.0f} / (N C) s; "
              f"a training task takes its budget (here {task_s / 60:.1f} min each, serially on 2 threads), so T tasks of one "
              "core each take ceil(T / (N C)) budgets. For example:", "",
              "| nodes x cores | 100-pair table (s) | 14 scenes x 1 method, 30 min each (min) |", "|---|---|---|"]
    for nodes, cores in ((1, 2), (4, 8), (16, 16)):
        workers = nodes * cores
        lines.append(f"| {nodes} x {cores} | {5 + total_query_s / workers:.0f} | {math.ceil(14 / workers) * 30} |")
    lines += ["", "`python benchmarks/ray_scaling.py`"]
    (OUT / "ray_scaling.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
