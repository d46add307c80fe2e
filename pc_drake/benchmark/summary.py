"""A benchmark method's figures from its verified records: SR, CSR (all pairs and solvable ones),
path length against the straight line and the best path, planning time, replanning and stages."""

from __future__ import annotations

import numpy as np

__all__ = ["summarize_method"]


def summarize_method(records: list, pairs, best: np.ndarray, solvable: np.ndarray | None = None) -> dict:
    """Per-method figures; ``best`` holds the shortest verified length of each pair over all
    methods (inf where none succeeded). ``solvable``: the pairs that some *other* method solved
    (a method never makes a pair solvable by solving it itself); default: every pair that any
    method solved. ``pairs``: the pair set (``q_start``, ``q_goal``, ``challenging``)."""
    n = len(records)
    ok = np.array([r["success"] for r in records], dtype=bool)
    ch = pairs.challenging[:n]
    solvable = np.isfinite(best[:n]) if solvable is None else np.asarray(solvable[:n], dtype=bool)
    times = np.array([r["time_s"] for r in records])
    lengths = np.array([r["length"] if r["length"] is not None else np.nan for r in records])
    straight = np.linalg.norm(pairs.q_goal[:n] - pairs.q_start[:n], axis=1)
    claimed_bad = int(sum(r["claimed"] and not r["success"] for r in records))
    return {
        "pairs": n, "challenging": int(ch.sum()),
        "sr": float(ok.mean()) if n else None,
        "csr": float(ok[ch].mean()) if ch.any() else None,
        "solvable": int(solvable.sum()),
        "sr_solvable": float(ok[solvable].mean()) if solvable.any() else None,
        "csr_solvable": float(ok[solvable & ch].mean()) if (solvable & ch).any() else None,
        "length_mean": float(np.nanmean(lengths[ok])) if ok.any() else None,
        "length_over_straight": float(np.mean(lengths[ok] / np.maximum(straight[ok], 1e-9))) if ok.any() else None,
        "length_over_best": float(np.mean(lengths[ok] / best[:n][ok])) if ok.any() else None,
        "length_over_best_median": float(np.median(lengths[ok] / best[:n][ok])) if ok.any() else None,
        "time_median_ms": float(np.median(times) * 1e3) if n else None,
        "time_mean_ms": float(times.mean() * 1e3) if n else None,
        "time_p95_ms": float(np.percentile(times, 95) * 1e3) if n else None,
        "claimed_but_rejected": claimed_bad,
        **_replanning(records, ok, times),
        **_stages(records, ok),
    }


def _stages(records: list, ok: np.ndarray) -> dict:
    """Successes by what produced them (neural planners report ``info.stage``: 'descent' is the
    field alone, the rest is what replanning rescued); None for methods without stages."""
    stages = [(r.get("info") or {}).get("stage") for r in records]
    if not any(st is not None for st in stages):
        return {"stages": None}
    counts: dict[str, int] = {}
    for st, good in zip(stages, ok):
        if good and st:
            counts[st] = counts.get(st, 0) + 1
    return {"stages": counts}


def _replanning(records: list, ok: np.ndarray, times: np.ndarray) -> dict:
    """How many queries went to adaptive replanning, how many it rescued and what they cost
    (None for methods that do not report ``info.replanned``: the sampling and grid planners)."""
    flags = [(r.get("info") or {}).get("replanned") for r in records]
    if not any(f is not None for f in flags):
        return dict.fromkeys(("replanned", "replanned_success", "replanned_time_median_ms", "direct_time_median_ms"))
    rep = np.array([bool(f) for f in flags], dtype=bool)
    return {"replanned": int(rep.sum()), "replanned_success": int((rep & ok).sum()),
            "replanned_time_median_ms": float(np.median(times[rep]) * 1e3) if rep.any() else None,
            "direct_time_median_ms": float(np.median(times[~rep]) * 1e3) if (~rep).any() else None}
