"""PC-Planner's planner: bidirectional descent on the learned time field + adaptive replanning.

The descent runs over a field backend (``backends``: torch, NumPy or compiled); a failed descent
goes to the ``replanning.AdaptiveReplanner`` (the paper's rounds, the roadmap tier, the global round).

``TimeFieldPlanner.load(scene)`` loads the shipped model of a scene; ``plan`` and
``plan_many`` return ``PlanResult`` records. Every reported success has passed the
scene's exact Drake path check at the scene's ``path_resolution``; the collision oracle
used *inside* adaptive replanning is pluggable (exact Drake by default).
"""

from __future__ import annotations

import contextlib
import os
import queue
import threading
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
import torch

from pc_drake.data.roadmap import Roadmap, RoadmapError, default_roadmap_path, load_roadmap
from pc_drake.errors import ConfigurationError
from pc_drake.model.io import default_model_path, load_time_field
from pc_drake.model.time_field import TimeField
from pc_drake.planning.backends import CompiledBackend, FieldBackends
from pc_drake.planning.config import PlannerConfig
from pc_drake.planning.descent import DescentResult, track_best_gap
from pc_drake.planning.lockstep import run_lockstep
from pc_drake.planning.oracle import CollisionOracle, ExactOracle
from pc_drake.planning.pipeline import run_pipeline
from pc_drake.planning.replanning import DISCONNECTED, AdaptiveReplanner
from pc_drake.planning.result import Failure, PlanResult, STAGES
from pc_drake.planning.pocket_escape import escape_path
from pc_drake.planning.roadmap_route import RoadmapRouter, RouteConfig
from pc_drake.scene import Scene


__all__ = ["PlannerConfig", "PlanResult", "Failure", "TimeFieldPlanner", "CollisionOracle", "ExactOracle", "STAGES",
           "route_config"]


def route_config(config: PlannerConfig) -> RouteConfig:
    """The roadmap route's settings of a planner with ``config`` (its defaults, seeded by the planner)."""
    return RouteConfig(seed=config.seed)


JOIN_PROBES = (0.5, 0.25, 0.75)
"""Points (fractions of the way) of a straight join that the certificates must prove before it is walked."""


