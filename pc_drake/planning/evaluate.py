"""Success rate (SR), challenging success rate (CSR), lengths and times over test pairs."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from pc_drake.scene.scene import Scene

__all__ = ["TestPairs", "make_test_pairs", "evaluate_planner", "summarize"]


@dataclass(kw_only=True)
class TestPairs:
    """Random free (start, goal) pairs in radians, and which are challenging."""

    q_start: np.ndarray
    q_goal: np.ndarray
    challenging: np.ndarray
    """Whether the straight segment collides (exact check at the scene's resolution)."""


def make_test_pairs(scene: Scene, n: int, seed: int = 12345) -> TestPairs:
    """``n`` random collision-free pairs with a fixed seed (distinct from training seeds)."""
    rng = np.random.default_rng(seed)
    qs, qg = scene.sample_pairs(n, rng)
    return TestPairs(q_start=qs, q_goal=qg, challenging=scene.segment_collides(qs, qg))


def summarize(results, challenging: np.ndarray) -> dict:
    """SR, CSR, path-length and time statistics of a list of ``PlanResult``."""
    success = np.array([r.success for r in results], dtype=bool)
    times = np.array([r.time_s for r in results])
    lengths = np.array([r.length for r in results])
    lengths_n = np.array([r.length_normalized for r in results])
    replanned = np.array([getattr(r, "replanned", False) for r in results], dtype=bool)
    out = {
        "pairs": len(results),
        "challenging": int(challenging.sum()),
        "sr": float(success.mean()) if len(success) else 0.0,
        "csr": float(success[challenging].mean()) if challenging.any() else float("nan"),
        "length_mean": float(lengths[success].mean()) if success.any() else float("nan"),
        "length_normalized_mean": float(lengths_n[success].mean()) if success.any() else float("nan"),
        "time_median_ms": float(np.median(times) * 1e3) if len(times) else float("nan"),
        "time_mean_ms": float(times.mean() * 1e3) if len(times) else float("nan"),
        "time_p95_ms": float(np.percentile(times, 95) * 1e3) if len(times) else float("nan"),
        "replanned": int(replanned.sum()),
        "replanned_success": int((replanned & success).sum()),
    }
    return out


def evaluate_planner(planner, pairs: TestPairs, *, batch: int | None = None) -> tuple[dict, list]:
    """Plan every pair (in batches of ``batch``, default all at once) and summarize. A batch of one
    query is planned as ``plan`` plans it, with the pocket escape (``PlannerConfig.pocket_escape_s``)."""
    results = []
    n = len(pairs.q_start)
    step = batch or n
    t0 = time.perf_counter()
    for i in range(0, n, step):
        results.extend(planner.plan_many(pairs.q_start[i:i + step], pairs.q_goal[i:i + step]))
    summary = summarize(results, pairs.challenging)
    summary["wall_s"] = time.perf_counter() - t0
    return summary, results
