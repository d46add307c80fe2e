"""Probe (rejected idea): a path check that certifies whole stretches with one distance query
(conservative advancement), measured against the dense check it would replace.

    python benchmarks/probes/certified_check.py

It prints (1) a configuration of se2_line_cluttered where Drake's signed distance between the
robot's box and an obstacle box (FCL's GJK) is 0.078 m while the true 2D distance is 0.035 m, so
that a certificate built on it skips a colliding sample (the verdict differs from the dense
check's), and (2) the cost per free straight path on three manipulators, dense against certified:
a distance query costs 5-7 boolean checks, and the certificate needs more of them than it saves.
Neither soundness nor speed holds, so the planner keeps the dense check.

The dense check (``Scene.check_path``) tests every sample of the path densified at
``path_resolution``. A robot point moves at most ``P`` metres between two samples, where ``P`` is the
path's *point motion*: the sum over its steps of ``sum_j R_j |dq_j|`` (``R_j`` the joint's lever arm,
``pc_drake.scene.margin``; the prismatic joints at the chain's base count as one, by the largest
singular value of their world axes). So where the exact clearance at a sample is ``c_env`` to the
environment (beyond the ``d_min`` padding) and ``c_self`` between robot bodies, every sample whose
point motion from it is below ``min(c_env, c_self / 2)`` is free, and the dense check would pass
it: it needs no test. Where the clearance is too small to skip several samples, the samples are
tested one by one, exactly as the dense check tests them. The verdict is therefore the dense check's
(the same first colliding sample), never more permissive, and a free path with room to spare costs
a handful of distance queries instead of hundreds of checks.
"""

from __future__ import annotations

import numpy as np

import time
import re
from pathlib import Path

from pc_drake.scene.margin import margin_guarantee

__all__ = ["CertifiedPathCheck"]


class CertifiedPathCheck:
    """``check(path) -> PathCheck`` with ``Scene.check_path``'s verdict, by conservative advancement.

    Args:
        scene: the ``Scene``.
        min_skip: a distance query that certifies fewer samples than this is followed by
            ``batch`` one-by-one sample checks before the next query (where the robot is close to
            something, boolean checks are cheaper than distance queries).
        batch: samples checked per such run.
        max_influence: the largest distance (m) a query asks about.
    """

    def __init__(self, scene, *, min_skip: int = 6, batch: int = 12, max_influence: float = 0.5):
        self.scene = scene
        guarantee = margin_guarantee(scene)
        self.lever_arms = np.asarray(guarantee.lever_arms, dtype=float).copy()
        self.base_axes = list(guarantee.base_axes)
        self.base_gain = float(guarantee.base_axes_gain)
        self.lever_arms[self.base_axes] = 0.0
        self.pad = float(scene.d_min)
        self.min_skip, self.batch, self.max_influence = int(min_skip), int(batch), float(max_influence)
        self.stats = {"paths": 0, "distance_queries": 0, "sample_checks": 0, "samples": 0}
        """Running totals: paths checked, distance queries, samples tested one by one, samples in all."""

    def point_motion(self, samples: np.ndarray) -> np.ndarray:
        """``(M,)``: the most any robot point moves from the first sample to each sample."""
        steps = np.diff(samples, axis=0)
        motion = np.abs(steps) @ self.lever_arms
        if self.base_axes:
            motion = motion + self.base_gain * np.linalg.norm(steps[:, self.base_axes], axis=1)
        return np.concatenate([[0.0], np.cumsum(motion)])

    def margin(self, q: np.ndarray, influence: float) -> float:
        """Point motion (m) that keeps every sample within it free: ``min(c_env, c_self / 2)``, or 0
        where the robot is at or inside the padding, or Drake's narrow phase fails."""
        try:
            result = self.scene.checker.CalcRobotClearance(q, influence)
        except RuntimeError:
            return 0.0
        # pairs beyond the influence distance were not reported: they are at least this far
        margin = 0.5 * (influence - 2.0 * self.pad)
        if result.size():
            from pydrake.planning import RobotCollisionType

            dist = np.asarray(result.distances())  # environment: minus the padding
            env = np.asarray([t == RobotCollisionType.kEnvironmentCollision for t in result.collision_types()])
            if env.any():
                margin = min(margin, float(dist[env].min()))
            if (~env).any():
                margin = min(margin, 0.5 * float(dist[~env].min()))
        return max(0.0, margin)

    def check(self, path, resolution: float | None = None):
        """The dense check's ``PathCheck`` (``num_checked``: distance queries + samples tested)."""
        from pc_drake.scene.path_check import PathCheck

        scene = self.scene
        path = scene.validate_q(np.atleast_2d(path), name="path", check_limits=False)
        samples, segs = scene.densify(path, resolution)
        motion = self.point_motion(samples)
        n, i, tested = len(samples), 0, 0
        self.stats["paths"] += 1
        self.stats["samples"] += n
        while i < n:
            influence = min(self.max_influence, 2.0 * (motion[-1] - motion[i]) + 2.0 * self.pad + 1e-6)
            margin = self.margin(samples[i], influence)
            self.stats["distance_queries"] += 1
            tested += 1
            if margin > 0.0:
                # strictly inside the margin: free (the sample itself has positive clearance)
                end = int(np.searchsorted(motion, motion[i] + margin, side="left"))
                skipped, i = end - i, max(end, i + 1)
                if skipped >= self.min_skip or i >= n:
                    continue
            stop = min(n, i + self.batch)
            if stop <= i:
                break
            free = np.asarray(scene.is_free(samples[i:stop]), dtype=bool).reshape(-1)
            self.stats["sample_checks"] += stop - i
            tested += stop - i
            if not free.all():
                first = i + int(np.argmin(free))
                return PathCheck(free=False, first_collision=first, segment=int(segs[first]), num_checked=tested)
            i = stop
        return PathCheck(free=True, first_collision=None, segment=None, num_checked=tested)


