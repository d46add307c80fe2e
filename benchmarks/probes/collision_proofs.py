"""Collision proofs against Drake, per scene: how many colliding configurations they prove, what a
proof costs, what Drake's check costs, and that no proof contradicts Drake.

Configurations: 20 evenly spaced along the straight segment of each of the first N held-out pairs
of seed 3 (free, colliding and grazing ones alike). ``proofs`` is ``CollisionProver`` with its
robot-robot part, ``environment`` without it; times are per configuration in one call (the proofs)
or one ``CheckConfigsCollisionFree`` call per 16 configurations (Drake, one thread).

    python benchmarks/probes/collision_proofs.py arm4_crafted ur5_dual_cabinet se2_house_piano --pairs 150
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("DRAKE_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from pc_drake.planning import make_test_pairs  # noqa: E402
from pc_drake.scene import Scene  # noqa: E402
from pc_drake.scene.certify import Certifier  # noqa: E402
from pc_drake.scene.collision_proof import CollisionProver  # noqa: E402


def _timed(fn, q) -> tuple[np.ndarray, float]:
    fn(q[:2])  # compiled / warm
    t = time.perf_counter()
    out = fn(q)
    return np.asarray(out, dtype=bool), (time.perf_counter() - t) / len(q)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="+")
    parser.add_argument("--pairs", type=int, default=150)
    args = parser.parse_args()
    for name in args.scenes:
        scene = Scene.load(name)
        cert = Certifier.for_scene(scene)
        prover = CollisionProver(scene, cert)
        pairs = make_test_pairs(scene, args.pairs, seed=3)
        q = np.concatenate([np.linspace(a, b, 20) for a, b in zip(pairs.q_start, pairs.q_goal)])
        t = time.perf_counter()
        drake = np.concatenate([scene.checker.CheckConfigsCollisionFree(list(q[i:i + 16]), parallelize=False)
                                for i in range(0, len(q), 16)]).astype(bool)
        drake_s = (time.perf_counter() - t) / len(q)
        both, both_s = _timed(prover.proves_collision, q)
        pairs_kept = prover._pairs
        prover._pairs = tuple(x[:0] for x in pairs_kept)
        env, env_s = _timed(prover.proves_collision, q)
        prover._pairs = pairs_kept
        certified = cert.certified(q)
        left = ~certified
        print(f"{name}: {len(q)} configurations, {100 * (~drake).mean():.0f} % colliding, {left.sum()} left by the "
              f"certificates ({(left & ~drake).sum()} of them colliding); proved colliding: {100 * both[~drake].mean():.1f} % "
              f"(environment alone {100 * env[~drake].mean():.1f} %); proofs contradicting Drake: {int((both & drake).sum())}; "
              f"us per configuration: proofs {1e6 * both_s:.1f} (environment {1e6 * env_s:.1f}), Drake {1e6 * drake_s:.1f}",
              flush=True)
        assert not (both & drake).any()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