class TimeFieldPlanner:
    """Plans with a trained time field on a scene.

    Args:
        scene: the ``Scene``.
        model: a trained ``TimeField``.
        config: ``PlannerConfig``.
        oracle: collision oracle used inside adaptive replanning (default ``ExactOracle``).
        manifest: the model's manifest (for reports).
        roadmap: the scene's ``Roadmap`` for the roadmap tier (None: no such tier).
    """

    def __init__(self, scene: Scene, model, config: PlannerConfig | None = None, *, oracle: CollisionOracle | None = None,
                 manifest: dict | None = None, device="cpu", roadmap: Roadmap | None = None):
        self.scene = scene
        self.model = model.to(device).eval()
        for p in self.model.parameters():
            p.requires_grad_(False)
        self.config = config or PlannerConfig()
        self.config.validate()  # also when a setting was changed after construction
        self.oracle = oracle or ExactOracle(scene)
        self.manifest = manifest or {}
        self.device = torch.device(device)
        self.backends = FieldBackends(self.model, self.config, self.device)
        if self.config.certificates:  # the scene's own settings too, for checks outside the planner
            scene.enable_certificates()  # built once per scene (a fraction of a second)
            if self.config.collision_proofs:
                scene.collision_proofs = True
        if roadmap is not None and roadmap.scene_hash != scene.hash:
            raise RoadmapError(f"the roadmap was built for another scene or scene version (hash {roadmap.scene_hash} "
                               f"!= {scene.hash} of {scene.name!r})")
        router = (RoadmapRouter(scene, roadmap, route_config(self.config))
                  if roadmap is not None and self.config.roadmap else None)
        self.replanner = AdaptiveReplanner(scene, self.config, self.oracle, router, self._descend_legs, self.travel_time)
        self._replanner_lock = threading.Lock()
        """Held by the thread that replans with ``replanner`` (the others take copies)."""
        self._spare_replanners: queue.SimpleQueue = queue.SimpleQueue()
        """Copies of ``replanner`` that no thread holds now (made as ``plan_many``'s workers need them)."""
        self._spare_key: tuple = ()

    @property
    def router(self) -> RoadmapRouter | None:
        """The roadmap tier (None without a roadmap)."""
        return self.replanner.router

    @classmethod
    def load(cls, scene: Scene | str, method: str = "pc", *, path: str | Path | None = None, config: PlannerConfig | None = None,
             device="cpu", oracle: CollisionOracle | None = None,
             roadmap: str | Path | Roadmap | None = None) -> "TimeFieldPlanner":
        """Load the shipped model ``models/<scene>/<method>.pt`` (or ``path``) for ``scene`` (name or Scene).

        The roadmap tier uses ``roadmap`` (a file or a ``Roadmap``), else ``roadmap.npz`` beside
        the model file when it exists; a roadmap file of another scene version
        raises ``RoadmapError``. ``config.roadmap=False`` loads none.
        """

        if not hasattr(scene, "plant"):
            scene = Scene.load(scene)
        model, manifest = load_time_field(path or default_model_path(scene, method), scene=scene, device=device)
        config = config or PlannerConfig()
        wanted = config.roadmap and config.adaptive  # the tier only runs in adaptive replanning
        if wanted and not isinstance(roadmap, Roadmap):
            # an explicit file; else the one beside the model (training writes it there)
            beside = Path(path).with_name("roadmap.npz") if path is not None else default_roadmap_path(scene)
            file = Path(roadmap) if roadmap is not None else beside
            roadmap = load_roadmap(file, scene) if (roadmap is not None or file.is_file()) else None
            recorded = manifest.get("roadmap")
            built = recorded.get("nodes") if isinstance(recorded, dict) else None
            if roadmap is None and built:
                warnings.warn(f"{scene.name}: the model was trained with a roadmap ({built} nodes) but no {file} "
                              "lies beside it: planning without the roadmap tier (copy the training's roadmap.npz "
                              "there, pass roadmap=..., or build one with pc-drake roadmap)", stacklevel=2)
        return cls(scene, model, config, oracle=oracle, manifest=manifest, device=device,
                   roadmap=roadmap if wanted else None)

    # ------------------------------------------------------------ helpers
    def travel_time(self, xs: np.ndarray, xg: np.ndarray) -> np.ndarray:
        """T(s, g) for normalized ``(B, dof)`` arrays."""
        return self.backends.pick(len(xs)).travel_time(xs, xg)

    def _paths_free(self, paths_q: list[np.ndarray], proven_segments: list[int] | None = None, *,
                    middle_first: bool = False) -> np.ndarray:
        """The exact verdict on each path (radians), coarse to fine: a colliding one stops early;
        ``proven_segments``: per path a segment already proved free, or -1; ``middle_first``: a
        collision proof at each path's middle first (``Scene.paths_free``)."""
        return np.asarray(self.scene.paths_free(paths_q, proven_segments=proven_segments, middle_first=middle_first),
                          dtype=bool)

    def _descend(self, xs: np.ndarray, xg: np.ndarray, join_at_start: bool = False):
        """Batched descent on the backend for this many rows: (paths with the exact end points,
        iterations, converged, the index of each path's segment already proved free or -1).
        ``join_at_start``: with straight joins, try the straight join before the first step too."""
        return self._descend_stopping(xs, xg, join_at_start)[:4]

    def _joins(self) -> bool:
        return bool(self.config.straight_first and self.config.straight_joins and self.scene.certifier is not None)

    def _descend_stopping(self, xs: np.ndarray, xg: np.ndarray, join_at_start: bool = False,
                          stop: "Callable[[np.ndarray], np.ndarray] | None" = None):
        """``_descend``, and which rows ``stop`` stopped (``_descend_joining``), as a fifth entry."""
        c = self.config
        backend = self.backends.pick(len(xs))
        joined = stopped = np.zeros(len(xs), dtype=bool)
        if self._joins() and c.compiled_joins and isinstance(backend, CompiledBackend):
            import pc_drake.planning.compiled_joins as compiled_joins  # numba loads only when needed

            res, joined, stopped = compiled_joins.descend_joining(
                backend.compiled, self.scene.certifier, self.scene, xs, xg, alpha=c.alpha, tol=c.tol,
                max_iters=c.max_iters, patience=c.patience, join_every=c.join_every, probes=JOIN_PROBES,
                join_at_start=join_at_start, stop=stop, verdict_after=c.verdict_after)
        elif self._joins():
            res, joined, stopped = self._descend_joining(backend, xs, xg, join_at_start, stop)
        else:
            res = backend.descend(xs, xg, alpha=c.alpha, tol=c.tol, max_iters=c.max_iters, patience=c.patience)
        paths = []
        for b in range(len(xs)):
            p = res.path(b)
            p[0], p[-1] = xs[b], xg[b]  # the query's own end points, bit for bit
            paths.append(p)
        # a certified join is the segment between the two branches' tips (waypoints k and k + 1)
        proven = [int(k) if j else -1 for j, k in zip(joined, res.iterations)]
        return paths, res.iterations, res.converged, proven, stopped

    def _descend_legs(self, xs: np.ndarray, xg: np.ndarray):
        """The replanning rounds' descents (start to candidate, candidate to goal): ``_descend``,
        whose straight join is tried before the first step too (the planner's own query has had its
        straight segment checked already; a candidate's legs have not)."""
        return self._descend(xs, xg, join_at_start=True)

    def _descend_joining(self, backend, xs: np.ndarray, xg: np.ndarray, join_at_start: bool = False,
                         stop: "Callable[[np.ndarray], np.ndarray] | None" = None
                         ) -> tuple[DescentResult, np.ndarray, np.ndarray]:
        """The descent in stretches of ``join_every`` steps; after each, a branch pair whose straight
        join the certificates prove free stops there (its path ends start branch, join, goal branch).
        The stopping rules are the descent's own (``tol``; ``patience`` counted across stretches).
        ``stop``: after the first stretch that reaches ``verdict_after`` steps, called once with the
        rows still descending, returns which of them to stop there.
        Returns the descent, which rows stopped at a proved join and which ``stop`` stopped."""
        c = self.config
        n = len(xs)
        s, g = np.array(xs, dtype=float), np.array(xg, dtype=float)
        starts, goals = [s[None].copy()], [g[None].copy()]  # blocks of steps, (steps, n, dof) each
        gap = np.linalg.norm(g - s, axis=1)
        converged = gap < c.tol
        active = ~converged
        iterations = np.zeros(n, dtype=int)
        best_gap, best_it = gap.copy(), np.zeros(n, dtype=int)
        it = 0
        joined = np.zeros(n, dtype=bool)
        stopped = np.zeros(n, dtype=bool)
        asked = stop is None
        if join_at_start:
            self._try_joins(s, g, converged, active, joined)
        while active.any() and it < c.max_iters:
            idx = np.nonzero(active)[0]
            k = min(c.join_every, c.max_iters - it)
            r = backend.descend(s[idx], g[idx], alpha=c.alpha, tol=c.tol, max_iters=k, patience=c.max_iters)
            steps = r.start_branch.shape[0] - 1
            # this stretch's k steps for every row: the active rows' branches (held at their last
            # point once the backend stopped), the others where they stand
            block_s, block_g = np.repeat(s[None], k, 0), np.repeat(g[None], k, 0)
            if steps:
                block_s[:steps, idx], block_g[:steps, idx] = r.start_branch[1:], r.goal_branch[1:]
                block_s[steps:, idx], block_g[steps:, idx] = r.start_branch[steps], r.goal_branch[steps]
                s[idx], g[idx] = r.start_branch[steps], r.goal_branch[steps]
            starts.append(block_s)
            goals.append(block_g)
            track_best_gap(r.start_branch, r.goal_branch, np.asarray(r.iterations, dtype=np.int64), idx, it,
                           0.25 * c.alpha, best_gap, best_it)
            iterations[idx] = it + r.iterations
            it += k
            converged[idx[r.converged]] = True
            stuck = (it - best_it[idx]) > c.patience
            active[idx[r.converged | stuck | (r.iterations < k)]] = False
            self._try_joins(s, g, converged, active, joined)
            if not asked and it >= c.verdict_after and active.any():
                asked = True
                rows = np.nonzero(active)[0]
                halt = rows[np.asarray(stop(rows), dtype=bool)]
                stopped[halt], active[halt] = True, False
        return DescentResult(start_branch=np.concatenate(starts), goal_branch=np.concatenate(goals), iterations=iterations,
                             converged=converged), joined, stopped

    def _try_joins(self, s: np.ndarray, g: np.ndarray, converged: np.ndarray, active: np.ndarray,
                   joined: np.ndarray) -> None:
        """Stop, in place, each active row whose branch tips ``s``, ``g`` (normalized) the certificates
        join by a straight segment proved free."""
        rows = np.nonzero(active)[0]
        if not len(rows):
            return
        certifier = self.scene.certifier
        qa, qb = self.scene.from_normalized(s[rows]), self.scene.from_normalized(g[rows])
        # a join the certificates cannot prove at its quarter points is not walked (most tries fail,
        # and a walk costs a proof per few samples up to where it fails); the walk alone accepts a
        # join, and a join skipped here is tried again join_every steps later (the probe points need
        # not be walk samples: rarely, a join the walk would have accepted waits for a later try)
        keep = np.ones(len(rows), dtype=bool)
        if JOIN_PROBES:
            probe = certifier.certified(np.concatenate([qa + f * (qb - qa) for f in JOIN_PROBES]))
            keep = probe.reshape(len(JOIN_PROBES), -1).all(0)
        for i, a, b in zip(rows[keep], qa[keep], qb[keep]):
            if certifier.proves_free(self.scene.densify(np.stack([a, b]))[0], collinear=True):
                converged[i], active[i], joined[i] = True, False, True

    # --------------------------------------------------------------- API
    def plan(self, q_start, q_goal) -> PlanResult:
        """Plan one query (radians). Wrong length, NaN or outside the box raise ``ConfigurationError``."""
        qs = self.scene.validate_q(q_start, name="start")
        qg = self.scene.validate_q(q_goal, name="goal")
        if qs.ndim != 1 or qg.ndim != 1:
            raise ConfigurationError("plan() takes one start and one goal; use plan_many for batches")
        return self._plan_validated(qs[None], qg[None])[0]

    def plan_many(self, q_starts, q_goals) -> list[PlanResult]:
        """Plan a batch of queries ``(B, dof)``: their straight segments, one batched descent and the
        exact checks, then each failed query's replanning; times are amortized. With
        ``PlannerConfig.workers`` > 1, the chunks of ``worker_chunk`` queries and then the replanning, in
        batches of ``replan_batch`` queries, run on that many threads; each query's result is the same
        with any number of workers and any batch of two or more queries. A failed query's pocket escape
        (``PlannerConfig.pocket_escape_s``) runs for a call of one query, and for larger batches only with
        ``pocket_escape_batches``."""
        qs = np.atleast_2d(self.scene.validate_q(q_starts, name="start"))
        qg = np.atleast_2d(self.scene.validate_q(q_goals, name="goal"))
        if qs.shape != qg.shape:
            raise ConfigurationError(f"start and goal batches differ in shape: {qs.shape} vs {qg.shape}")
        return self._plan_validated(qs, qg)

    def _plan_validated(self, qs: np.ndarray, qg: np.ndarray) -> list[PlanResult]:
        """``plan_many`` of validated ``(B, dof)`` batches (radians, inside the box)."""
        results = self._plan_batch(qs, qg)
        c = self.config
        if (c.adaptive and c.pocket_escape_s > 0 and self.router is not None
                and (len(qs) == 1 or c.pocket_escape_batches)):
            for i, r in enumerate(results):
                if not r.success and r.failure in _ESCAPABLE:
                    results[i] = self._escape(qs[i], qg[i], r)
        return results

    def _escape(self, qs: np.ndarray, qg: np.ndarray, failed: PlanResult) -> PlanResult:
        """``failed``'s query planned again between the ends of trees grown out of the pockets that its
        start or goal lie in (``pocket_escape``), or ``failed`` with the time spent added."""
        t0 = time.perf_counter()
        c = self.config
        rng = np.random.default_rng([c.seed, 91])
        xs, xg = self.scene.to_normalized(qs), self.scene.to_normalized(qg)

        def give_up() -> PlanResult:
            spent = time.perf_counter() - t0
            failed.replan_time_s += spent
            failed.time_s += spent
            return failed

        seconds = c.pocket_escape_s / 2
        if c.adaptive_time_limit is not None:  # the replanning's limit bounds the escape too
            seconds = min(seconds, max(0.0, c.adaptive_time_limit - failed.replan_time_s) / 2)
        # a router no other thread uses meanwhile: its memory of attachments is not for two threads at once
        with self._checking(), self._borrowed_replanner() as replanner:
            legs = [escape_path(self.scene, replanner.router, x, min_component=max(1, c.verdict_min_component),
                                seconds=seconds, step=c.pocket_escape_step, rng=rng) for x in (xs, xg)]
        if any(leg is None for leg in legs) or all(len(leg) == 1 for leg in legs):
            return give_up()  # no way out found, or no end in a pocket: nothing new to plan
        out, back = legs
        inner = self._plan_batch(self.scene.from_normalized(out[-1])[None],
                                 self.scene.from_normalized(back[-1])[None])[0]
        if not inner.success:
            return give_up()
        path = np.concatenate([out[:-1], self.scene.to_normalized(inner.path), back[::-1][1:]])
        with self._checking():
            if not self.scene.check_path(self.scene.from_normalized(path)).free:  # the exact check has the last word
                return give_up()
        result = self._result(path, True, Failure.NONE, "", "pocket", failed.iterations + inner.iterations,
                              replanned=True)
        spent = time.perf_counter() - t0
        result.time_s = failed.time_s + spent
        result.descent_time_s, result.check_time_s = failed.descent_time_s, failed.check_time_s
        result.replan_time_s = failed.replan_time_s + spent
        return result

    def _plan_batch(self, qs: np.ndarray, qg: np.ndarray) -> list[PlanResult]:
        """``plan_many`` of validated ``(B, dof)`` batches, without the pocket escape."""
        t0 = time.perf_counter()
        n = len(qs)
        chunk = int(self.config.worker_chunk)
        starts = range(0, n, chunk)  # chunks whatever the workers: each query's result is the same either way
        workers = min(self.workers, len(starts)) if len(starts) > 1 else 1  # one chunk: on the calling thread
        # this planner's checks on every thread it plans on, whatever other planners of the scene use
        with self._checking(), _one_blas_thread():  # the same products, rounded the same, with any number of workers
            if workers <= 1:
                first = _FirstPass.merge([self._first_pass(qs[a:a + chunk], qg[a:a + chunk], a) for a in starts])
                batches = [(batch, self._replan_on_worker(batch)) for batch in self._replan_batches(first.jobs)]
            else:
                # the chunks' compiled descents side by side, one thread on the replanning (Python) while
                # chunks are left, every thread on it after (``pipeline``)
                parts, batches = run_pipeline(
                    [self._on_worker(self._first_pass, qs[a:a + chunk], qg[a:a + chunk], a) for a in starts],
                    lambda part: self._replan_batches(part.jobs), self._on_worker(self._replan_on_worker), workers)
                first = _FirstPass.merge(parts)
        done = [(job, out) for batch, outs in batches for job, out in zip(batch, outs)]
        results = first.results
        replan_s = np.zeros(n)
        for job, (result, seconds) in done:
            results[job.index], replan_s[job.index] = result, seconds
        for index, seconds in first.verdict_s.items():  # an early verdict is part of the query's replanning
            replan_s[index] += seconds
        elapsed = time.perf_counter() - t0
        for r, replan in zip(results, replan_s):
            r.time_s = elapsed / n
            r.descent_time_s = first.descent_s / n
            r.check_time_s = first.check_s / n
            r.replan_time_s = float(replan)
        return results  # type: ignore[return-value]

    def _checking(self):
        """A context in which this thread's exact checks use this planner's certificates and collision
        proofs (``Scene.check_settings``: other threads on the scene keep theirs)."""
        return self.scene.check_settings(self.config.certificates, self.config.collision_proofs)

    def _on_worker(self, fn: Callable, *args) -> Callable:
        """``fn(*args, *more)`` as a function that a worker thread runs within ``_checking``."""
        def run(*more):
            with self._checking():
                return fn(*args, *more)
        return run

    @property
    def workers(self) -> int:
        """The threads ``plan_many`` uses (``PlannerConfig.workers``; None: torch's thread count, at
        most the cores this process may use)."""
        if self.config.workers is not None:
            return int(self.config.workers)
        if not isinstance(self.model, TimeField) or self.device.type != "cpu" or self.config.backend == "torch":
            return 1  # torch's own threads (or the device) carry the batch: more workers would oversubscribe
        cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
        return max(1, min(torch.get_num_threads(), cores))

    def _first_pass(self, qs: np.ndarray, qg: np.ndarray, offset: int = 0) -> "_FirstPass":
        """The straight segments, the descent and its path check of validated queries (radians);
        queries ``offset + i``. Returns the results settled here and the failed descents to replan."""
        n = len(qs)
        out = _FirstPass(results=[None] * n, jobs=[])
        ends_free = np.asarray(self.scene.is_free(np.concatenate([qs, qg])), dtype=bool)  # one call for both
        start_free, goal_free = ends_free[:n], ends_free[n:]
        valid = np.nonzero(start_free & goal_free)[0]
        for i in np.nonzero(~(start_free & goal_free))[0]:
            why = Failure.START_IN_COLLISION if not start_free[i] else Failure.GOAL_IN_COLLISION
            out.results[i] = PlanResult(success=False, path=np.zeros((0, self.scene.dof)), length=0.0,
                                        length_normalized=0.0, time_s=0.0, iterations=0, replanned=False,
                                        reason=why.value, failure=why)
        xs, xg = self.scene.to_normalized(qs[valid]), self.scene.to_normalized(qg[valid])
        todo = np.arange(len(valid))
        if self.config.straight_first and len(valid):
            t_check = time.perf_counter()
            # (a straight segment between free ends that collides, as a rule collides in its middle)
            straight_free = self._paths_free([np.stack([qs[i], qg[i]]) for i in valid], middle_first=True)
            out.check_s += time.perf_counter() - t_check
            for k in np.nonzero(straight_free)[0]:
                i = valid[k]
                q_path = np.stack([qs[i], qg[i]])
                out.results[i] = PlanResult(success=True, path=q_path, length=self.scene.path_length(q_path),
                                            length_normalized=self.scene.path_length(np.stack([xs[k], xg[k]])),
                                            time_s=0.0, iterations=0, replanned=False, stage="straight")
            todo = np.nonzero(~straight_free)[0]
        if len(todo):
            early = self._early_verdicts(xs[todo], xg[todo])
            t_descent = time.perf_counter()
            paths, iters, conv, proven, stopped = self._descend_stopping(xs[todo], xg[todo],
                                                                         stop=early.stop if early else None)
            out.descent_s += time.perf_counter() - t_descent - (early.seconds.sum() if early else 0.0)
            check = np.nonzero(~stopped)[0]  # a descent stopped at a 'components' verdict fails, its path unchecked
            t_check = time.perf_counter()
            # the verdict alone, coarse to fine (a colliding path stops early; a certified join is not
            # checked twice); where the collisions lie is found only for the paths that the paper's
            # rounds replan (``AdaptiveReplanner``)
            ok = np.zeros(len(todo), dtype=bool)
            if len(check):
                ok[check] = self._paths_free([self.scene.from_normalized(paths[m]) for m in check],
                                             [proven[m] for m in check])
            out.check_s += time.perf_counter() - t_check
            for m, k in enumerate(todo):
                i = valid[k]
                # A descent that stalls still yields a path (its branches joined by a straight
                # segment); like any path it succeeds exactly when the exact check passes.
                success = bool(ok[m] and (conv[m] or self.config.accept_stalled))
                failure = Failure.NONE
                if not conv[m] and not success:
                    failure = Failure.STALLED
                elif not ok[m]:
                    failure = Failure.COLLIDES
                verdict, known, seconds = early.verdict_of(m) if early else (None, None, 0.0)
                if verdict is not None:
                    out.verdict_s[offset + int(i)] = seconds
                if not success and self.config.adaptive:
                    out.jobs.append(_Replan(index=offset + int(i), xs=xs[k], xg=xg[k], path=paths[m],
                                            iterations=int(iters[m]), converged=bool(conv[m]), failure=failure,
                                            verdict=verdict, attachments=known))
                    continue
                out.results[i] = self._result(paths[m], success, failure, failure.value, "descent" if success else "",
                                              int(iters[m]), replanned=False)
        return out

    def _early_verdicts(self, xs: np.ndarray, xg: np.ndarray) -> "_EarlyVerdicts | None":
        """``_EarlyVerdicts`` of a first pass's descent (normalized ends), or None where the planner gives
        none (``PlannerConfig.verdict_after``)."""
        c = self.config
        if not (c.verdict_after and c.fast_fail and c.adaptive and self.router is not None and self._joins()):
            return None
        return _EarlyVerdicts(self._borrowed_replanner, xs, xg, c.verdict_min_component)

    def _replan_batches(self, jobs: list) -> list[list]:
        """A chunk's replanning jobs in batches of ``replan_batch``, each replanned on one thread (one at
        a time under ``adaptive_time_limit``: its clock is the query's own)."""
        size = 1 if self.config.adaptive_time_limit is not None else int(self.config.replan_batch)
        return [jobs[a:a + size] for a in range(0, len(jobs), size)]

    def _replan_steps(self, job: "_Replan", replanner: AdaptiveReplanner):
        """Adaptive replanning of one failed descent with ``replanner``, as a routine whose roadmap
        route's checks are requests (``lockstep``): its result."""
        if job.attachments is not None and replanner.router is not None:
            for cand in job.attachments:  # what the early verdict checked is not checked again
                replanner.router.remember(cand)
        detour, tier = yield from replanner.replan_steps(job.xs, job.xg, job.path, stalled=not job.converged,
                                                         verdict=job.verdict)
        path, success, stage, failure = job.path, False, "", job.failure
        reason = failure.value
        if detour is None and tier == DISCONNECTED:
            failure, reason = Failure.DISCONNECTED, Failure.DISCONNECTED.value
        elif detour is None:
            reason += "; adaptive replanning found no valid detour"
            if replanner.router is not None:
                reason += " (roadmap tier included)"
        elif isinstance(self.oracle, ExactOracle) or tier == "roadmap" or self.scene.check_path(
                self.scene.from_normalized(detour)).free:
            # the oracle accepted it; the final verdict is always the exact check
            path, success, reason, stage, failure = detour, True, "", tier, Failure.NONE
        else:
            reason += "; the exact check rejected the replanned path"
        return self._result(path, success, failure, reason, stage, job.iterations, replanned=True)

    def _replan_on_worker(self, batch: list) -> list[tuple[PlanResult, float]]:
        """The replanning of a batch of jobs side by side (``lockstep.run_lockstep``: their routes'
        checks share calls) with a replanner no other thread holds (``_borrowed_replanner``): per job its
        result and seconds (its own steps and its share of the shared calls)."""
        with self._borrowed_replanner() as replanner:
            results, seconds = run_lockstep(self.scene, [self._replan_steps(job, replanner) for job in batch])
        return list(zip(results, seconds.tolist()))

    @contextlib.contextmanager
    def _borrowed_replanner(self):
        """A replanner no other thread holds: the planner's own ``replanner`` when it is free (always,
        on one thread), else a copy with a roadmap router of its own (a router remembers what its
        routes checked). The copies are dropped when the planner's replanner, router or oracle is
        replaced."""
        if self._replanner_lock.acquire(blocking=False):
            try:
                yield self.replanner
            finally:
                self._replanner_lock.release()
            return
        key = (id(self.replanner), id(self.replanner.router), id(self.oracle))
        if key != self._spare_key:
            self._spare_key, self._spare_replanners = key, queue.SimpleQueue()
        spares = self._spare_replanners
        try:
            replanner = spares.get_nowait()
        except queue.Empty:
            replanner = self._copy_replanner()
        try:
            yield replanner
        finally:
            spares.put(replanner)

    def _copy_replanner(self) -> AdaptiveReplanner:
        primary = self.replanner
        router = primary.router
        if router is not None:
            router = RoadmapRouter(self.scene, router.roadmap, router.config)
        return AdaptiveReplanner(self.scene, primary.config, self.oracle, router, primary.descend, primary.travel_time)

    def _result(self, path: np.ndarray, success: bool, failure: Failure, reason: str, stage: str, iterations: int, *,
                replanned: bool) -> PlanResult:
        """A descent's (or its replanning's) ``PlanResult`` from its normalized path; times are set later."""
        q_path = self.scene.from_normalized(path)
        return PlanResult(success=success, path=q_path, length=self.scene.path_length(q_path),
                          length_normalized=self.scene.path_length(path), time_s=0.0, iterations=iterations,
                          replanned=replanned, reason=reason, stage=stage, failure=failure)


