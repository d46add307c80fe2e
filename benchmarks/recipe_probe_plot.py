"""Plot the time-field recipe probe: plain-descent SR per scene and recipe, as grouped bars.

Reads the rows that ``benchmarks/replanning_variants.py ... --variants descent --model LABEL=PATH --out
field_recipe_probe`` wrote (``benchmarks/results/field_recipe_probe.json``) and writes
``field_recipe_probe.png`` beside it. The recipes (model labels) are described in
``docs/global_structure.md``.

    python benchmarks/recipe_probe_plot.py
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "results"

ORDER = ("shipped", "paper_f1", "bellman", "anchors+bellman", "anchors+bellman_far", "anchors+bellman_f6", "anchors_f1")
"""Bars in this order (labels not listed come after, alphabetically)."""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--stem", default="field_recipe_probe", help="results file stem under benchmarks/results/")
    args = parser.parse_args()
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for r in json.loads((RESULTS / f"{args.stem}.json").read_text())["rows"] if r["variant"] == "descent"]
    scenes = sorted({r["scene"] for r in rows})
    labels = sorted({r["model"] for r in rows}, key=lambda m: (ORDER.index(m) if m in ORDER else len(ORDER), m))
    sr = {(r["scene"], r["model"]): 100.0 * r["sr"] for r in rows}
    fig, ax = plt.subplots(figsize=(11, 4.6))
    width = 0.8 / len(labels)
    for k, label in enumerate(labels):
        xs = [i + (k - (len(labels) - 1) / 2) * width for i, s in enumerate(scenes) if (s, label) in sr]
        ys = [sr[(s, label)] for s in scenes if (s, label) in sr]
        ax.bar(xs, ys, width, label="shipped before (ffa08db)" if label == "shipped" else label)
    ax.set_xticks(range(len(scenes)), scenes, rotation=20, ha="right", fontsize=8)
    ax.set_ylabel("plain descent SR % (300 pairs)")
    ax.set_title("The field alone: plain descent (no replanning) by training recipe, equal wall time")
    ax.legend(fontsize=8, ncol=2)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    out = RESULTS / f"{args.stem}.png"
    fig.savefig(out, dpi=110)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
