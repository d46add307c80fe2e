"""Path checks against the scene's exact Drake checker: a path densified at ``path_resolution``
passes when every sample is free (``PathChecks``, a part of ``Scene``), and the coarse-to-fine
order that finds a collision early with the same verdict.

Its numba kernels release the GIL (``pc_drake.scene.jit``: the planner's workers run them side by side).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from pc_drake.errors import ConfigurationError
from pc_drake.scene.jit import njit

__all__ = ["MIDDLE_PROBES", "PathCheck", "PathChecks", "coarse_to_fine_free", "drake_early_stop_free", "probe_indices"]

MIDDLE_PROBES = 4
"""``PathChecks.middle_probes``'s default. A colliding straight segment's middle sample collides about half
the time: on 200 held-out segments per scene the middle's proof settles 44 / 50 / 81 / 67 of the
102 / 110 / 132 / 107 colliding ones (arm4 / arm6 / ur5_dual / panda), with the middles of four equal
stretches besides 90 / 97 / 119 / 101, and the mean check costs 14-21 % less; a free segment's 19-80 us
more (``benchmarks/probes/check_order.py``, ``benchmarks/results/check_order.md``)."""


@dataclass(kw_only=True)
class PathCheck:
    """Result of an exact path check."""

    free: bool
    first_collision: int | None
    """Index of the first densified sample in collision (None if free)."""
    segment: int | None
    """Index ``i`` of the path segment ``path[i] -> path[i+1]`` that holds it."""
    num_checked: int


class PathChecks:
    """``Scene``'s path methods (they use its ``is_free``, ``validate_q``, ``path_resolution`` and
    normalization)."""

    middle_probes: int = MIDDLE_PROBES
    """Samples besides the middle that ``paths_free(middle_first=True)`` tries a collision proof at
    (``MIDDLE_PROBES``; 0: the middle alone)."""

    def densify(self, path, resolution: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Linearly densify waypoints so consecutive samples are at most ``resolution`` apart (L2, rad).

        Returns:
            (samples ``(M, dof)``, segment index of each sample ``(M,)``).
        """
        path = np.ascontiguousarray(np.atleast_2d(np.asarray(path, dtype=float)))
        res = self.path_resolution if resolution is None else float(resolution)
        if res <= 0:
            raise ConfigurationError("path resolution must be positive")
        if not np.isfinite(path).all():
            raise ConfigurationError("path contains NaN or infinity")
        samples, segs = _densify(path, res, MAX_SAMPLES)
        if len(segs) and segs[0] < 0:
            raise ConfigurationError(f"path needs more than {MAX_SAMPLES:.0e} samples at resolution {res:g}")
        return samples, segs

    def check_path(self, path, resolution: float | None = None, *, exact: bool = False) -> PathCheck:
        """Exact check of a path densified at ``resolution`` (default: the scene's ``path_resolution``);
        ``exact``: every sample to Drake even where certificates are enabled (``Scene.is_free``).

        Every sample must be free (no self-contact, ``d_min`` from the environment); between samples
        the clearance is at least ``pc_drake.scene.margin.margin_guarantee(scene).clearance``.
        """
        path = self.validate_q(np.atleast_2d(path), name="path", check_limits=False)
        samples, segs = self.densify(path, resolution)
        free = self.is_free(samples, exact=exact)
        if np.all(free):
            return PathCheck(free=True, first_collision=None, segment=None, num_checked=len(samples))
        first = int(np.argmin(free))
        return PathCheck(free=False, first_collision=first, segment=int(segs[first]), num_checked=len(samples))

    def paths_free(self, paths, resolution: float | None = None, *, first_stride: int = 16,
                   proven_segments: list[int] | None = None, middle_first: bool = False) -> np.ndarray:
        """Exact check of many paths: ``(len(paths),)`` bool, the full check's verdict (a path is free
        exactly when all its samples at ``resolution`` are); a colliding path usually costs a fraction
        of its samples.

        With certificates, each path is walked in order up to the first sample they leave, which is
        asked next (a collision proof, then Drake); the paths that sample does not settle go on coarse
        to fine, as without certificates: every ``first_stride``-th densified sample first, then the
        samples in between (the stride halving each pass), each pass skipping the paths already found
        in collision.
        ``proven_segments``: per path, the index of a segment whose samples at this resolution the
        caller has already proved free (the planner's certified straight joins), or -1; its samples
        (those ``densify`` gives it, bit for bit) are not checked again. ``middle_first``: with
        collision proofs, each path's middle sample and ``middle_probes`` more spread along it are
        tried first, in one call (a straight segment between free ends that collides, as a rule
        collides over a long stretch: its middle, or one of the points a few equal parts apart).
        """
        if proven_segments is not None and len(proven_segments) != len(paths):
            raise ConfigurationError(f"proven_segments has {len(proven_segments)} entries for {len(paths)} paths")
        samples, lines = [], []
        for i, p in enumerate(paths):
            x, seg = self.densify(self.validate_q(np.atleast_2d(p), name="path", check_limits=False), resolution)
            if proven_segments is not None and proven_segments[i] >= 0:
                keep = seg != proven_segments[i]
                x, seg = x[keep], seg[keep]
            samples.append(x)
            lines.append(seg)  # (a segment's samples lie on it in order: the certificates' runs)
        certifier = getattr(self, "certifier", None)
        if certifier is not None and first_stride > 1 and samples:
            # the certificates walk each path in order first (one proof reaches along it, so a free
            # path costs a few proofs and no Drake call) and stop at its first sample they leave;
            # that sample is where a colliding path most likely collides, so it is asked first (a
            # collision proof, then Drake). The paths it does not settle go coarse to fine from
            # there: every first_stride-th sample, middle out (a colliding path stops at its first
            # collision), then the certificates' walk and Drake on what they left
            ok = np.ones(len(samples), dtype=bool)
            prover = getattr(self, "prover", None)
            todo = np.arange(len(samples))
            if middle_first and prover is not None:
                some = [i for i, x in enumerate(samples) if len(x)]
                if some:
                    picks = [probe_indices(len(samples[i]), self.middle_probes) for i in some]
                    owner = np.repeat(np.array(some, dtype=int), [len(k) for k in picks])
                    proved = prover.proves_collision(np.concatenate([samples[i][k] for i, k in zip(some, picks)]))
                    ok[owner[proved]] = False
                todo = np.nonzero(ok)[0]
            reach = np.full(len(samples), -1)
            reach[todo] = certifier.walk([samples[i] for i in todo], [lines[i] for i in todo])
            open_ = todo[reach[todo] < np.array([len(samples[i]) for i in todo], dtype=int)]
            if not len(open_):
                return ok
            ok[open_] = self.uncertified_free(np.stack([samples[i][reach[i]] for i in open_]))
            rest_idx = open_[ok[open_]]
            if not len(rest_idx):
                return ok
            rest = [samples[i][reach[i] + 1:] for i in rest_idx]
            sub = drake_early_stop_free([x[::first_stride] for x in rest], certifier.certified, self.uncertified_free)
            alive = np.nonzero(sub)[0]
            if len(alive):
                left = [rest[i] for i in alive]
                known = [certifier.certified(x) for x in left]
                for k in known:
                    k[::first_stride] = True  # checked free in the first pass
                # (no collision proofs here: these paths passed their coarse samples, so nearly all are
                # free, and a proof attempt on a free sample is wasted)
                sub[alive] = coarse_to_fine_free(left, lambda q: self._drake_free(q, True), first_stride // 2,
                                                 known_free=known)
            ok[rest_idx] = sub
            return ok
        return coarse_to_fine_free(samples, self.is_free, first_stride)

    def segment_collides(self, q_a: np.ndarray, q_b: np.ndarray, resolution: float | None = None) -> np.ndarray:
        """For ``(B, dof)`` endpoint arrays, whether each straight segment leaves free space, ``(B,)``."""
        res = self.path_resolution if resolution is None else float(resolution)
        q_a, q_b = np.atleast_2d(q_a), np.atleast_2d(q_b)
        steps = np.maximum(1, np.ceil(np.linalg.norm(q_b - q_a, axis=1) / res).astype(int))
        samples, owner = [], []
        for i, k in enumerate(steps):
            t = np.linspace(0.0, 1.0, k + 1)[:, None]
            samples.append(q_a[i] + t * (q_b[i] - q_a[i]))
            owner.append(np.full(k + 1, i))
        free = self.is_free(np.concatenate(samples))
        owner_arr = np.concatenate(owner)
        collides = np.zeros(len(q_a), dtype=bool)
        np.logical_or.at(collides, owner_arr, ~free)
        return collides

    @staticmethod
    def path_length(path) -> float:
        """Sum of L2 distances between consecutive waypoints (same units as ``path``)."""
        path = np.atleast_2d(np.asarray(path, dtype=float))
        return float(_path_length(path)) if len(path) > 1 else 0.0

    def path_length_normalized(self, path) -> float:
        """Path length in the network's normalized units."""
        return self.path_length(self.to_normalized(path))