_ESCAPABLE = (Failure.DISCONNECTED, Failure.COLLIDES, Failure.STALLED)
"""Failures that the pocket escape tries again (not an end in collision)."""

_BLAS: dict = {"libraries": None, "users": 0, "saved": None}
_BLAS_LOCK = threading.Lock()


@contextlib.contextmanager
def _one_blas_thread():
    """A context in which BLAS (the descent's larger products) runs on one thread: several threads
    per worker would oversubscribe the cores, and a product split across threads may round
    differently. Counted, so that overlapping calls (several threads planning at once) keep the
    limit until the last one leaves and then restore each library's own setting. The libraries are
    found once (threadpoolctl's census); a limit then is a few direct calls (about 18 us a
    plan here, against 53 us through ``threadpoolctl.limit``)."""
    with _BLAS_LOCK:
        if _BLAS["libraries"] is None:
            import scipy.linalg.cython_blas  # noqa: F401 - numba's products call this BLAS: loaded before the census
            from threadpoolctl import ThreadpoolController

            _BLAS["libraries"] = list(ThreadpoolController().select(user_api="blas").lib_controllers)
        if _BLAS["users"] == 0:
            _BLAS["saved"] = [lib.get_num_threads() for lib in _BLAS["libraries"]]
            for lib, threads in zip(_BLAS["libraries"], _BLAS["saved"]):
                if threads != 1:
                    lib.set_num_threads(1)
        _BLAS["users"] += 1
    try:
        yield
    finally:
        with _BLAS_LOCK:
            _BLAS["users"] -= 1
            if _BLAS["users"] == 0:
                for lib, threads in zip(_BLAS["libraries"], _BLAS["saved"]):
                    if threads != 1:
                        lib.set_num_threads(threads)
                _BLAS["saved"] = None


