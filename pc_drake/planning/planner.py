"""PC-Planner's planner: bidirectional descent on the learned time field + adaptive replanning.

``TimeFieldPlanner.load(scene)`` loads the shipped model of a scene; ``plan`` and
``plan_many`` return ``PlanResult`` records. Every reported success has passed the
scene's exact Drake path check at the scene's ``path_resolution``; the collision oracle
used *inside* adaptive replanning is pluggable (exact Drake by default).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import torch

from pc_drake.data.roadmap import Roadmap, RoadmapError, default_roadmap_path, load_roadmap
from pc_drake.errors import ConfigurationError
from pc_drake.model.io import default_model_path, load_time_field
from pc_drake.planning.config import PlannerConfig
from pc_drake.planning.descent import bidirectional_descent
from pc_drake.planning.oracle import CollisionOracle, ExactOracle, first_collisions
from pc_drake.planning.result import STAGES, Failure, PlanResult
from pc_drake.planning.roadmap_route import RoadmapRouter, RouteConfig
from pc_drake.planning.seeding import query_rng

__all__ = ["PlannerConfig", "PlanResult", "Failure", "TimeFieldPlanner", "CollisionOracle", "ExactOracle", "STAGES"]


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

    def __init__(self, scene, model, config: PlannerConfig | None = None, *, oracle: CollisionOracle | None = None,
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
        self._numpy_field = None
        self._compiled_field = None
        if roadmap is not None and roadmap.scene_hash != scene.hash:
            raise RoadmapError(f"the roadmap was built for another scene or scene version (hash {roadmap.scene_hash} "
                               f"!= {scene.hash} of {scene.name!r})")
        self.router = (RoadmapRouter(scene, roadmap, RouteConfig(seed=self.config.seed))
                       if roadmap is not None and self.config.roadmap else None)

    def _use_numpy(self, rows: int) -> bool:
        from pc_drake.model.time_field import TimeField

        c = self.config
        if not isinstance(self.model, TimeField):  # a custom field: only its torch form is known
            if c.backend in ("numpy", "compiled"):
                raise ConfigurationError(f"backend {c.backend!r} needs a TimeField model")
            return False
        if c.backend in ("numpy", "compiled"):
            return True
        return c.backend == "auto" and self.device.type == "cpu" and rows <= c.numpy_max_batch

    @property
    def numpy_field(self):
        """The model as a ``fast_field.NumpyTimeField`` (built on first use)."""
        if self._numpy_field is None:
            from pc_drake.planning.fast_field import NumpyTimeField

            self._numpy_field = NumpyTimeField(self.model)
        return self._numpy_field

    @property
    def compiled_field(self):
        """The model as a ``compiled_field.CompiledTimeField``, or None without numba (or when the
        backend is 'numpy')."""
        if self._compiled_field is None and self.config.backend in ("auto", "compiled"):
            import pc_drake.planning.compiled_field as compiled_field  # numba loads only when needed

            if compiled_field.available():
                if not compiled_field.compiled_before():
                    import sys

                    print("pc_drake: compiling the planner's descent with numba (once on this machine, about 20 s; "
                          "cached for later runs)", file=sys.stderr, flush=True)
                self._compiled_field = compiled_field.CompiledTimeField(self.numpy_field)
            elif self.config.backend == "compiled":
                raise ConfigurationError("backend 'compiled' needs numba (pip install numba)")
        return self._compiled_field

    @classmethod
    def load(cls, scene, method: str = "pc", *, path: str | Path | None = None, config: PlannerConfig | None = None,
             device="cpu", oracle: CollisionOracle | None = None,
             roadmap: str | Path | Roadmap | None = None) -> "TimeFieldPlanner":
        """Load the shipped model ``models/<scene>/<method>.pt`` (or ``path``) for ``scene`` (name or Scene).

        The roadmap tier uses ``roadmap`` (a file or a ``Roadmap``), else ``roadmap.npz`` beside
        the model file when it exists; a roadmap file of another scene version
        raises ``RoadmapError``. ``config.roadmap=False`` loads none.
        """
        from pc_drake.scene import Scene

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
        return cls(scene, model, config, oracle=oracle, manifest=manifest, device=device,
                   roadmap=roadmap if wanted else None)

    # ------------------------------------------------------------ helpers
    def _tensor(self, x: np.ndarray) -> torch.Tensor:
        return torch.as_tensor(np.asarray(x, dtype=np.float32), device=self.device)

    def travel_time(self, xs: np.ndarray, xg: np.ndarray) -> np.ndarray:
        """T(s, g) for normalized ``(B, dof)`` arrays."""
        if self._use_numpy(len(xs)):
            return self.numpy_field.travel_time(np.asarray(xs, float), np.asarray(xg, float))
        with torch.no_grad():
            return self.model.travel_time(self._tensor(xs), self._tensor(xg)).cpu().numpy()

    def _paths_free(self, paths_q: list[np.ndarray]) -> np.ndarray:
        """The exact verdict on each path (radians), coarse to fine: a colliding one stops early."""
        return np.asarray(self.scene.paths_free(paths_q), dtype=bool)

    def _descend(self, xs: np.ndarray, xg: np.ndarray):
        c = self.config
        if self._use_numpy(len(xs)):
            from pc_drake.planning.fast_field import bidirectional_descent_numpy

            compiled = self.compiled_field
            if compiled is not None:
                res = compiled.descend(xs, xg, alpha=c.alpha, tol=c.tol, max_iters=c.max_iters, patience=c.patience)
            else:
                res = bidirectional_descent_numpy(self.numpy_field, xs, xg, alpha=c.alpha, tol=c.tol,
                                                  max_iters=c.max_iters, patience=c.patience)
            paths = []
            for b in range(len(xs)):
                p = res.path(b)
                p[0], p[-1] = xs[b], xg[b]
                paths.append(p)
            return paths, res.iterations, res.converged
        res = bidirectional_descent(self.model, self._tensor(xs), self._tensor(xg), alpha=c.alpha, tol=c.tol,
                                    max_iters=c.max_iters, patience=c.patience)
        paths = []
        for b in range(len(xs)):
            p = res.path(b).cpu().numpy().astype(float)
            p[0], p[-1] = xs[b], xg[b]  # exact endpoints (float32 round-off)
            paths.append(p)
        return paths, res.iterations.cpu().numpy(), res.converged.cpu().numpy()

    # --------------------------------------------------------------- API
    def plan(self, q_start, q_goal) -> PlanResult:
        """Plan one query (radians). Wrong length, NaN or outside the box raise ``ConfigurationError``."""
        qs = self.scene.validate_q(q_start, name="start")
        qg = self.scene.validate_q(q_goal, name="goal")
        if qs.ndim != 1 or qg.ndim != 1:
            raise ConfigurationError("plan() takes one start and one goal; use plan_many for batches")
        return self.plan_many(qs[None], qg[None])[0]

    def plan_many(self, q_starts, q_goals) -> list[PlanResult]:
        """Plan a batch of queries ``(B, dof)`` in one batched descent; times are amortized."""
        t0 = time.perf_counter()
        qs = np.atleast_2d(self.scene.validate_q(q_starts, name="start"))
        qg = np.atleast_2d(self.scene.validate_q(q_goals, name="goal"))
        if qs.shape != qg.shape:
            raise ConfigurationError(f"start and goal batches differ in shape: {qs.shape} vs {qg.shape}")
        n = len(qs)
        results: list[PlanResult | None] = [None] * n
        start_free = np.asarray(self.scene.is_free(qs), dtype=bool)
        goal_free = np.asarray(self.scene.is_free(qg), dtype=bool)
        valid = np.nonzero(start_free & goal_free)[0]
        for i in np.nonzero(~(start_free & goal_free))[0]:
            why = Failure.START_IN_COLLISION if not start_free[i] else Failure.GOAL_IN_COLLISION
            results[i] = PlanResult(success=False, path=np.zeros((0, self.scene.dof)), length=0.0, length_normalized=0.0,
                                    time_s=0.0, iterations=0, replanned=False, reason=why.value, failure=why)
        xs, xg = self.scene.to_normalized(qs[valid]), self.scene.to_normalized(qg[valid])
        descent_s = check_s = 0.0
        replan_s = np.zeros(n)
        todo = np.arange(len(valid))
        if self.config.straight_first and len(valid):
            t_check = time.perf_counter()
            straight_free = self._paths_free([np.stack([qs[i], qg[i]]) for i in valid])
            check_s += time.perf_counter() - t_check
            for k in np.nonzero(straight_free)[0]:
                i = valid[k]
                q_path = np.stack([qs[i], qg[i]])
                results[i] = PlanResult(success=True, path=q_path, length=self.scene.path_length(q_path),
                                        length_normalized=self.scene.path_length(np.stack([xs[k], xg[k]])),
                                        time_s=0.0, iterations=0, replanned=False, stage="straight")
            todo = np.nonzero(~straight_free)[0]
        if len(todo):
            t_descent = time.perf_counter()
            paths, iters, conv = self._descend(xs[todo], xg[todo])
            descent_s = time.perf_counter() - t_descent
            paths_q = [self.scene.from_normalized(p) for p in paths]
            t_check = time.perf_counter()
            ok, first, last = first_collisions(self.scene, paths_q)
            check_s += time.perf_counter() - t_check
            for m, k in enumerate(todo):
                i = valid[k]
                replanned = False
                # A descent that stalls still yields a path (its branches joined by a straight
                # segment); like any path it succeeds exactly when the exact check passes.
                path, success, reason = paths[m], bool(ok[m] and (conv[m] or self.config.accept_stalled)), ""
                stage = "descent" if success else ""
                failure = Failure.NONE
                if not conv[m] and not success:
                    failure = Failure.STALLED
                elif not ok[m]:
                    failure = Failure.COLLIDES
                reason = failure.value
                if not success and self.config.adaptive:
                    replanned = True
                    t_replan = time.perf_counter()
                    detour, tier = self._adaptive(xs[k], xg[k], path, int(first[m]), int(last[m]),
                                                  stalled=not conv[m])
                    replan_s[i] = time.perf_counter() - t_replan
                    if detour is None:
                        reason += "; adaptive replanning found no valid detour"
                        if self.router is not None:
                            reason += " (roadmap tier included)"
                    elif isinstance(self.oracle, ExactOracle) or tier == "roadmap" or self.scene.check_path(
                            self.scene.from_normalized(detour)).free:
                        # the oracle accepted it; the final verdict is always the exact check
                        path, success, reason, stage, failure = detour, True, "", tier, Failure.NONE
                    else:
                        reason += "; the exact check rejected the replanned path"
                q_path = self.scene.from_normalized(path)
                results[i] = PlanResult(success=success, path=q_path, length=self.scene.path_length(q_path),
                                        length_normalized=self.scene.path_length(path), time_s=0.0,
                                        iterations=int(iters[m]), replanned=replanned, reason=reason, stage=stage,
                                        failure=failure)
        elapsed = time.perf_counter() - t0
        for r, replan in zip(results, replan_s):
            r.time_s = elapsed / n
            r.descent_time_s = descent_s / n
            r.check_time_s = check_s / n
            r.replan_time_s = float(replan)
        return results  # type: ignore[return-value]

    # ---------------------------------------------------------- adaptive
    def _adaptive(self, xs: np.ndarray, xg: np.ndarray, path: np.ndarray, first: int,
                  last: int, stalled: bool = False) -> tuple[np.ndarray | None, str]:
        """Replanning for one failed path (normalized units): the paper's rounds, then the roadmap
        route (or, without a roadmap, the global round). Returns (detour or None, its ``STAGES`` name).

        ``first``/``last``: its first and last colliding segments from the exact check (-1 if free);
        ``stalled``: the descent stopped before its branches met.

        A collision-free waypoint next to the collision bounds the free prefix (start side)
        and the free suffix (goal side); around a random waypoint of those, candidates are
        drawn in a hypersphere (uniform random directions); s -> c and c -> g are planned
        in one batch; the valid candidate with the smallest T(s, c) + T(c, g) wins. The
        radius grows round by round until a valid detour is found.
        """
        c = self.config
        limit = c.adaptive_time_limit
        started = time.perf_counter()
        # seeded by the query, so that an answer never depends on the queries planned before it (nor
        # on the process or cluster worker); the global round has its own stream, so that the paper's
        # rounds draw the same candidates with or without it
        rng, global_rng = query_rng(c.seed, xs, xg), query_rng(c.seed, xs, xg, 1)

        def out_of_time() -> bool:
            return limit is not None and time.perf_counter() - started > limit

        routed = False  # the roadmap was asked (and had no verified route)
        first_tier = (stalled and c.roadmap_first) or c.roadmap_before_rounds
        if first_tier and self.router is not None and not out_of_time():
            detour, routed = self._route(xs, xg), True
            if detour is not None:
                return detour, "roadmap"
        if first < 0:  # free but the descent stalled: detour near the joining gap
            first = last = len(path) - 2
        # waypoints up to the colliding segment are free; after it, the segment's own end
        # point may be the colliding sample, so the free suffix starts one further
        prefix = path[: max(1, first + 1)]
        suffix = path[last + 2:] if last + 2 < len(path) else path[-1:]
        dof = len(xs)
        for count, radius in c.rounds:
            if out_of_time():
                return None, ""
            centres = []
            for _ in range(int(count)):
                side = prefix if (rng.random() < 0.5 or len(suffix) == 0) else suffix
                centres.append(side[rng.integers(len(side))])
            centres = np.asarray(centres)
            d = rng.normal(size=(len(centres), dof))
            d /= np.linalg.norm(d, axis=1, keepdims=True)
            cand = np.clip(centres + d * rng.random((len(centres), 1)) * radius, -0.5, 0.5)
            detour = self._through_candidates(xs, xg, cand[self.oracle.configs_free(cand)])
            if detour is not None:
                return detour, "adaptive"
        if out_of_time():
            return None, ""
        if self.router is not None and not routed:
            detour = self._route(xs, xg)
            if detour is not None:
                return detour, "roadmap"
        # the global round: without a roadmap, or as its backstop when the start or the goal found no
        # free attachment (not when the roadmap puts them in different components)
        backstop = self.router is None or self.router.last_failure == "attach"
        if c.global_candidates > 0 and backstop and not out_of_time():
            cand = global_rng.uniform(-0.5, 0.5, size=(int(c.global_candidates), dof))
            cand = cand[self.oracle.configs_free(cand)]
            if len(cand):
                cost = self._detour_cost(xs, xg, cand)
                best = np.argsort(cost)[: max(1, int(c.global_descents))]
                return self._through_candidates(xs, xg, cand[best], cost[best]), "global"
        return None, ""

    def _route(self, xs: np.ndarray, xg: np.ndarray) -> np.ndarray | None:
        """The roadmap route, only when the whole path passes the exact check (else None)."""
        detour = self.router.route(xs, xg)
        if detour is None or not self.scene.check_path(self.scene.from_normalized(detour)).free:
            return None
        return detour

    def _detour_cost(self, xs: np.ndarray, xg: np.ndarray, cand: np.ndarray) -> np.ndarray:
        """T(s, c) + T(c, g) for each candidate ``c``."""
        m = len(cand)
        return self.travel_time(xs[None].repeat(m, 0), cand) + self.travel_time(cand, xg[None].repeat(m, 0))

    def _through_candidates(self, xs: np.ndarray, xg: np.ndarray, cand: np.ndarray,
                            cost: np.ndarray | None = None) -> np.ndarray | None:
        """Plan s -> c and c -> g for free candidates ``cand`` in one batch; the valid detour
        through the candidate with the smallest T(s, c) + T(c, g) (``cost``, computed here if
        not given), or None."""
        m = len(cand)
        if m == 0:
            return None
        starts = np.concatenate([np.repeat(xs[None], m, 0), cand])
        goals = np.concatenate([cand, np.repeat(xg[None], m, 0)])
        legs, _, conv = self._descend(starts, goals)
        usable = (conv[:m] & conv[m:]) | self.config.accept_stalled
        if cost is None:
            cost = self._detour_cost(xs, xg, cand)
        # Check in order of cost and stop at the first valid one (the same choice as checking
        # all, with far fewer exact path checks).
        for j in np.argsort(np.where(usable, cost, np.inf)):
            if not usable[j]:
                break
            detour = np.concatenate([legs[j], legs[m + j][1:]])
            if self.oracle.paths_free([detour])[0]:
                return detour
        return None
