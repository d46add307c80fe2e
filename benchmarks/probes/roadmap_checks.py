"""Probe: what a roadmap's edge checks cost, Drake on every sample against the fast exact check.

    python benchmarks/probes/roadmap_checks.py [scenes ...] [--nodes 300] [--rounds 2]

Per scene: ``--nodes`` free configurations (seed 7) and their candidate edges (each node's 12 nearest
in the normalized box, as ``build_roadmap`` tries them), checked at ``path_resolution`` two ways:

- ``dense``: ``Scene.segment_collides`` without certificates, Drake on every sample (how roadmaps
  were checked before);
- ``fast``: ``build_roadmap``'s check now, ``Scene.paths_free`` inside ``Scene.fast_checks`` (the
  certificates' walk, collision proofs, then Drake on what they leave; a colliding edge stops at its
  first collision).

The two take turns in chunks of 100 edges, ``--rounds`` times, on one thread; the verdicts must be
the same (``benchmarks/results/roadmap_checks.md``).
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("DRAKE_NUM_THREADS", "1")  # before pydrake is imported: one-thread checks

import numpy as np  # noqa: E402

from pc_drake.data.roadmap import _edge_candidates, _segments_collide  # noqa: E402
from pc_drake.provenance import git_commit  # noqa: E402
from pc_drake.scene import Scene  # noqa: E402

DEFAULT_SCENES = ["arm4_crafted", "arm6_crafted", "ur5_single_cabinet", "ur5_dual_cabinet", "panda_cabinet",
                  "se2_house_piano", "se3_apartment_bird"]
CHUNK = 100


def probe(scene: Scene, nodes: int, rounds: int) -> dict:
    q = scene.sample_free(nodes, np.random.default_rng(7))
    edges = _edge_candidates(scene.to_normalized(q), 12)
    scene.enable_certificates(False)
    _segments_collide(scene, q, edges[:4], False, "")  # warm-up: the kernels load
    dense_s = fast_s = 0.0
    for _ in range(rounds):
        dense, fast = [], []
        for a in range(0, len(edges), CHUNK):
            part = edges[a:a + CHUNK]
            t0 = time.perf_counter()
            dense.append(scene.segment_collides(q[part[:, 0]], q[part[:, 1]]))
            t1 = time.perf_counter()
            fast.append(_segments_collide(scene, q, part, False, "")[0])
            fast_s += time.perf_counter() - t1
            dense_s += t1 - t0
        dense, fast = np.concatenate(dense), np.concatenate(fast)
        if not np.array_equal(dense, fast):
            raise SystemExit(f"{scene.name}: the fast check disagrees on {int((dense != fast).sum())} edges")
    n = rounds * len(edges)
    return {"scene": scene.name, "dof": scene.dof, "edges": len(edges), "collide_share": float(dense.mean()),
            "dense_ms": 1e3 * dense_s / n, "fast_ms": 1e3 * fast_s / n}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="*", default=DEFAULT_SCENES)
    parser.add_argument("--nodes", type=int, default=300)
    parser.add_argument("--rounds", type=int, default=2)
    args = parser.parse_args()
    print(f"`python benchmarks/probes/roadmap_checks.py --nodes {args.nodes} --rounds {args.rounds}` "
          f"({time.strftime('%Y-%m-%d %H:%M')}, commit {git_commit()}, one thread)\n")
    print("| scene | dof | edges | colliding % | Drake on every sample (ms / edge) | fast exact check (ms / edge) | x |")
    print("|---|---|---|---|---|---|---|")
    for name in args.scenes:
        r = probe(Scene.load(name), args.nodes, args.rounds)
        print(f"| {r['scene']} | {r['dof']} | {r['edges']:,} | {100 * r['collide_share']:.1f} | {r['dense_ms']:.3f} | "
              f"{r['fast_ms']:.3f} | {r['dense_ms'] / r['fast_ms']:.1f} |", flush=True)
    print("\nThe same verdict on every edge (checked each round). A roadmap's build also computes the speed "
          "model at its nodes and edge midpoints, which this probe does not time.")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
