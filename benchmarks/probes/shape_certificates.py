"""Probe: the certificates with the shapes' own distance bounds (``pc_drake.scene.hull_distance``)
against the sphere cover alone, on the same configurations and paths, side by side.

    python benchmarks/probes/shape_certificates.py [scenes ...] [--pairs 300] [--rounds 5]

Per scene: of the free samples (Drake's verdict) every 16th sample along random straight segments
(seed 5, held out from training), the share each certifier proves free (the rest go to Drake at
15-150 us each); the cost of one certificate evaluation on those samples; and the exact check of
the free segments (``Scene.paths_free``, certificates then Drake for what they leave), in ms per
segment and Drake configurations per segment. The two certifiers take turns, ``--rounds`` times;
medians (``benchmarks/results/shape_certificates.md``). Decided: the shapes' bounds stay on
(``Certifier(shapes=True)``, the default).
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("DRAKE_NUM_THREADS", "1")  # before pydrake is imported: one-thread checks

import numpy as np  # noqa: E402

from pc_drake.planning import make_test_pairs  # noqa: E402
from pc_drake.provenance import git_commit  # noqa: E402
from pc_drake.scene import Scene  # noqa: E402
from pc_drake.scene.certify import Certifier  # noqa: E402

DEFAULT = ["arm4_crafted", "arm6_crafted", "ur5_single_cabinet", "ur5_dual_cabinet", "panda_cabinet",
           "se2_house_piano", "se3_apartment_bird"]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="*", default=DEFAULT)
    parser.add_argument("--pairs", type=int, default=300)
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    print(f"`python benchmarks/probes/shape_certificates.py` ({time.strftime('%Y-%m-%d %H:%M')}, commit {git_commit()}, "
          f"one thread; {args.pairs} random segments per scene, seed 5)\n")
    print("| scene | certifier | free samples certified % | us per evaluation | check of a free segment (ms) | "
          "Drake configurations per free segment |\n|---|---|---|---|---|---|")
    for name in args.scenes:
        scene = Scene.load(name)
        certifiers = {"spheres": Certifier(scene, shapes=False), "spheres + shapes": Certifier(scene)}
        pairs = make_test_pairs(scene, args.pairs, seed=5)
        segments = [scene.densify(np.stack([a, b]))[0] for a, b in zip(pairs.q_start, pairs.q_goal)]
        coarse = np.concatenate([x[::16] for x in segments])
        free = scene.is_free(coarse, exact=True)
        samples = coarse[free]
        free_segments = [np.stack([a, b]) for a, b, c in zip(pairs.q_start, pairs.q_goal, pairs.challenging) if not c]
        asked = {"n": 0}
        drake = scene._drake_free

        def counted(q, parallel):
            asked["n"] += len(np.atleast_2d(q))
            return drake(q, parallel)

        scene._drake_free = counted
        scene.enable_certificates()
        rows = {k: {"eval": [], "check": [], "drake": []} for k in certifiers}
        share = {k: float(np.mean(c.certified(samples))) for k, c in certifiers.items()}
        for r in range(args.rounds):
            for label in (list(certifiers) if r % 2 else list(certifiers)[::-1]):
                cert = certifiers[label]
                scene._certifier = cert
                t = time.perf_counter()
                cert.certified(samples[::-1].copy())  # reversed: no sample reaches the next
                rows[label]["eval"].append((time.perf_counter() - t) / len(samples) * 1e6)
                asked["n"] = 0
                t = time.perf_counter()
                ok = scene.paths_free(free_segments)
                rows[label]["check"].append((time.perf_counter() - t) / len(free_segments) * 1e3)
                rows[label]["drake"].append(asked["n"] / len(free_segments))
                assert ok.all()
        scene._drake_free = drake
        for label in certifiers:
            x = rows[label]
            print(f"| {name} | {label} | {100 * share[label]:.1f} | {np.median(x['eval']):.1f} | "
                  f"{np.median(x['check']):.2f} | {np.median(x['drake']):.1f} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
