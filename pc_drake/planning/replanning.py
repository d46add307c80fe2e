"""Adaptive replanning: what the planner does when a descent fails.

Tiers, in order (``PlannerConfig``): a query whose start and goal reach only different roadmap
components is given up (``fast_fail``); a descent that stalled goes to the roadmap route first
(``roadmap_first``), and so by default does one whose path collides (``route_after_rounds`` 0), and
a query whose route failed gets no round (``rounds_after_route`` off; only the global backstop, where
asked for); otherwise the paper's
rounds of hypersphere candidates around the collision, each candidate joined by two descents, with the
route through the scene's roadmap (``roadmap_route.RoadmapRouter``) after the first
``route_after_rounds`` of them where that is not 0, or without a roadmap the global round after
them all (uniform candidates ranked by T(s, c) + T(c, g); with one only if ``global_backstop``). A
detour is returned only when the replanner's collision oracle passes it; the planner then applies the
exact check to whatever an approximate oracle accepted.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING, Callable

import numpy as np

from pc_drake.planning.config import PlannerConfig
from pc_drake.planning.lockstep import Check, Steps, run
from pc_drake.planning.oracle import CollisionOracle, first_collisions
from pc_drake.planning.roadmap_route import RoadmapRouter
from pc_drake.planning.seeding import query_rng

if TYPE_CHECKING:
    from pc_drake.scene.scene import Scene

__all__ = ["AdaptiveReplanner", "DISCONNECTED"]

DISCONNECTED = "disconnected"
"""``replan``'s tier when ``PlannerConfig.fast_fail`` gave the query up (no detour)."""

Descend = Callable[[np.ndarray, np.ndarray], tuple[list, np.ndarray, np.ndarray, list]]
TravelTime = Callable[[np.ndarray, np.ndarray], np.ndarray]


