"""The planner's descent with certified straight joins as one compiled loop (``TimeFieldPlanner``'s
``_descend_joining`` for the compiled backend).

The descent runs in stretches of ``join_every`` steps; after each, the branch tips whose straight join
the certificates prove free stop there. In Python each stretch costs a dozen small NumPy calls, a
descent call and two certificate calls (their arguments typed again each time); for one query that
is a third of its time. Here the stretches, the patience rule, the join's probe points, its samples
(``path_check._densify``) and its walk (``certify._certify``) are one numba function that calls the
same kernels in the same order on the same arrays, so its result is the Python loop's bit for bit
(``tests/test_compiled_joins.py``). It returns to Python once, where the planner's early verdict
(``PlannerConfig.verdict_after``) asks which rows to stop, and goes on from there.

numba compiles the kernels it calls into this one, and its cache notices a change of this file only:
``SOURCES`` names the files whose text the compiled code depends on, and a change of any of them
compiles it again (``_fresh_cache``).
"""

from __future__ import annotations

import hashlib
import sys
import threading
from pathlib import Path

import numpy as np

import pc_drake.planning.compiled_field as compiled_field
from pc_drake.planning.descent import DescentResult, track_best_gap
from pc_drake.scene import certify, path_check
from pc_drake.scene.jit import njit

__all__ = ["SOURCES", "available", "descend_joining"]

_PACKAGE = Path(__file__).resolve().parents[1]
SOURCES = ("planning/compiled_joins.py", "planning/compiled_field.py", "planning/descent.py", "scene/certify.py",
           "scene/hull_distance.py", "scene/spheres.py", "scene/path_check.py", "scene/jit.py")
"""The files (under the package) whose kernels or constants are compiled into this one."""


def available() -> bool:
    """Whether the loop runs compiled (numba is installed)."""
    return compiled_field.available()


@njit
def _try_joins(s, g, converged, active, joined, q_center, q_span, probes, resolution, max_samples, ahead, cargs):
    """``TimeFieldPlanner._try_joins``: stop, in place, each active row whose branch tips (normalized)
    the certificates join by a straight segment proved free; its probe points first, in one call."""
    rows = np.nonzero(active)[0]
    n, dof = rows.shape[0], s.shape[1]
    if n == 0:
        return
    qa = np.empty((n, dof))
    qb = np.empty((n, dof))
    for m in range(n):
        for d in range(dof):
            qa[m, d] = q_center[d] + s[rows[m], d] * q_span[d]
            qb[m, d] = q_center[d] + g[rows[m], d] * q_span[d]
    p = probes.shape[0]
    keep = np.ones(n, dtype=np.bool_)
    if p:
        pts = np.empty((p * n, dof))
        for j in range(p):
            for m in range(n):
                for d in range(dof):
                    pts[j * n + m, d] = qa[m, d] + probes[j] * (qb[m, d] - qa[m, d])
        bounds = np.array([0, p * n], dtype=np.int64)
        ok = certify._certify(pts, bounds, np.arange(p * n), False, ahead, *cargs)
        for j in range(p):
            for m in range(n):
                keep[m] = keep[m] and ok[j * n + m]
    seg = np.empty((2, dof))
    for m in range(n):
        if not keep[m]:
            continue
        seg[0] = qa[m]
        seg[1] = qb[m]
        samples, segs = path_check._densify(seg, resolution, max_samples)
        if len(segs) and segs[0] < 0:
            continue  # (more samples than any path may have: not for a segment inside the box)
        k = samples.shape[0]
        walked = certify._certify(samples, np.array([0, k], dtype=np.int64), np.zeros(k, dtype=np.int64), True,
                                  ahead, *cargs)
        if walked.all():
            i = rows[m]
            converged[i], active[i], joined[i] = True, False, True


@njit
def _stretches(s, g, starts, goals, it, pause_at, converged, active, iterations, best_gap, best_it, joined,
               params, kind, smooth, v_max, alpha, tol, max_iters, patience, join_every,
               q_center, q_span, probes, resolution, max_samples, ahead, cargs):
    """``_descend_joining``'s loop from iteration ``it`` until no row is active, ``max_iters``, or the
    first stretch that ends at or after ``pause_at``; the state arrays in place, ``starts``/``goals``
    ``(max_iters + 1, n, dof)`` filled up to the iteration returned."""
    delta = 0.25 * alpha
    while active.any() and it < max_iters:
        idx = np.nonzero(active)[0]
        k = min(join_every, max_iters - it)
        sub_s = np.ascontiguousarray(s[idx])
        sub_g = np.ascontiguousarray(g[idx])
        rs, rg, r_it, r_conv = compiled_field._descend(sub_s, sub_g, params, kind, smooth, v_max, alpha, tol, k,
                                                       max_iters)
        steps = rs.shape[0] - 1
        for t in range(k):
            starts[it + 1 + t] = s
            goals[it + 1 + t] = g
        if steps:
            for m in range(idx.shape[0]):
                i = idx[m]
                for t in range(k):
                    src = min(t + 1, steps)
                    starts[it + 1 + t, i] = rs[src, m]
                    goals[it + 1 + t, i] = rg[src, m]
                s[i] = rs[steps, m]
                g[i] = rg[steps, m]
        track_best_gap(rs, rg, r_it, idx, it, delta, best_gap, best_it)
        for m in range(idx.shape[0]):
            iterations[idx[m]] = it + r_it[m]
        it += k
        for m in range(idx.shape[0]):
            i = idx[m]
            if r_conv[m]:
                converged[i] = True
            if r_conv[m] or (it - best_it[i]) > patience or r_it[m] < k:
                active[i] = False
        _try_joins(s, g, converged, active, joined, q_center, q_span, probes, resolution, max_samples, ahead, cargs)
        if it >= pause_at:
            break
    return it