def _rect(cx, cy, yaw, w, h):
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[w / 2, h / 2], [-w / 2, h / 2], [-w / 2, -h / 2], [w / 2, -h / 2]]) @ np.array([[c, s], [-s, c]]) + [cx, cy]


def _polygon_distance(a, b) -> float:
    """Distance between two disjoint convex polygons: the least point-to-edge distance."""
    def point_edge(p, r, s):
        d = s - r
        return np.linalg.norm(p - (r + np.clip(np.dot(p - r, d) / np.dot(d, d), 0, 1) * d))
    return min(
        min(point_edge(p, b[i], b[(i + 1) % 4]) for p in a for i in range(4)),
        min(point_edge(p, a[i], a[(i + 1) % 4]) for p in b for i in range(4)))


def main() -> None:
    from pc_drake.scene import Scene

    scene = Scene.load("se2_line_cluttered")
    q = np.array([0.27269629, -0.33439421, -1.11935251])
    result = scene.checker.CalcRobotClearance(q, 0.5)
    drake_min = float(np.min(result.distances())) + scene.d_min
    sdf = (Path(__file__).resolve().parents[2] / "models" / "environments" / "map_cluttered.sdf").read_text()
    m = re.search(r'<collision name="obstacle0"><pose>([^<]*)</pose><geometry><box><size>([^<]*)</size>', sdf)
    pose, size = [float(v) for v in m.group(1).split()], [float(v) for v in m.group(2).split()]
    true = _polygon_distance(_rect(q[0], q[1], q[2], 0.12, 0.01), _rect(pose[0], pose[1], pose[5], size[0], size[1]))
    print(f"se2_line_cluttered at {q.tolist()}: Drake's least robot-obstacle distance {drake_min:.4f} m, "
          f"true distance to obstacle0 {true:.4f} m")
    path = np.array([[0.3174226768482137, -0.3968004517931536, -1.7291867401657726],
                     [0.10724504387673583, -0.10354187254490277, 1.1365383414343366]])
    dense, fast = scene.check_path(path), CertifiedPathCheck(scene).check(path)
    print(f"  a path through it: dense check first collision at sample {dense.first_collision}, "
          f"certified check at {fast.first_collision} (it skipped the first)")
    for name in ("arm4_crafted", "ur5_single_cabinet", "ur5_dual_cabinet"):
        scene = Scene.load(name)
        rng = np.random.default_rng(0)
        qs, qg = scene.sample_pairs(200, rng)
        free = [np.stack([a, b]) for a, b in zip(qs, qg) if scene.check_path(np.stack([a, b])).free][:30]
        check = CertifiedPathCheck(scene)
        t0 = time.perf_counter()
        for p in free:
            scene.check_path(p)
        t_dense = (time.perf_counter() - t0) / len(free)
        t0 = time.perf_counter()
        for p in free:
            check.check(p)
        t_cert = (time.perf_counter() - t0) / len(free)
        print(f"{name}: free straight paths, dense {1e3 * t_dense:.2f} ms, certified {1e3 * t_cert:.2f} ms "
              f"({check.stats['distance_queries'] / len(free):.0f} distance queries and "
              f"{check.stats['sample_checks'] / len(free):.0f} sample checks of "
              f"{check.stats['samples'] / len(free):.0f} samples)")


if __name__ == "__main__":
    main()
