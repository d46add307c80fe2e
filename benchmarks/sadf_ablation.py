"""The paper's SADF ablation on one manipulator scene, and the measured effect of the SADF's uses.

Time fields (method ``pc``) trained with the same recipe and step count as the shipped model,
differing only in the distance behind their training speeds:
  (i)   ``exact``:  Drake's exact clearance (the shipped model ``models/<scene>/pc.pt``);
  (ii)  ``points``: the environment's exact distance at 32 surface points per link;
  (iii) ``sadf``:   the learned SADF (``models/<scene>/sadf.pt``).
Each is planned on the same 1,000 held-out pairs, with and without adaptive replanning; every
success is the exact Drake path check's. Also measured:
  - the speed of each source when generating training data (configurations per second);
  - use (c): the shipped model's adaptive replanning with the SADF as its collision oracle.
Use (b) (``--sadf-waypoints`` in training) is a further training: add ``sadf_waypoints`` to
``--sources``.

Models go to ``runs/sadf_ablation/<scene>/`` and resume there (rerun to continue; ``--train-only``
lets two copies train different variants side by side); results to
``benchmarks/results/sadf_ablation_<scene>.{json,md}``, added to the earlier results of the same scene
and number of pairs (a run of ``--sources sadf_waypoints`` keeps the other rows; two copies evaluating
different variants of one scene side by side both land). Single-threaded by default, so that it can
share the two cores with another job.

    nohup python benchmarks/sadf_ablation.py arm4_crafted > runs/sadf_ablation_arm4.log 2>&1 &
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch

from pc_drake.model.io import default_model_path, load_time_field
from pc_drake.paths import DATA_HOME, REPO_ROOT
from pc_drake.planning import PlannerConfig, TimeFieldPlanner, make_test_pairs
from pc_drake.planning.evaluate import evaluate_planner
from pc_drake.scene import Scene
from pc_drake.provenance import git_commit

RESULTS = Path(__file__).resolve().parent / "results"
LABELS = {"exact": "(i) exact distance", "points": "(ii) 32 surface points", "sadf": "(iii) SADF",
          "sadf_waypoints": "SADF speeds and SADF waypoint checks (use b)"}


def source_rates(scene, n: int, workers: int) -> dict:
    """Configurations per second of each speed source on the same ``n`` configurations."""
    from pc_drake.sadf.points import points_speed_source
    from pc_drake.sadf.train import load_sadf
    from pc_drake.sadf.uses import sadf_speed_source

    q = scene.sample_uniform(n, np.random.default_rng(7))
    field = load_sadf(scene)
    sources = {"exact": lambda x: scene.speed(x, workers=workers), "points": points_speed_source(scene),
               "sadf": sadf_speed_source(field), "sadf, far links skipped": sadf_speed_source(field, skip_far=True)}
    out = {}
    for name, fn in sources.items():
        fn(q[:64])  # warm up
        t = time.perf_counter()
        fn(q)
        dt = time.perf_counter() - t
        out[name] = {"configs": n, "seconds": dt, "configs_per_s": n / dt}
    return out


def train_variant(scene, source: str, steps: int, minutes: float, threads: int, num_pairs: int, folder: Path):
    from pc_drake.pipeline import train

    out = folder / f"pc_{source}.pt"
    if out.exists():
        return out
    run_dir = folder / f"run_{source}"
    train(scene, "pc", minutes=minutes, steps=steps, resume=(run_dir / "checkpoint.pt").exists(), out=out, run_dir=run_dir,
          overrides={"threads": threads, "data": {"num_pairs": num_pairs}},
          speeds="sadf" if source.startswith("sadf") else source, sadf_waypoints=source == "sadf_waypoints")
    return out


def evaluate(scene, path: Path, pairs, oracle=None) -> dict:
    model, manifest = load_time_field(path, scene=scene)
    row = {"model": str(path.relative_to(REPO_ROOT)) if path.is_relative_to(REPO_ROOT) else str(path),
           "evaluated": time.strftime("%Y-%m-%d %H:%M"), "commit": git_commit(),
           "steps": manifest["training"]["steps"], "train_minutes": manifest["training"]["wall_time_s"] / 60,
           "data_seconds": manifest["training"].get("data_seconds")}
    for adaptive in (False, True):
        planner = TimeFieldPlanner(scene, model, PlannerConfig(adaptive=adaptive), oracle=oracle)
        stats, _ = evaluate_planner(planner, pairs, batch=100)
        row["adaptive" if adaptive else "no_adaptive"] = stats
    return row


OLD_EVALUATION = "4b6cdb0"  # the commit of the evaluations that carry no stamp (session 4)


def previous_results(path: Path, scene: str, pairs: int) -> dict:
    """The earlier results of this scene on the same number of pairs, so that a run of some variants adds to them."""
    if path.exists():
        res = json.loads(path.read_text())
        if res.get("scene") == scene and res.get("pairs") == pairs:
            return res
    return {"variants": {}}


def to_markdown(res: dict) -> str:
    lines = [f"# SADF ablation: {res['scene']}", "",
             f"`{res['command']}` ({res['date']}, commit {res['commit']}, {res['pairs']} pairs, seed 12345, "
             f"torch threads {res['threads']})", "",
             "Time fields (method pc, same recipe and step count) trained on speeds from each distance; "
             "every success is the exact Drake path check's. Times are per query, planned in batches of 100 "
             "(with adaptive replanning).", "",
             "| training speeds | steps | train min | SR % | CSR % | SR % no adaptive | CSR % no adaptive | ms/query | "
             "evaluated at |",
             "|---|---|---|---|---|---|---|---|---|"]
    order = list(LABELS)
    for name, row in sorted(res["variants"].items(), key=lambda kv: order.index(kv[0]) if kv[0] in order else len(order)):
        a, n = row["adaptive"], row["no_adaptive"]
        lines.append(f"| {LABELS.get(name, name)} | {row['steps']} | {row['train_minutes']:.1f} | {100 * a['sr']:.1f} | "
                     f"{100 * a['csr']:.1f} | {100 * n['sr']:.1f} | {100 * n['csr']:.1f} | {a['time_mean_ms']:.1f} | "
                     f"{row.get('commit', OLD_EVALUATION)} |")
    if any("commit" not in row for row in res["variants"].values()):
        lines += ["", f"Rows evaluated at {OLD_EVALUATION} predate the coarse-to-fine check of candidate detours "
                  "(commit 83bef49, which keeps every verdict: `benchmarks/replanning_check.py` compares them); their times are "
                  "not comparable with later rows."]
    if res.get("oracle"):
        lines += ["", "Use (c): the shipped model's adaptive replanning with each collision oracle"
                  + (f" (evaluated at {OLD_EVALUATION})." if "commit" not in res["oracle"].get("SADF", {"commit": 1})
                     else "."), "",
                  "| oracle | SR % | CSR % | replanned | rescued | ms/query |", "|---|---|---|---|---|---|"]
        for name, a in res["oracle"].items():
            lines.append(f"| {name} | {100 * a['sr']:.1f} | {100 * a['csr']:.1f} | {a['replanned']} | "
                         f"{a['replanned_success']} | {a['time_mean_ms']:.1f} |")
    if "sources" in res:
        lines += ["", f"Speed sources when generating training data ({res['source_workers']} Drake worker(s) for exact; "
                  "same configurations):", "", "| source | configs/s |", "|---|---|"]
        for name, r in res["sources"].items():
            lines.append(f"| {name} | {r['configs_per_s']:.0f} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scene")
    parser.add_argument("--sources", nargs="+", default=["exact", "points", "sadf"],
                        choices=["exact", "points", "sadf", "sadf_waypoints"])
    parser.add_argument("--pairs", type=int, default=1000)
    parser.add_argument("--steps", type=int, help="training steps (default: the shipped pc model's)")
    parser.add_argument("--minutes", type=float, default=60.0, help="wall-clock cap per training")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--workers", type=int, default=1, help="Drake workers for the exact source's rate")
    parser.add_argument("--rate-configs", type=int, default=20_000)
    parser.add_argument("--no-oracle", action="store_true", help="skip use (c)")
    parser.add_argument("--no-rates", action="store_true", help="skip (keep) the speed sources' rates")
    parser.add_argument("--train-only", action="store_true",
                        help="only train the listed variants (two copies can share the cores; rerun to evaluate)")
    parser.add_argument("--folder", help="models and checkpoints (default runs/sadf_ablation/<scene>)")
    parser.add_argument("--results", help="results prefix (default benchmarks/results/sadf_ablation_<scene>)")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)

    scene = Scene.load(args.scene)
    shipped = default_model_path(scene.name, "pc")
    _, manifest = load_time_field(shipped, scene=scene)
    steps = args.steps or manifest["training"]["steps"]
    num_pairs = manifest["settings"]["data"]["num_pairs"]
    folder = Path(args.folder) if args.folder else DATA_HOME / "runs" / "sadf_ablation" / scene.name
    folder.mkdir(parents=True, exist_ok=True)
    if args.train_only:
        for source in args.sources:
            if source != "exact":
                print("trained", train_variant(scene, source, steps, args.minutes, args.threads, num_pairs, folder))
        return
    pairs = make_test_pairs(scene, args.pairs)
    out = Path(args.results) if args.results else RESULTS / f"sadf_ablation_{scene.name}"
    res = previous_results(out.with_suffix(".json"), scene.name, args.pairs)
    res.update({"scene": scene.name, "date": time.strftime("%Y-%m-%d %H:%M"), "commit": git_commit(),
                "pairs": args.pairs, "threads": args.threads,
                "command": "python benchmarks/sadf_ablation.py " + args.scene})
    if not args.no_rates:
        res["sources"] = source_rates(scene, args.rate_configs, args.workers)
        res["source_workers"] = args.workers
    for source in args.sources:
        path = shipped if source == "exact" else train_variant(scene, source, steps, args.minutes, args.threads,
                                                                 num_pairs, folder)
        res["variants"][source] = evaluate(scene, path, pairs)
        print(json.dumps({source: {k: res["variants"][source][k]["sr"] for k in ("adaptive", "no_adaptive")}}), flush=True)
    if not args.no_oracle:
        from pc_drake.sadf.train import load_sadf
        from pc_drake.sadf.uses import SADFOracle

        model, _ = load_time_field(shipped, scene=scene)
        res["oracle"] = {}
        for name, oracle in (("exact (Drake)", None), ("SADF", SADFOracle(load_sadf(scene)))):
            if oracle is None and "exact" in args.sources:  # the same run as variant (i) with adaptive replanning
                res["oracle"][name] = res["variants"]["exact"]["adaptive"]
                continue
            planner = TimeFieldPlanner(scene, model, PlannerConfig(adaptive=True), oracle=oracle)
            res["oracle"][name], _ = evaluate_planner(planner, pairs, batch=100)
            res["oracle"][name]["commit"] = git_commit()
    out.parent.mkdir(parents=True, exist_ok=True)
    # re-read: another copy (other variants, same scene) may have written since this one started
    latest = previous_results(out.with_suffix(".json"), scene.name, args.pairs)
    for key in ("variants", "oracle"):
        merged = {**latest.get(key, {}), **res.get(key, {})}
        if merged:
            res[key] = merged
    res = {**latest, **res}
    out.with_suffix(".json").write_text(json.dumps(res, indent=2))
    out.with_suffix(".md").write_text(to_markdown(res))
    print(to_markdown(res))


if __name__ == "__main__":
    main()
