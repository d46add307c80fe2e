"""Replanning variants of one shipped pc model, side by side on the same pairs.

The shipped ``models/<scene>/pc.pt`` plans the first ``--pairs`` of the benchmark's 1,000-pair
set (seed 12345, the same pairs as ``benchmarks/results/rigid/<scene>_pc1000.json`` and
``bench1000_<scene>.json``) with each planner variant; every success is verified by the
harness's exact Drake check (``verify``). Variants:

- ``descent``: the plain descent (the field's own quality);
- ``paper_planner``: the paper's planner (``PlannerConfig.paper()``: its three rounds alone);
- ``paper``: the rounds of hypersphere candidates alone, with our two larger rounds (``global_candidates=0``);
- ``stalled``: ``paper``, also accepting a stalled descent whose straight join happens to be free;
- ``global32``: after the rounds, a global round (512 uniform candidates
  ranked by T(s, c) + T(c, g), the best 32 descended; ``PlannerConfig.global_candidates``);
- ``global16``, ``global64``, ``global16_2048``: other sizes of that round;
- ``roadmap_after``: after the rounds, the route through the scene's roadmap
  (``models/<scene>/roadmap.npz``) instead of the global round;
- ``roadmap_after_one``: a descent that stalled goes to the roadmap at once, one whose path collides
  after the first round (``route_after_rounds=1``);
- ``roadmap``: the shipped default: every failed descent goes to the roadmap first, the rounds after it;
- ``roadmap_before_rounds``: ``route_after_rounds=0``, the default (rows of that name predate the default);
- ``proofs``: the shipped default with collision proofs (``PlannerConfig.collision_proofs``).

``--model LABEL=PATH`` plans with another model file (and the ``roadmap.npz`` beside it) instead
of the shipped one; rows are keyed by scene, model label and variant, so two models of a scene
(e.g. the paper's recipe and one trained with roadmap anchors) sit side by side.

Results: ``benchmarks/results/replanning_variants.{md,json}`` (rows merged by scene, model, variant).

    OMP_NUM_THREADS=1 python benchmarks/replanning_variants.py se2_line_cluttered --pairs 200
    python benchmarks/replanning_variants.py se2_house_piano --model anchors=runs/anchors/se2_house_piano/pc.pt
    python benchmarks/replanning_variants.py --render --out directions_probe    # OUT.md again from OUT.json
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from pc_drake.benchmark import verify
from pc_drake.benchmark.report import write_report
from pc_drake.planning import PlannerConfig, TimeFieldPlanner, make_test_pairs
from pc_drake.planning.planner import STAGES
from pc_drake.scene import Scene
from pc_drake.provenance import git_commit

OUT = Path(__file__).resolve().parent / "results" / "replanning_variants"
VARIANTS = {
    "descent": {"adaptive": False},
    "field": {"adaptive": False, "straight_first": False},
    "field_patient": {"adaptive": False, "straight_first": False, "patience": 600, "max_iters": 600},
    "paper_planner": {k: getattr(PlannerConfig.paper(), k) for k in ("rounds", "global_candidates", "roadmap")},
    "paper": {"global_candidates": 0, "roadmap": False},
    "stalled": {"global_candidates": 0, "accept_stalled": True, "roadmap": False},
    "global16": {"global_candidates": 512, "global_descents": 16, "roadmap": False},
    "global32": {"roadmap": False},
    "global64": {"global_candidates": 1024, "global_descents": 64, "roadmap": False},
    "global16_2048": {"global_candidates": 2048, "global_descents": 16, "roadmap": False},
    "roadmap_after": {"roadmap_first": False, "route_after_rounds": None},
    "roadmap_after_one": {"route_after_rounds": 1},
    "roadmap": {},
    "roadmap_before_rounds": {"route_after_rounds": 0},
    "proofs": {"collision_proofs": True},
}


def run_variant(scene, name: str, pairs, n: int, model: tuple[str, str | None] = ("shipped", None)) -> dict:
    planner = TimeFieldPlanner.load(scene, "pc", path=model[1], config=PlannerConfig(**VARIANTS[name]))
    planner.plan(pairs.q_start[0], pairs.q_goal[0])  # warm-up
    ok, times, lengths, stages = [], [], [], []
    for i in tqdm(range(n), desc=f"{scene.name} {name}", unit="pair"):
        t0 = time.perf_counter()
        r = planner.plan(pairs.q_start[i], pairs.q_goal[i])
        times.append(time.perf_counter() - t0)
        good = r.success and verify(scene, r.path, pairs.q_start[i], pairs.q_goal[i])[0]  # claimed and exact
        ok.append(good)
        stages.append(r.stage if good else "")
        lengths.append(scene.path_length(r.path) if good else np.nan)
    ok, times = np.array(ok), np.array(times)
    ch = pairs.challenging[:n]
    return {"scene": scene.name, "model": model[0], "model_file": model[1] or "shipped", "variant": name,
            "settings": VARIANTS[name], "pairs": n,
            "sr": float(ok.mean()), "csr": float(ok[ch].mean()) if ch.any() else None,
            "length_mean": float(np.nanmean(lengths)) if ok.any() else None,
            "time_median_ms": float(np.median(times) * 1e3), "time_mean_ms": float(times.mean() * 1e3),
            "time_p95_ms": float(np.percentile(times, 95) * 1e3), "successes": ok.tolist(),
            "stages": {st: int(sum(x == st for x in stages)) for st in STAGES},
            "date": time.strftime("%Y-%m-%d %H:%M"), "git_commit": git_commit()}


def report(out: Path, rows: dict, *, quiet: bool = True) -> None:
    """``out.md`` from the rows (keyed by scene, model, variant) and ``out.json`` with them."""
    rows = {k: r for k, r in rows.items() if r["variant"] in VARIANTS}  # rows of retired variants go
    lines = ["| scene | model | variant | pairs | SR % | CSR % | solved by " + " / ".join(STAGES) + " | "
             "length | time median / mean / p95 (ms) | commit |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in sorted(rows.values(), key=lambda r: (r["scene"], r.get("model", "shipped"), list(VARIANTS).index(r["variant"]))):
        csr = "-" if r["csr"] is None else f"{100 * r['csr']:.1f}"
        length = "-" if r["length_mean"] is None else f"{r['length_mean']:.3g}"
        st = r.get("stages")
        st = " / ".join(str(st.get(k, 0)) for k in STAGES) if st else "-"
        lines.append(f"| {r['scene']} | {r.get('model', 'shipped')} | {r['variant']} | {r['pairs']} | "
                     f"{100 * r['sr']:.1f} | {csr} | {st} | {length} | "
                     f"{r['time_median_ms']:.0f} / {r['time_mean_ms']:.0f} / {r['time_p95_ms']:.0f} | "
                     f"{r['git_commit']} |")
    lines += ["", "Same pairs for every variant of a scene (the first N of the 1,000-pair benchmark set, "
              "seed 12345); a success is a path the planner claimed and the exact Drake path check passed; "
              "one torch thread. CSR and length '-': a row measured when unclaimed free paths counted, "
              "rescored from its claimed successes (per-pair flags not kept). "
              "Variants: " + "; ".join(f"{k} = {v or 'the default planner'}" for k, v in VARIANTS.items()
                                       if any(r["variant"] == k for r in rows.values())) + "."]
    write_report(out, lines, list(rows.values()), quiet=quiet)


def claimed_only(row: dict) -> dict:
    """A row written when a free path the planner had not claimed (a stalled descent's joined
    branches) counted as a success, rescored: its claimed successes are those with a stage. The
    per-pair flags are unknown, so its CSR and length become unknown too (``rescored``)."""
    if not row.get("stages"):  # rows from before the stages were kept: nothing to tell them by
        return row
    claimed = sum(row["stages"].values())
    if row.get("successes") is not None and claimed < sum(row["successes"]):
        row.update(sr=claimed / row["pairs"], csr=None, length_mean=None, successes=None, rescored=True)
    return row


def _stored(out: Path) -> dict:
    path = out.with_suffix(".json")
    return {(r["scene"], r.get("model", "shipped"), r["variant"]): claimed_only(r)
            for r in (json.loads(path.read_text())["rows"] if path.is_file() else [])}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("scenes", nargs="*")
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    parser.add_argument("--pairs", type=int, default=200, help="the first N of the 1,000-pair set")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--model", metavar="LABEL=PATH", help="plan with this model file instead of the shipped one")
    parser.add_argument("--out", default=OUT.name, help="results file stem under benchmarks/results/ "
                        "(default replanning_variants)")
    parser.add_argument("--render", action="store_true", help="only rewrite OUT.md from the rows of OUT.json")
    args = parser.parse_args()
    out = OUT.with_name(args.out)
    if args.render:
        report(out, _stored(out))
        return
    if not args.scenes:
        parser.error("name at least one scene (or --render)")
    model = tuple(args.model.split("=", 1)) if args.model else ("shipped", None)
    torch.set_num_threads(args.threads)
    mine: dict = {}  # this run's rows win over the file's; the file's others are kept (another copy's)
    for scene_name in args.scenes:
        scene = Scene.load(scene_name)
        pairs = make_test_pairs(scene, 1000, seed=12345)
        for name in args.variants:
            mine[(scene_name, model[0], name)] = run_variant(scene, name, pairs, args.pairs, model)
            rows = _stored(out)
            rows.update(mine)
            report(out, rows, quiet=not (scene_name == args.scenes[-1] and name == args.variants[-1]))


if __name__ == "__main__":
    main()
