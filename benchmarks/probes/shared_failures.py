"""Probe: do different fields of one scene fail on the same pairs? The per-pair successes of the
rows of a ``benchmarks/replanning_variants.py`` results file (one variant, several ``--model``s),
compared pair by pair.

    python benchmarks/probes/shared_failures.py benchmarks/results/fourier_capacity_1000.json [--variant field]
        [--bench benchmarks/results/bench1000_arm6_crafted.json]

Per scene: each model's failures, the failures of the reference model (``--reference``, default
'shipped') that every other model shares, and the share of the pairs that some model solves. With
``--bench`` (a 1,000-pair benchmark file of the same pairs): how many of the shared failures a method
other than pc's own solved (RRT-Connect, LazyPRM*, NTFields, P-NTFields), and the reference's SR on
those solvable pairs. Decided: arm6's plain-descent failures are a hard core that no recipe tried
moves (the shipped field, twice the Fourier scale and twice the Fourier features: 171 of the shipped
field's 212 failures fail with all three; with the three contact-speed fields 167), and of those 167
only 48 are solvable by another method: the shipped field's plain descent solves 89.4 % of the
solvable pairs. The lever is the way round obstacles on a few dozen pairs, not the network's input
frequencies.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", help="a replanning_variants.py .json file")
    parser.add_argument("--variant", default="field")
    parser.add_argument("--reference", default="shipped", help="the model whose failures are followed")
    parser.add_argument("--bench", help="a benchmark .json of the same pairs: which shared failures other methods solve")
    args = parser.parse_args()
    path = Path(args.results)
    try:
        rows = json.loads(path.read_text())["rows"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        print(f"shared_failures: cannot read {path}: {exc}", file=sys.stderr)
        return 2
    by_scene: dict[str, dict[str, np.ndarray]] = defaultdict(dict)
    for r in rows:
        if r.get("variant") == args.variant and r.get("successes") is not None:
            by_scene[r["scene"]][r["model"]] = np.asarray(r["successes"], dtype=bool)
    if not by_scene:
        print(f"shared_failures: no rows of variant {args.variant!r} with per-pair successes in {path}", file=sys.stderr)
        return 2
    solvable = _solvable(Path(args.bench)) if args.bench else None
    if args.bench and solvable is None:
        return 2
    print(f"`python benchmarks/probes/shared_failures.py {path} --variant {args.variant}"
          + (f" --bench {args.bench}`\n" if args.bench else "`\n"))
    extra = " shared failures another method solves | reference's SR on solvable pairs % |"
    print("| scene | models | pairs | failures per model | reference's failures that every model shares | "
          "solved by some model % |" + (extra if solvable is not None else ""))
    print("|---" * (8 if solvable is not None else 6) + "|")
    for scene, models in sorted(by_scene.items()):
        if len({len(v) for v in models.values()}) != 1:
            print(f"shared_failures: {scene}: the models were scored on different numbers of pairs", file=sys.stderr)
            return 2
        ref = args.reference if args.reference in models else next(iter(models))
        ok = np.stack(list(models.values()))
        shared = int((~ok).all(0).sum())
        fails = ", ".join(f"{m} {int((~v).sum())}" for m, v in models.items())
        line = (f"| {scene} | {len(models)} | {ok.shape[1]} | {fails} | {shared} of {int((~models[ref]).sum())} ({ref}) | "
                f"{100 * ok.any(0).mean():.1f} |")
        if solvable is not None and solvable[0] != scene:
            line += " - | - |"  # the benchmark file is another scene's
        elif solvable is not None:
            solvable = solvable[1]
            if len(solvable) != ok.shape[1]:
                print(f"shared_failures: {args.bench} has {len(solvable)} pairs, the models {ok.shape[1]}", file=sys.stderr)
                return 2
            core = (~ok).all(0)
            line += f" {int((core & solvable).sum())} of {shared} | {100 * models[ref][solvable].mean():.1f} |"
        print(line)
    return 0


def _solvable(bench: Path) -> tuple[str, np.ndarray] | None:
    """A benchmark file's scene and, per pair, whether a method that is not pc's own solved it (None:
    unreadable)."""
    try:
        data = json.loads(bench.read_text())
        out = np.zeros(int(data["pairs"]), dtype=bool)
        for name, method in data["methods"].items():
            if not name.startswith("pc"):
                for rec in method["records"]:
                    out[int(rec["pair"])] |= bool(rec["success"])
    except (OSError, ValueError, KeyError, TypeError, IndexError) as exc:
        print(f"shared_failures: cannot read {bench}: {exc}", file=sys.stderr)
        return None
    return str(data.get("scene", "")), out


if __name__ == "__main__":
    raise SystemExit(main())