@njit
def _path_length(path):
    """``path_length`` of a ``(M, dof)`` float array in one loop (~1 us, against ~13 through NumPy)."""
    total = 0.0
    for i in range(path.shape[0] - 1):
        acc = 0.0
        for d in range(path.shape[1]):
            v = path[i + 1, d] - path[i, d]
            acc += v * v
        total += np.sqrt(acc)
    return total


MAX_SAMPLES = 1e8
"""``densify`` refuses a path that needs more samples (a typo in a waypoint, not a path)."""


@njit
def _densify(path, res, max_samples):
    """``PathChecks.densify``'s samples and segment indices for finite waypoints: each segment in the
    fewest steps of at most ``res`` (one loop instead of a dozen small NumPy calls). More than
    ``max_samples``: no samples, and segment index -1."""
    m, dof = path.shape
    if m == 0:
        return np.empty((0, dof)), np.zeros(0, dtype=np.int64)
    steps = np.ones(max(m - 1, 0), dtype=np.int64)
    total = 1.0
    for s in range(m - 1):
        acc = 0.0
        for d in range(dof):
            v = path[s + 1, d] - path[s, d]
            acc += v * v
        n = np.ceil(np.sqrt(acc) / res)
        total += max(n, 1.0)
        if total > max_samples:
            return np.empty((0, dof)), np.full(1, -1, dtype=np.int64)
        if n > 1.0:
            steps[s] = np.int64(n)
    count = int(total)
    out = np.empty((count, dof))
    seg = np.zeros(count, dtype=np.int64)
    out[0] = path[0]
    i = 1
    for s in range(m - 1):
        n = steps[s]
        for k in range(1, n + 1):
            f = k / n
            for d in range(dof):
                out[i, d] = path[s, d] + f * (path[s + 1, d] - path[s, d])
            seg[i] = s
            i += 1
    return out, seg


