"""Training pairs (start, goal) with ground-truth speed at both ends.

Sampling follows the published recipe: starts near obstacles (``d_min <= d <= d_max``, i.e. where
the speed is strictly between its extremes: for a manifold scene, near the surface;
here a configurable share of them; the rest uniform), goal = start + a random unit
direction times U(0, 1) times the box diagonal, kept only inside the box. Speeds come
from a pluggable source (default: the scene's exact Drake clearance over worker
processes). Results are cached on disk, keyed by the scene hash and the settings.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Callable, Literal

import numpy as np
from tqdm.auto import tqdm

from pc_drake.data.band_walk import band_walk, walk_queries_per_sample
from pc_drake.errors import ConfigurationError, SceneError
from pc_drake.files import atomic_path, read_cache
from pc_drake.paths import cache_dir
from pc_drake.settings import COUNT, FRACTION, NON_NEGATIVE_INT, check_fields

if TYPE_CHECKING:
    from pc_drake.scene.scene import Scene

__all__ = ["PairDataConfig", "PairData", "generate_pairs", "exact_speed_source", "data_estimate", "with_contact_speed"]

_CHUNK = 20_000
_WALK_PILOT = 4
"""Unrecorded steps in which each band walk tunes its step size."""


@dataclass
class PairDataConfig:
    """How training pairs are sampled."""

    num_pairs: int = 200_000
    """Number of (start, goal) pairs."""
    near_fraction: float = 0.75
    """Share of starts drawn from the band d_min <= d <= d_max (the rest: uniform)."""
    seed: int = 0
    """Sampling seed."""
    source: str = "exact"
    """Name of the speed source (part of the cache key)."""
    band_sampler: Literal["auto", "rejection", "walk"] = "auto"
    """How band starts are drawn: 'rejection' from uniform configurations (1 / p speed queries per
    sample where a share p of the box is in the band), 'walk' (each rejection sample starts a
    random walk that stays in the band, ``pc_drake.data.band_walk``: the same distribution at about
    one query per sample), or 'auto': 'walk' when the first chunk finds less than ``walk_below`` of
    the box in the band, else 'rejection'."""
    walk_below: float = 0.05
    """'auto' walks where the band holds less than this share of the box."""
    walk_steps: int = 20
    """Recorded steps of each band walk (longer: cheaper per sample, more correlated)."""
    reach_fraction: float = 0.0
    """Share of starts that are reach starts (``pc_drake.data.reach``: free, the end effector within
    ``reach_distance`` of an obstacle's surface), taken from the uniform share; needs
    ``robot.end_effector``."""
    reach_distance: float = 0.15
    """A reach start's end effector lies at most this far (m) from the environment."""

    def key(self, scene_hash: str) -> str:
        settings = asdict(self)
        if self.band_sampler == "auto":  # both samplers draw the same distribution: caches stay valid
            for name in ("band_sampler", "walk_below", "walk_steps"):
                settings.pop(name)
        if not self.reach_fraction:  # keys of data without reach starts stay as they were
            for name in ("reach_fraction", "reach_distance"):
                settings.pop(name)
        text = json.dumps({"scene": scene_hash, **settings}, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def validate(self) -> None:
        check_fields(self, {"num_pairs": COUNT, "seed": NON_NEGATIVE_INT, "walk_below": FRACTION,
                            "walk_steps": COUNT}, "data.")
        if not 0.0 < self.near_fraction <= 1.0:
            raise ConfigurationError(f"data.near_fraction must lie in (0, 1], got {self.near_fraction!r}")
        if not 0.0 <= self.reach_fraction <= 1.0 - self.near_fraction:
            raise ConfigurationError(f"data.reach_fraction must lie in [0, 1 - data.near_fraction], got "
                                     f"{self.reach_fraction!r}")
        if not self.reach_distance > 0.0:
            raise ConfigurationError(f"data.reach_distance must be positive, got {self.reach_distance!r}")
        if self.band_sampler not in ("auto", "rejection", "walk"):
            raise ConfigurationError(f"data.band_sampler must be 'auto', 'rejection' or 'walk', "
                                     f"got {self.band_sampler!r}")


@dataclass(kw_only=True)
class PairData:
    """Normalized starts/goals ``(N, dof)`` float32 and speeds ``(N,)`` float32; ``sampler``: how the
    band starts were drawn ('rejection' or 'walk')."""

    xs: np.ndarray
    xg: np.ndarray
    speed_s: np.ndarray
    speed_g: np.ndarray
    sampler: Literal["rejection", "walk"] = "rejection"

    def __len__(self) -> int:
        return len(self.xs)


def with_contact_speed(data: PairData, floor: float, speed: float) -> PairData:
    """``data`` with every speed at or below the speed model's ``floor`` (contact: the clip of
    d_min / d_max) set to ``speed``; the other speeds and the configurations are ``data``'s."""
    def relabel(s: np.ndarray) -> np.ndarray:
        return np.where(s <= floor * (1 + 1e-5), np.float32(speed), s).astype(np.float32)

    return PairData(xs=data.xs, xg=data.xg, speed_s=relabel(data.speed_s), speed_g=relabel(data.speed_g),
                    sampler=data.sampler)


def exact_speed_source(scene: Scene) -> Callable[[np.ndarray], np.ndarray]:
    """S*(q) from Drake's exact clearance (``Scene.speed``) for ``(B, dof)`` joint positions."""
    return lambda q: scene.speed(q)


def _read_pairs(path: Path) -> PairData:
    with np.load(path, allow_pickle=False) as data:
        sampler = str(data["sampler"]) if "sampler" in data.files else "rejection"  # older caches: rejection
        out = PairData(xs=data["xs"], xg=data["xg"], speed_s=data["speed_s"], speed_g=data["speed_g"], sampler=sampler)
    if not (out.xs.shape == out.xg.shape and out.xs.ndim == 2 and len(out.speed_s) == len(out.speed_g) == len(out.xs)):
        raise ValueError("arrays of inconsistent shapes")
    return out


class _Chunks:
    """Finished chunks of speed queries saved under ``folder`` (each file whole), so a killed
    generation resumes where it stopped; without a folder nothing is saved."""

    def __init__(self, folder: Path | None):
        self.folder = folder
        if folder is not None:
            folder.mkdir(parents=True, exist_ok=True)

    def has(self, name: str) -> bool:
        return self.folder is not None and (self.folder / f"{name}.npz").is_file()

    def get(self, name: str, compute: Callable[[], dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
        if self.folder is None:
            return compute()
        path = self.folder / f"{name}.npz"

        def reader(p: Path) -> dict[str, np.ndarray]:
            with np.load(p, allow_pickle=False) as data:
                return {k: data[k] for k in data.files}

        stored = read_cache(path, reader, "training-data chunk")
        if stored is not None:
            return stored
        out = compute()
        try:
            with atomic_path(path) as tmp:
                np.savez(tmp, **out)
        except OSError:  # a concurrent generation of the same data finished and removed the folder
            pass
        return out


def _speeds(source, scene, x: np.ndarray, bar) -> np.ndarray:
    out = []
    for chunk in np.array_split(x, max(1, int(np.ceil(len(x) / _CHUNK)))):
        out.append(source(scene.from_normalized(chunk)))
        bar.update(len(chunk))
    return np.concatenate(out) if out else np.zeros(0)


def generate_pairs(scene: Scene, config: PairDataConfig, *, speed_source=None, use_cache: bool = True,
                   progress: bool = True) -> PairData:
    """Sample pairs and their speeds (cached under ``~/.cache/pc_drake/pairs``).

    The speed queries run in chunks of 20,000 configurations, each chunk drawn from its own seed
    and saved as it finishes (beside the cache, in ``<key>.partial/``): a generation that is
    killed resumes at its first unfinished chunk and gives the same data as one that was not.
    """
    config.validate()
    path = cache_dir("pairs") / f"{scene.name}-{config.key(scene.hash)}.npz"
    cached = read_cache(path, _read_pairs, "training-data cache") if use_cache else None
    if cached is not None:
        return cached
    chunks = _Chunks(path.with_suffix(".partial") if use_cache else None)
    source = speed_source or exact_speed_source(scene)
    n, dof = config.num_pairs, scene.dof
    s_low, s_high = scene.speed_range()
    n_near = int(round(config.near_fraction * n))
    bar = tqdm(total=None, desc=f"speeds {scene.name}", unit="cfg", disable=not progress, smoothing=0.1)

    def in_band(sp: np.ndarray) -> np.ndarray:
        return (sp > s_low + 1e-6) & (sp < s_high - 1e-6)

    def near_chunk(k: int) -> dict[str, np.ndarray]:
        cand = np.random.default_rng([config.seed, 1, k]).random((_CHUNK, dof)) - 0.5
        sp = _speeds(source, scene, cand, bar)
        keep = in_band(sp)
        return {"x": cand[keep], "s": sp[keep]}

    def walk_chunk(k: int, needed: int, seeds: dict[str, np.ndarray] | None = None) -> dict[str, np.ndarray]:
        seeds = seeds if seeds is not None else near_chunk(k)

        def speed_of(x: np.ndarray) -> np.ndarray:
            return _speeds(source, scene, x, bar)

        # no longer than the samples still needed take (the last chunk, or a dense band)
        steps = min(config.walk_steps, int(np.ceil(max(0, needed - len(seeds["x"])) / max(1, len(seeds["x"])))))
        wx, ws, _ = band_walk(speed_of, in_band, seeds["x"], seeds["s"], steps,
                              np.random.default_rng([config.seed, 4, k]), pilot=_WALK_PILOT)
        return {"x": np.concatenate([seeds["x"], wx]), "s": np.concatenate([seeds["s"], ws]),
                "seeds": np.array([len(seeds["x"])])}

    near_x, near_s, have = [], [], 0
    walk = config.band_sampler == "walk"
    max_chunks = max(1000, int(np.ceil(50 * n_near / _CHUNK)))
    for k in range(max_chunks):
        if have >= n_near:
            break
        name = f"{'walk' if walk else 'near'}_{k:05d}"
        fresh, t_start = not chunks.has(name), time.perf_counter()
        part = chunks.get(name, lambda k=k, have=have: walk_chunk(k, n_near - have) if walk else near_chunk(k))
        if k == 0:
            band_fraction = int(part["seeds"][0] if "seeds" in part else len(part["x"])) / _CHUNK
            if config.band_sampler == "auto" and band_fraction < config.walk_below:
                walk = True  # this chunk's band samples start the first walks
                part = chunks.get("walk_00000", lambda part=part: walk_chunk(0, n_near, part))
        near_x.append(part["x"])
        near_s.append(part["s"])
        have += len(part["x"])
        if k == 0 and fresh and progress and have < n_near:  # the first chunk says what the whole will cost
            estimate = data_estimate(band_fraction, time.perf_counter() - t_start, n, n_near,
                                     walk_steps=config.walk_steps if walk else 0)
            tqdm.write(f"{scene.name}: {100 * estimate['band_fraction']:.1f} % of uniform configurations lie in the "
                       f"d_min..d_max band ({'band walks' if walk else 'rejection sampling'}); about "
                       f"{estimate['queries'] / 1e6:.2f} M speed queries, ~{estimate['minutes']:.0f} min for the "
                       "training data" + (" (lower data.near_fraction to cut it)" if estimate["minutes"] > 10 else "")
                       + (", and the reach starts' search on top" if config.reach_fraction else ""))
    if have < n_near:
        raise SceneError(f"scene {scene.name!r}: too few configurations lie between d_min and d_max from the "
                         f"obstacles ({have} of {n_near} wanted); lower data.near_fraction")
    xs_near = np.concatenate(near_x)[:n_near] if near_x else np.zeros((0, dof))
    ss_near = np.concatenate(near_s)[:n_near] if near_s else np.zeros(0)
    n_reach = int(round(config.reach_fraction * n))
    xs_reach, ss_reach = _reach_starts(chunks, scene, config, n_reach, source, bar)
    xs_uni = np.random.default_rng([config.seed, 2]).random((n - n_near - n_reach, dof)) - 0.5
    ss_uni = _chunked_speeds(chunks, "uniform", source, scene, xs_uni, bar)
    xs = np.concatenate([xs_near, xs_reach, xs_uni])
    ss = np.concatenate([ss_near, ss_reach, ss_uni])
    rng = np.random.default_rng([config.seed, 3])
    order = rng.permutation(n)
    xs, ss = xs[order], ss[order]
    # goals: s + unit direction * U(0,1) * diagonal, resampled until inside the box
    xg = np.empty_like(xs)
    todo = np.arange(n)
    diag = np.sqrt(dof)
    while len(todo):
        d = rng.normal(size=(len(todo), dof))
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        cand = xs[todo] + d * rng.random((len(todo), 1)) * diag
        ok = np.all(np.abs(cand) <= 0.5, axis=1)
        xg[todo[ok]] = cand[ok]
        todo = todo[~ok]
    sg = _chunked_speeds(chunks, "goal", source, scene, xg, bar)
    bar.close()
    data = PairData(xs=xs.astype(np.float32), xg=xg.astype(np.float32), speed_s=ss.astype(np.float32),
                    speed_g=sg.astype(np.float32),
                    sampler="walk" if walk else "rejection")
    if use_cache:
        with atomic_path(path) as tmp:  # a unique name: concurrent writers each finish
            np.savez(tmp, xs=data.xs, xg=data.xg, speed_s=data.speed_s, speed_g=data.speed_g, sampler=np.array(data.sampler))
        shutil.rmtree(chunks.folder, ignore_errors=True)
    return data


def data_estimate(band_fraction: float, first_chunk_s: float, num_pairs: int, n_near: int, *,
                  walk_steps: int = 0) -> dict:
    """Speed queries and minutes a generation will take, from its first chunk (``_CHUNK`` uniform
    configurations, ``band_fraction`` of them in the band, ``first_chunk_s`` seconds, its walks
    included when ``walk_steps``): the ``n_near`` band starts (by rejection, or by band walks of
    ``walk_steps``), the uniform starts and one goal per pair."""
    per_sample = (walk_queries_per_sample(band_fraction, walk_steps, _WALK_PILOT) if walk_steps
                  else 1.0 / max(band_fraction, 1e-6))
    per_query = first_chunk_s / (_CHUNK * max(band_fraction, 1e-6) * per_sample * (1 + walk_steps) if walk_steps
                                 else _CHUNK)
    near_queries = n_near * per_sample
    queries = near_queries + (num_pairs - n_near) + num_pairs
    return {"band_fraction": band_fraction, "queries": queries, "minutes": queries * per_query / 60.0}


def _reach_starts(chunks: _Chunks, scene, config: PairDataConfig, n_reach: int, source, bar
                  ) -> tuple[np.ndarray, np.ndarray]:
    """``n_reach`` reach starts (``pc_drake.data.reach``) and their speeds, by rejection from
    uniform configurations chunk by chunk (each chunk its own seed, saved as it finishes)."""
    from pc_drake.data.reach import reach_candidates

    xs, ss, have = [], [], 0
    for k in range(max(1000, int(np.ceil(50 * n_reach / _CHUNK)))):
        if have >= n_reach:
            break

        def compute(k=k) -> dict[str, np.ndarray]:
            cand = np.random.default_rng([config.seed, 5, k]).random((_CHUNK, scene.dof)) - 0.5
            x = cand[reach_candidates(scene, cand, config.reach_distance)]
            return {"x": x, "s": _speeds(source, scene, x, bar)}

        part = chunks.get(f"reach_{k:05d}", compute)
        xs.append(part["x"])
        ss.append(part["s"])
        have += len(part["x"])
    if have < n_reach:
        raise SceneError(f"scene {scene.name!r}: too few reach starts ({have} of {n_reach} wanted); lower "
                         "data.reach_fraction or raise data.reach_distance")
    dof = scene.dof
    return ((np.concatenate(xs)[:n_reach] if xs else np.zeros((0, dof))),
            (np.concatenate(ss)[:n_reach] if ss else np.zeros(0)))


def _chunked_speeds(chunks: _Chunks, name: str, source, scene, x: np.ndarray, bar) -> np.ndarray:
    """Speeds at ``x`` computed (or resumed) chunk by chunk."""
    out = []
    for k, start in enumerate(range(0, len(x), _CHUNK)):
        part = x[start:start + _CHUNK]
        out.append(chunks.get(f"{name}_{k:05d}", lambda part=part: {"s": _speeds(source, scene, part, bar)})["s"])
    return np.concatenate(out) if out else np.zeros(0)
