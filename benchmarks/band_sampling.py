"""Near-obstacle training starts: rejection from uniform against band walks, side by side.

For each scene, the same number of band starts drawn both ways (``PairDataConfig.band_sampler``
'rejection' and 'walk', ``pc_drake.data.band_walk``), counting the exact speed queries and the
wall time, and comparing the two speed distributions (two-sample Kolmogorov-Smirnov statistic;
samples of one walk are correlated, so read it as a distance, not a p-value). 'auto' walks where
the band holds under 5 % of the box. Run with nothing else on the machine:

    python benchmarks/band_sampling.py [--scenes S ...] [--samples N]

Writes ``benchmarks/results/band_sampling.{md,json,png}``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from scipy.stats import ks_2samp

from pc_drake.data.pairs import PairDataConfig, exact_speed_source, generate_pairs
from pc_drake.files import write_json_atomic, write_text_atomic
from pc_drake.scene import Scene

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"
SCENES = [str(HERE / "scenes" / "arm4_sparse.yaml"), str(HERE / "scenes" / "ur5_pedestal_shelf.yaml"),
          "ur5_single_cabinet", "arm4_crafted"]


def draw(scene, sampler: str, n: int) -> dict:
    count = [0]
    exact = exact_speed_source(scene)

    def source(q):
        count[0] += len(q)
        return exact(q)

    t0 = time.perf_counter()
    data = generate_pairs(scene, PairDataConfig(num_pairs=n, near_fraction=1.0, band_sampler=sampler, seed=3),
                          speed_source=source, use_cache=False, progress=False)
    wall = time.perf_counter() - t0
    goal_share = n / count[0]  # the goals' queries, one per pair, are the same both ways: left out
    return {"speeds": data.speed_s, "queries": count[0] - n, "wall_s": wall * (1 - goal_share),
            "unique": int(len(np.unique(data.xs, axis=0)))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenes", nargs="+", default=SCENES)
    parser.add_argument("--samples", type=int, default=30_000)
    args = parser.parse_args()
    rows, curves = [], {}
    for name in args.scenes:
        scene = Scene.load(name)
        probe = np.random.default_rng(0).random((20_000, scene.dof)) - 0.5
        lo, hi = scene.speed_range()
        sp = scene.speed(scene.from_normalized(probe))
        band = float(np.mean((sp > lo + 1e-6) & (sp < hi - 1e-6)))
        rej, walk = draw(scene, "rejection", args.samples), draw(scene, "walk", args.samples)
        row = {"scene": scene.name, "dof": scene.dof, "band_fraction": band, "samples": args.samples,
               "auto": "walk" if band < PairDataConfig().walk_below else "rejection",
               "rejection_queries_per_sample": rej["queries"] / args.samples,
               "walk_queries_per_sample": walk["queries"] / args.samples,
               "rejection_s": rej["wall_s"], "walk_s": walk["wall_s"], "speedup": rej["wall_s"] / walk["wall_s"],
               "walk_unique_share": walk["unique"] / args.samples,
               "ks_statistic": float(ks_2samp(rej["speeds"], walk["speeds"]).statistic),
               "speed_quantiles_rejection": np.quantile(rej["speeds"], [0.1, 0.5, 0.9]).tolist(),
               "speed_quantiles_walk": np.quantile(walk["speeds"], [0.1, 0.5, 0.9]).tolist()}
        rows.append(row)
        curves[scene.name] = (rej["speeds"], walk["speeds"])
        print(json.dumps({k: v for k, v in row.items() if not k.startswith("speed_q")}))
    RESULTS.mkdir(exist_ok=True)
    write_json_atomic(RESULTS / "band_sampling.json", rows, indent=2)
    lines = [f"# Band starts: rejection sampling against band walks ({args.samples:,} samples per scene and sampler)", "",
             "| scene | dof | share of the box in the band | 'auto' picks | speed queries per sample: rejection / walk | "
             "wall s: rejection / walk | faster | distinct walk samples | KS statistic (speeds) | "
             "speed 10/50/90 %: rejection / walk |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        q_r, q_w = r["speed_quantiles_rejection"], r["speed_quantiles_walk"]
        lines.append(f"| {r['scene']} | {r['dof']} | {100 * r['band_fraction']:.1f} % | {r['auto']} | "
                     f"{r['rejection_queries_per_sample']:.1f} / {r['walk_queries_per_sample']:.1f} | "
                     f"{r['rejection_s']:.1f} / {r['walk_s']:.1f} | {r['speedup']:.1f}x | "
                     f"{100 * r['walk_unique_share']:.1f} % | {r['ks_statistic']:.3f} | "
                     f"{'/'.join(f'{v:.2f}' for v in q_r)} / {'/'.join(f'{v:.2f}' for v in q_w)} |")
    lines += ["", "Wall time and queries exclude the goals' speed queries (one per pair either way). One chunk of "
              "20,000 uniform configurations seeds the walks, so the walk's cost per sample falls further with the "
              "data's size (150,000 band starts in a default training). `python benchmarks/band_sampling.py`."]
    write_text_atomic(RESULTS / "band_sampling.md", "\n".join(lines) + "\n")
    _plot(curves, RESULTS / "band_sampling.png")


def _plot(curves: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(curves), figsize=(4.2 * len(curves), 3.2), squeeze=False)
    for ax, (name, (rej, walk)) in zip(axes[0], curves.items()):
        bins = np.linspace(min(rej.min(), walk.min()), max(rej.max(), walk.max()), 40)
        ax.hist(rej, bins=bins, histtype="step", density=True, label="rejection")
        ax.hist(walk, bins=bins, histtype="step", density=True, label="band walks")
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("speed at the start")
    axes[0][0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    main()
