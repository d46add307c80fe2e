"""Random streams seeded by the query itself, so that a query's answer never depends on which
queries the planner answered before it (nor on the process, or the cluster worker, it runs in)."""

from __future__ import annotations

import hashlib

import numpy as np

__all__ = ["query_rng"]


def query_rng(seed: int, xs: np.ndarray, xg: np.ndarray, *stream: int) -> np.random.Generator:
    """A generator of ``seed``, the query's start and goal (their bytes) and ``stream``."""
    key = int.from_bytes(hashlib.sha256(np.ascontiguousarray(xs, dtype=float).tobytes()
                                        + np.ascontiguousarray(xg, dtype=float).tobytes()).digest()[:8], "little")
    return np.random.default_rng([int(seed), *stream, key])