def coarse_to_fine_free(samples: list[np.ndarray], free_fn, first_stride: int = 16, *,
                        known_free: list[np.ndarray] | None = None) -> np.ndarray:
    """Whether every sample of each path is free, ``(len(samples),)`` bool, checking coarse to fine.

    ``samples``: one ``(M_i, dof)`` array per path; ``free_fn``: ``(N, dof) -> (N,)`` bool. Every
    ``first_stride``-th sample of every path goes first, then the samples in between (the stride
    halving each pass); a path found in collision is not checked further. ``known_free``: per path, the
    samples already known to be free (certified), which ``free_fn`` is not asked about.
    """
    if first_stride < 1:
        raise ConfigurationError(f"first_stride must be at least 1, got {first_stride}")
    ok = np.ones(len(samples), dtype=bool)
    if not samples:
        return ok
    owner = np.concatenate([np.full(len(x), i) for i, x in enumerate(samples)])
    local = np.concatenate([np.arange(len(x)) for x in samples])
    flat = np.concatenate(samples)
    done = np.concatenate(known_free).astype(bool) if known_free is not None else np.zeros(len(flat), dtype=bool)
    stride = int(first_stride)
    while True:
        sel = np.nonzero(~done & (local % stride == 0) & ok[owner])[0]
        if len(sel):
            free = np.asarray(free_fn(flat[sel]), dtype=bool)
            done[sel] = True
            ok[owner[sel[~free]]] = False
        if stride == 1:
            return ok
        stride //= 2


def drake_early_stop_free(samples: list[np.ndarray], certified, drake_free, first_chunk: int = 1) -> np.ndarray:
    """Whether every sample of each path is free, ``(len(samples),)`` bool, asking Drake as little as
    a collision allows.

    ``certified`` proves samples free (one call on all of them); the samples it leaves go to
    ``drake_free`` (Drake, after the collision proofs in the planner's checks) path by path, middle
    out (a path between free end points collides nearest its middle first, as a rule), in chunks
    that double from ``first_chunk``: a path stops at the chunk holding its first collision, so a
    colliding path costs a Drake check or two (or a proof), not one per uncertified sample, and a
    free one about log2 of them in calls. The verdict is that of checking every sample.
    """
    ok = np.ones(len(samples), dtype=bool)
    if not samples:
        return ok
    proved = np.asarray(certified(np.concatenate(samples)), dtype=bool)
    pending, at = [], 0
    for x in samples:
        idx = np.nonzero(~proved[at:at + len(x)])[0]
        at += len(x)
        pending.append(idx[np.argsort(np.abs(idx - 0.5 * (len(x) - 1)), kind="stable")])
    pos = np.zeros(len(samples), dtype=int)
    chunk = max(1, int(first_chunk))
    while True:
        rows = [i for i in range(len(samples)) if ok[i] and pos[i] < len(pending[i])]
        if not rows:
            return ok
        picks = [pending[i][pos[i]:pos[i] + chunk] for i in rows]
        free = np.asarray(drake_free(np.concatenate([samples[i][k] for i, k in zip(rows, picks)])), dtype=bool)
        start = 0
        for i, k in zip(rows, picks):
            ok[i] = bool(free[start:start + len(k)].all())
            start += len(k)
            pos[i] += len(k)
        chunk *= 2


def probe_indices(n: int, k: int) -> np.ndarray:
    """The sample indices of a path of ``n`` samples that ``middle_first`` tries, in this order: its
    middle, then the middles of ``k`` equal stretches (of a path shorter than ``k + 1`` samples, some
    twice)."""
    return (_probe_fractions(int(k)) * n).astype(np.int64) if n > 0 else np.zeros(0, dtype=np.int64)


@functools.lru_cache(maxsize=8)
def _probe_fractions(k: int) -> np.ndarray:
    return np.r_[0.5, (np.arange(max(k, 0)) + 0.5) / max(k, 1)]
