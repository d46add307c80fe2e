"""Probe: two choices in the order of the exact path checks, each against its alternative on the same
paths, side by side.

    python benchmarks/probes/check_order.py [scenes ...] [--pairs 200] [--rounds 3]

Per scene, on the benchmark's held-out pairs (seed 12345):

- ``middle_first``: the straight segment between a pair's ends checked by ``Scene.paths_free`` without
  collision proofs ahead of the walk, with one at its middle first, or at its middle and at the middles of
  ``MIDDLE_PROBES`` equal stretches in one call (what the planner does); the median cost over the colliding
  segments, the free ones and all, the mean, and how many colliding segments those first proofs settle.
- ``ahead``: the certificates' walk (``Certifier.walk``) along the free straight segments and along
  the default planner's descent paths, with each certificate tried ahead of the first sample the last
  one left (``Certifier(ahead=True)``, the default) or at that sample; ms per path.

The two sides take turns path by path, ``--rounds`` times; the verdicts must agree
(``benchmarks/results/check_order.md``).
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("DRAKE_NUM_THREADS", "1")  # before pydrake is imported: one-thread checks

import numpy as np  # noqa: E402

from pc_drake.planning import PlannerConfig, TimeFieldPlanner, make_test_pairs  # noqa: E402
from pc_drake.provenance import git_commit  # noqa: E402
from pc_drake.scene import Scene  # noqa: E402
from pc_drake.scene.certify import Certifier  # noqa: E402
from pc_drake.scene.path_check import MIDDLE_PROBES, probe_indices  # noqa: E402

DEFAULT = ["arm4_crafted", "arm6_crafted", "ur5_dual_cabinet", "panda_cabinet"]


def _us(values) -> str:
    return f"{1e6 * float(np.median(values)):.0f}" if len(values) else "-"


SIDES = {"off": (False, 0), "middle": (True, 0), f"middle + {MIDDLE_PROBES}": (True, MIDDLE_PROBES)}
"""The first proofs compared: label -> (``middle_first``, ``Scene.middle_probes``)."""


def _middle_first(scene, segments, rounds: int) -> tuple[dict, np.ndarray]:
    """Per side of ``SIDES``: the seconds of each segment's check, every round; and the verdicts."""
    times = {side: [] for side in SIDES}
    verdict = {}
    for r in range(rounds):
        for i, seg in enumerate(segments):
            order = list(SIDES)[(i + r) % len(SIDES):] + list(SIDES)[:(i + r) % len(SIDES)]
            for side in order:
                first, probes = SIDES[side]
                scene.middle_probes = probes
                t0 = time.perf_counter()
                v = bool(scene.paths_free([seg], middle_first=first)[0])
                times[side].append(time.perf_counter() - t0)
                if verdict.setdefault((i, side), v) != v:
                    raise AssertionError("a verdict changed between rounds")
    del scene.middle_probes  # the class default again
    if any(verdict[(i, side)] != verdict[(i, "off")] for i in range(len(segments)) for side in SIDES):
        raise AssertionError("middle_first changed a verdict")
    return times, np.array([verdict[(i, "off")] for i in range(len(segments))])


def _settled(scene, segments, free: np.ndarray) -> dict:
    """Per side of ``SIDES``: how many colliding segments the first proofs settle."""
    out = {}
    xs = [scene.densify(seg)[0] for seg, f in zip(segments, free) if not f]
    for side, (first, probes) in SIDES.items():
        out[side] = sum(bool(scene.prover.proves_collision(x[probe_indices(len(x), probes)]).any()) for x in xs) if first else 0
    return out


def _walks(certifiers: dict, paths, rounds: int) -> dict:
    """Per certifier label: the median seconds of one path's walk over the rounds, and the paths it
    proved whole."""
    times = {label: [] for label in certifiers}
    reach = {}
    for r in range(rounds):
        for i, x in enumerate(paths):
            labels = list(certifiers) if (i + r) % 2 else list(certifiers)[::-1]
            for label in labels:
                t0 = time.perf_counter()
                out = int(certifiers[label].walk([x])[0])
                times[label].append(time.perf_counter() - t0)
                reach[(label, i)] = out
    whole = {label: sum(int(reach[(label, i)] == len(x)) for i, x in enumerate(paths)) for label in certifiers}
    return {label: float(np.median(t)) for label, t in times.items()}, whole


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenes", nargs="*", default=DEFAULT)
    parser.add_argument("--pairs", type=int, default=200)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    print(f"`python benchmarks/probes/check_order.py` ({time.strftime('%Y-%m-%d %H:%M')}, commit {git_commit()}, "
          f"one thread; {args.pairs} held-out pairs per scene, seed 12345, {args.rounds} rounds)\n")
    rows_mid, rows_walk = [], []
    for name in args.scenes:
        scene = Scene.load(name)
        scene.enable_certificates(True)
        scene.collision_proofs = True
        pairs = make_test_pairs(scene, args.pairs, seed=12345)
        segments = [np.stack([a, b]) for a, b in zip(pairs.q_start, pairs.q_goal)]
        scene.paths_free(segments[:4])
        scene.paths_free(segments[:4], middle_first=True)  # warm-up: the kernels load
        times, free = _middle_first(scene, segments, args.rounds)
        mask = np.tile(free, args.rounds)
        settled = _settled(scene, segments, free)
        for side in SIDES:
            t = np.array(times[side])
            rows_mid.append(f"| {name} | {side} | {_us(t[~mask])} | {_us(t[mask])} | {_us(t)} | "
                            f"{1e6 * t.mean():.0f} | {int((~free).sum())} / {len(free)} | {settled[side]} |")
        planner = TimeFieldPlanner.load(scene, config=PlannerConfig())
        descents = []
        for a, b in zip(pairs.q_start, pairs.q_goal):
            r = planner.plan(a, b)
            if r.success and r.stage == "descent":
                descents.append(scene.densify(r.path)[0])
        straight = [scene.densify(s)[0] for s, f in zip(segments, free) if f]
        certifiers = {"ahead": Certifier(scene), "at the sample": Certifier(scene, ahead=False)}
        for label, paths in (("free straight segments", straight), ("descent paths", descents)):
            if not paths:
                continue
            med, whole = _walks(certifiers, paths, args.rounds)
            samples = float(np.median([len(x) for x in paths]))
            rows_walk.append(f"| {name} | {label} ({len(paths)}, median {samples:.0f} samples) | "
                             f"{1e3 * med['at the sample']:.3f} | {1e3 * med['ahead']:.3f} | "
                             f"x{med['at the sample'] / med['ahead']:.2f} | {whole['at the sample']} / {whole['ahead']} |")
        print(f"{name} done", flush=True)
    print("\nCollision proofs at the straight segment's middle, and at the middles of equal stretches, first "
          "(`Scene.paths_free(middle_first=...)`, `Scene.middle_probes`), us per segment:\n")
    print("| scene | first proofs | colliding (median) | free (median) | all (median) | all (mean) | colliding | "
          "settled by them |\n|---|---|---|---|---|---|---|---|")
    print("\n".join(rows_mid))
    print("\nThe certificates' walk, each certificate at the first sample the last one left or tried ahead of it "
          "(`Certifier(ahead=...)`), ms per path (median):\n")
    print("| scene | paths | at the sample | ahead | speed-up | proved whole (at / ahead) |\n|---|---|---|---|---|---|")
    print("\n".join(rows_walk))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