_SETTLED: set = set()
"""The network precisions whose loop this process has checked against the cache (once each)."""
_DIGEST: list = []
"""The sources' digest, once the cache was checked against it."""
_LOCK = threading.Lock()


def _sources_digest() -> str:
    h = hashlib.sha256()
    for rel in SOURCES:
        h.update((_PACKAGE / rel).read_bytes())
    return h.hexdigest()[:16]


def _index() -> Path | None:
    try:
        return Path(_stretches._cache._cache_file._index_path)
    except AttributeError:  # no numba (the loop runs as Python) or another numba's internals
        return None


def _fresh_cache(precision: str) -> Path | None:
    """Compile again where a file in ``SOURCES`` changed since the cached machine code was made (numba's
    cache itself looks at this file's time stamp only), and say so where the loop for ``precision`` (the
    network's) is not in the cache yet; once per precision and process (nothing on later calls). Returns
    the marker to touch once it is compiled, or None."""
    if precision in _SETTLED:
        return None
    with _LOCK:
        if precision in _SETTLED:
            return None
        _SETTLED.add(precision)
        index = _index()
        if index is None:
            return None
        if not _DIGEST:
            digest = _sources_digest()
            marker = index.with_name(index.name + f".pc_drake-{digest}")
            if not marker.exists():
                for stale in index.parent.glob(index.name + ".pc_drake-*"):
                    stale.unlink(missing_ok=True)
                for kernel in (_stretches, _try_joins):
                    try:
                        kernel._cache.flush()
                    except OSError:  # a cache it may not write: numba compiles in memory anyway
                        pass
                _touch(marker)
            _DIGEST.append(digest)
        compiled = index.with_name(index.name + f".pc_drake-{_DIGEST[0]}-{precision}")
        if compiled.exists():
            return None
    print(f"pc_drake: compiling the planner's descent with joins ({precision}) with numba (once on this machine, "
          "about a minute; cached for later runs)", file=sys.stderr, flush=True)
    return compiled


def _touch(path: Path) -> None:
    try:
        path.touch()
    except OSError:  # a read-only install: numba has no cache there either
        pass


def descend_joining(compiled, certifier, scene, xs, xg, *, alpha: float, tol: float, max_iters: int, patience: int,
                    join_every: int, probes, join_at_start: bool = False, stop=None, verdict_after: int = 0):
    """``TimeFieldPlanner._descend_joining`` on ``compiled`` (a ``compiled_field.CompiledTimeField``) with
    ``certifier``'s certificates (``certify.Certifier``) for ``scene``'s joins; the same returns: the
    descent, which rows stopped at a proved join and which ``stop`` stopped."""
    announced = _fresh_cache(compiled.dtype.name)
    n = len(xs)
    s, g = np.array(xs, dtype=float), np.array(xg, dtype=float)
    dof = s.shape[1]
    gap = np.linalg.norm(g - s, axis=1)
    converged = gap < tol
    active = ~converged
    iterations = np.zeros(n, dtype=np.int64)
    best_gap, best_it = gap.copy(), np.zeros(n, dtype=np.int64)
    joined = np.zeros(n, dtype=bool)
    stopped = np.zeros(n, dtype=bool)
    starts, goals = np.empty((max_iters + 1, n, dof)), np.empty((max_iters + 1, n, dof))
    starts[0], goals[0] = s, g
    ahead, cargs = certifier.kernel_inputs()
    q_center = np.ascontiguousarray(scene.q_center, dtype=float)
    q_span = np.ascontiguousarray(scene.q_span, dtype=float)
    probe_arr = np.asarray(probes, dtype=float)
    resolution, max_samples = float(scene.path_resolution), float(path_check.MAX_SAMPLES)
    if join_at_start:
        _try_joins(s, g, converged, active, joined, q_center, q_span, probe_arr, resolution, max_samples, ahead,
                   cargs)
    never = max_iters + 1
    pause_at = never if stop is None else int(verdict_after)
    args = (compiled.params, compiled.kind, compiled.smooth, compiled.v_max, float(alpha), float(tol), int(max_iters),
            int(patience), int(join_every), q_center, q_span, probe_arr, resolution, max_samples, ahead, cargs)
    it = _stretches(s, g, starts, goals, 0, pause_at, converged, active, iterations, best_gap, best_it, joined, *args)
    if stop is not None and it >= pause_at and active.any():
        rows = np.nonzero(active)[0]
        halt = rows[np.asarray(stop(rows), dtype=bool)]
        stopped[halt], active[halt] = True, False
        it = _stretches(s, g, starts, goals, it, never, converged, active, iterations, best_gap, best_it, joined,
                        *args)
    if announced is not None:
        _touch(announced)
    result = DescentResult(start_branch=starts[:it + 1], goal_branch=goals[:it + 1], iterations=iterations,
                           converged=converged)
    return result, joined, stopped