@dataclass
class _Replan:
    """A failed descent waiting for replanning: query ``index`` of the batch (normalized ends), its path."""

    index: int
    xs: np.ndarray
    xg: np.ndarray
    path: np.ndarray
    iterations: int
    converged: bool
    failure: Failure
    verdict: str | None = None
    """The router's verdict where the descent asked it already (``_EarlyVerdicts``)."""
    attachments: tuple | None = None
    """What that verdict learned of the start's and the goal's attachments (``RoadmapRouter.remember``)."""


class _EarlyVerdicts:
    """The fast fail's verdicts of the rows a first pass's descent still runs at ``verdict_after``
    steps (``TimeFieldPlanner._descend_joining``'s ``stop``): each row's verdict, what it learned of
    the attachments, and its seconds."""

    def __init__(self, borrow: Callable, xs: np.ndarray, xg: np.ndarray, min_component: int):
        self.borrow, self.xs, self.xg, self.min_component = borrow, xs, xg, int(min_component)
        self.verdicts: dict[int, tuple] = {}
        self.seconds = np.zeros(len(xs))

    def stop(self, rows: np.ndarray) -> np.ndarray:
        """Which of ``rows`` reach only different components, from each end one of ``min_component``
        nodes or more (their descent stops); with a router borrowed for these verdicts alone. Only rows
        whose ends' nearest roadmap nodes lie in different components get a verdict here
        (``RoadmapRouter.nearest_apart``): for the others it is 'same' as a rule, and a verdict there would
        be spent on a descent that goes on, most of them to succeed."""
        out = np.zeros(len(rows), dtype=bool)
        with self.borrow() as replanner:
            router = replanner.router
            for m, r in enumerate(rows):
                t0 = time.perf_counter()
                xs, xg = self.xs[r], self.xg[r]
                if not router.nearest_apart(xs, xg):  # 'same' as a rule: no verdict now (the replanning's, if it fails)
                    self.seconds[r] = time.perf_counter() - t0
                    continue
                verdict = router.verdict(xs, xg)
                out[m] = (verdict == "components" and router.reaches(xs, self.min_component)
                          and router.reaches(xg, self.min_component))
                # copies: the router goes back to the planner's pool, and another thread may use it
                self.verdicts[int(r)] = (verdict, (router.known_attachments(xs), router.known_attachments(xg)))
                self.seconds[r] = time.perf_counter() - t0
        return out

    def verdict_of(self, row: int) -> tuple:
        """(verdict or None, attachments or None, seconds) of a row of the descent."""
        verdict, known = self.verdicts.get(int(row), (None, None))
        return verdict, known, float(self.seconds[row])


@dataclass
class _FirstPass:
    """``TimeFieldPlanner._first_pass`` of a batch or chunk: results settled (None: to replan), the
    replanning jobs, the seconds of descent and exact checks, and per query the seconds of an early
    verdict (``_EarlyVerdicts``; counted as its replanning)."""

    results: list
    jobs: list
    descent_s: float = 0.0
    check_s: float = 0.0
    verdict_s: dict = field(default_factory=dict)

    @staticmethod
    def merge(parts: list["_FirstPass"]) -> "_FirstPass":
        """The chunks of one batch, in order, as one pass (the seconds summed over the chunks)."""
        return _FirstPass(results=[r for p in parts for r in p.results], jobs=[job for p in parts for job in p.jobs],
                          descent_s=sum(p.descent_s for p in parts), check_s=sum(p.check_s for p in parts),
                          verdict_s={k: v for p in parts for k, v in p.verdict_s.items()})