class AdaptiveReplanner:
    """Replans one failed query (normalized units) with the planner's descent and field.

    Args:
        scene: the ``Scene`` (its exact check verifies roadmap routes).
        config: the planner's ``PlannerConfig``.
        oracle: the collision oracle for candidates and detours.
        router: the roadmap tier (None: no roadmap; the global round takes its place).
        descend: batched descent ``(xs, xg) -> (paths, iterations, converged, proved segment per path)``.
        travel_time: the field's T for ``(B, dof)`` rows.
    """

    def __init__(self, scene: Scene, config: PlannerConfig, oracle: CollisionOracle, router: RoadmapRouter | None,
                 descend: Descend, travel_time: TravelTime):
        self.scene, self.config, self.oracle, self.router = scene, config, oracle, router
        self.descend, self.travel_time = descend, travel_time

    def replan(self, xs: np.ndarray, xg: np.ndarray, path: np.ndarray, first: int | None = None,
               last: int | None = None, stalled: bool = False,
               verdict: str | None = None) -> tuple[np.ndarray | None, str]:
        """Replanning for one failed path (normalized units): the roadmap route after the first
        ``route_after_rounds`` of the paper's rounds (0, the default: before any; a stalled descent with
        ``roadmap_first``: before any), the rounds left after a failed route only with
        ``rounds_after_route``; without a roadmap the rounds, then the global round. Returns (detour or
        None, its ``STAGES`` name).

        ``first``/``last``: its first and last colliding segments from the exact check (-1 if free;
        None: found here by the exact check, only if the rounds run);
        ``stalled``: the descent stopped before its branches met. With ``fast_fail``, a query whose
        ends reach only different roadmap components returns (None, ``DISCONNECTED``) at once;
        ``verdict``: the router's ``verdict`` of this query where the caller has it already.

        A collision-free waypoint next to the collision bounds the free prefix (start side)
        and the free suffix (goal side); around a random waypoint of those, candidates are
        drawn in a hypersphere (uniform random directions); s -> c and c -> g are planned
        in one batch; the valid candidate with the smallest T(s, c) + T(c, g) wins. The
        radius grows round by round until a valid detour is found.
        """
        return run(self.scene, self.replan_steps(xs, xg, path, first, last, stalled, verdict))

    def replan_steps(self, xs: np.ndarray, xg: np.ndarray, path: np.ndarray, first: int | None = None,
                     last: int | None = None, stalled: bool = False, verdict: str | None = None) -> Steps:
        """``replan`` as a routine whose roadmap route's exact checks are requests (``lockstep``: the
        routes of several queries share their calls); the rest is checked here."""
        c = self.config
        limit = c.adaptive_time_limit
        started = time.perf_counter()
        # seeded by the query, so that an answer never depends on the queries planned before it (nor
        # on the process or cluster worker); the global round has its own stream, so that the paper's
        # rounds draw the same candidates with or without it
        rng, global_rng = query_rng(c.seed, xs, xg), query_rng(c.seed, xs, xg, 1)

        def out_of_time() -> bool:
            return limit is not None and time.perf_counter() - started > limit

        if c.fast_fail and self.router is not None and (verdict or self.router.verdict(xs, xg)) == "components":
            return None, DISCONNECTED
        routed = False  # the roadmap was asked (and had no verified route)
        first_tier = (stalled and c.roadmap_first) or c.route_after_rounds == 0  # before the collisions are located
        if first_tier and self.router is not None and not out_of_time():
            (detour, failure), routed = (yield from self._route_steps(xs, xg)), True
            if detour is not None:
                return detour, "roadmap"
            if not c.rounds_after_route:
                return self._backstop(xs, xg, global_rng, out_of_time, failure)
        if first is None or last is None:
            _, head, tail = first_collisions(self.scene, [self.scene.from_normalized(path)])
            first, last = int(head[0]), int(tail[0])
        if first < 0:  # free but the descent stalled: detour near the joining gap
            first = last = len(path) - 2
        # waypoints up to the colliding segment are free; after it, the segment's own end
        # point may be the colliding sample, so the free suffix starts one further
        prefix = path[: max(1, first + 1)]
        suffix = path[last + 2:] if last + 2 < len(path) else path[-1:]
        dof = len(xs)
        for i, (count, radius) in enumerate(c.rounds):
            if out_of_time():
                return None, ""
            if i == c.route_after_rounds and self.router is not None and not routed:
                (detour, failure), routed = (yield from self._route_steps(xs, xg)), True
                if detour is not None:
                    return detour, "roadmap"
                if not c.rounds_after_route:
                    return self._backstop(xs, xg, global_rng, out_of_time, failure)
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
        failure = ""
        if self.router is not None and not routed:
            detour, failure = yield from self._route_steps(xs, xg)
            if detour is not None:
                return detour, "roadmap"
        return self._backstop(xs, xg, global_rng, out_of_time, failure)

    def _backstop(self, xs: np.ndarray, xg: np.ndarray, global_rng: np.random.Generator,
                  out_of_time: Callable[[], bool], failure: str = "") -> tuple[np.ndarray | None, str]:
        """The global round: without a roadmap, or (``global_backstop``) as its backstop when the start
        or the goal found no free attachment (the route's ``failure`` 'attach'; not when the roadmap puts
        them in different components)."""
        c = self.config
        backstop = self.router is None or (c.global_backstop and failure == "attach")
        if c.global_candidates > 0 and backstop and not out_of_time():
            cand = global_rng.uniform(-0.5, 0.5, size=(int(c.global_candidates), len(xs)))
            cand = cand[self.oracle.configs_free(cand)]
            if len(cand):
                cost = self._detour_cost(xs, xg, cand)
                best = np.argsort(cost)[: max(1, int(c.global_descents))]
                return self._through_candidates(xs, xg, cand[best], cost[best]), "global"
        return None, ""

    def _route_steps(self, xs: np.ndarray, xg: np.ndarray) -> Steps:
        """The roadmap route, only when the whole path passes the exact check (else None), and why the
        router found none (``RoadmapRouter.last_failure``, read as its route returns)."""
        detour = yield from self.router.route_steps(xs, xg)
        failure = self.router.last_failure
        # the fast exact check (certificates walked along the path; the dense check's verdict)
        if detour is None or not (yield Check([self.scene.from_normalized(detour)]))[0]:
            return None, failure
        return detour, failure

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
        legs, _, conv, _ = self.descend(starts, goals)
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
