"""Would a tighter sphere cover make ur5_dual's exact checks cheaper?

On ur5_dual_cabinet the default planner's exact checks take about half of a query
(`benchmarks/results/latency.md`): samples that no certificate proves free go to Drake, whose check
is slowest in that scene. A mesh link's spheres come from slabs across its hull
(``spheres.convex_slab_spheres``: at most ``max_slabs`` slabs, each about ``slab_ratio`` times the
hull's width thick); thinner slabs give spheres that hug the hull more closely. This probe plans the
benchmark's first N held-out pairs (seed 12345) with the default planner, densifies every straight
segment and every path it returned, and, for three covers, counts the Drake-free samples that the
certificates prove free and times the certificates' walk along each path.

Measured (ur5_dual_cabinet, 100 pairs, 150 paths, 88,759 samples, 81.9 % free; times with another
job on the second core): 31 / 58 / 114 spheres certify 91.1 / 92.9 / 93.8 % of the free samples
(6,431 / 5,170 / 4,481 left to Drake) while the walk costs 1.38 / 1.85 / 2.76 ms a path. Decided: the
cover stays (12 slabs, ratio 0.5). The samples it leaves lie within the checker's padding of the
cabinets' boxes by the spheres' measure; a closer cover proves few more of them free and costs more
per sample than it saves.

    python benchmarks/probes/sphere_cover.py ur5_dual_cabinet 100
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("DRAKE_NUM_THREADS", "1")

import numpy as np  # noqa: E402

import pc_drake.scene.spheres as spheres  # noqa: E402
from pc_drake.planning import PlannerConfig, TimeFieldPlanner, make_test_pairs  # noqa: E402
from pc_drake.scene import Scene  # noqa: E402
from pc_drake.scene.certify import Certifier  # noqa: E402

COVERS = ((12, 0.5), (24, 0.25), (48, 0.125))
"""(max_slabs, slab_ratio): the default first."""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scene")
    parser.add_argument("pairs", type=int, nargs="?", default=100)
    args = parser.parse_args()
    scene = Scene.load(args.scene)
    pairs = make_test_pairs(scene, args.pairs, seed=12345)
    planner = TimeFieldPlanner.load(scene, config=PlannerConfig())
    paths = []
    for a, b in zip(pairs.q_start, pairs.q_goal):
        result = planner.plan(a, b)
        paths.append(np.stack([a, b]))
        if result.success and result.stage != "straight":
            paths.append(result.path)
    samples = [scene.densify(p)[0] for p in paths]
    free = scene.is_free(np.concatenate(samples), exact=True)
    print(f"{args.scene}: {len(paths)} paths, {len(free):,} samples, {free.mean():.1%} free")
    default = spheres.convex_slab_spheres
    try:
        for max_slabs, ratio in COVERS:
            spheres.convex_slab_spheres = (lambda v, t, m=max_slabs, r=ratio:
                                           default(v, t, max_slabs=m, slab_ratio=r))
            certifier = Certifier(scene)
            t0 = time.perf_counter()
            proved = np.concatenate([certifier.certified(x) for x in samples])
            walk_ms = 1e3 * (time.perf_counter() - t0) / len(samples)
            assert not (proved & ~free).any(), "a certificate proved a colliding sample free"
            print(f"max_slabs {max_slabs}, slab_ratio {ratio}: {certifier.num_spheres} spheres, "
                  f"{proved[free].mean():.1%} of the free samples certified ({int((free & ~proved).sum()):,} "
                  f"left to Drake), walk {walk_ms:.2f} ms a path")
    finally:
        spheres.convex_slab_spheres = default


if __name__ == "__main__":
    main()
