"""The planner's settings: one dataclass, defaults in one place, checked on construction."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from pc_drake.errors import ConfigurationError
from pc_drake.settings import (COUNT, NON_NEGATIVE, NON_NEGATIVE_INT, OPTIONAL_COUNT, OPTIONAL_NON_NEGATIVE,
                               OPTIONAL_NON_NEGATIVE_INT, POSITIVE, check, check_fields)

__all__ = ["PlannerConfig"]


@dataclass
class PlannerConfig:
    """Test-time planning settings (normalized units)."""

    alpha: float = 0.02
    """Descent step (each branch moves alpha * S per iteration)."""
    tol: float = 0.04
    """The branches meet when closer than this."""
    max_iters: int = 300
    """Iteration cap of one descent."""
    patience: int = 40
    """A descent whose gap stops shrinking for this many iterations is stuck and stops."""
    adaptive: bool = True
    """Adaptive replanning when the descent's path collides."""
    rounds: list = field(default_factory=lambda: [[5, 0.05], [10, 0.075], [15, 0.1], [20, 0.15], [30, 0.25]])
    """Adaptive rounds: [number of candidates, hypersphere radius]; the radius grows when no
    candidate gives a valid path (the paper's 5/10/15 at 0.05/0.075/0.1, then two larger)."""
    global_candidates: int = 512
    """Our addition to the paper's replanning, tried only when every round above failed: draw this
    many configurations uniformly over the whole box, keep the free ones with the smallest
    T(s, c) + T(c, g) and plan s -> c -> g through the ``global_descents`` best. The field ranks
    far detours that no hypersphere around the failed path reaches, which is what a descent
    stalled in a cluttered map needs (``benchmarks/replanning_variants.py``). 0: the paper's
    replanning alone."""
    global_descents: int = 32
    """Candidates of the global round that are actually descended (the best by travel time)."""
    global_backstop: bool = False
    """With a roadmap, also run the global round when the roadmap route failed because the start or
    the goal found no free straight attachment to its nearest nodes. Off: on the benchmarks' held-out
    pairs it rescued none of those queries and cost each of them about a second
    (``benchmarks/probes/global_backstop.py``). Without a roadmap the global round always runs."""
    adaptive_time_limit: float | None = None
    """Seconds of adaptive replanning per query after which the remaining rounds are skipped
    (None: all rounds). A query that no detour rescues spends every round: up to several
    seconds on the 6-DoF scenes (the p95 of ``pc`` in ``benchmarks/results/bench1000_*.md``);
    a time-critical caller sets this, at the price of some rescues found late."""
    seed: int = 0
    """Seed of the candidate sampling."""
    accept_stalled: bool = False
    """Also accept a descent that stalled before its branches met when the joining straight
    segment happens to be free (off by default: the paper counts only converged descents)."""
    backend: Literal["auto", "torch", "numpy", "compiled"] = "auto"
    """Descent arithmetic: 'torch', 'numpy' (``fast_field``: the same network with a hand-written
    backward pass, several times faster for a few rows on a CPU), 'compiled' (that descent compiled
    with numba, ``compiled_field``: faster again) or 'auto' (compiled, or numpy without numba, on a
    CPU for batches up to ``numpy_max_batch`` rows; torch otherwise)."""
    numpy_max_batch: int = 1024
    """'auto' descends up to this many rows on the CPU backends and more on torch: the compiled descent
    costs less per row than torch (on one or two threads) up to a thousand rows, and about the same at
    two thousand (``benchmarks/probes/descent_backends.py``)."""
    compiled_precision: Literal["float64", "float32"] = "float32"
    """The compiled backend's network arithmetic (the descent's states stay float64): 'float32' halves
    the weights' memory traffic (a descent step 36 µs against 70 on arm6) and its T agrees with
    float64's to 1e-5 relative (tested); every path is still decided by the exact check."""
    workers: int | None = None
    """Threads of one ``plan_many`` batch (None: ``torch.get_num_threads()``, the process's compute
    threads, at most the cores this process may use). The batch's descents and checks run in chunks
    of ``worker_chunk`` queries, then the failed queries' replanning in batches of ``replan_batch``, side by side; the
    compiled kernels and Drake's checks release the GIL (Drake's one at a time). Every query gets the
    same result with any number of workers (tested), except where a wall-clock limit decides
    (``adaptive_time_limit``, the pocket escape's ``pocket_escape_s``) or a lazily checked roadmap
    exhausts ``RouteConfig.lazy_rounds`` (each
    worker's router learns colliding edges on its own; the shipped roadmaps are fully checked). A
    custom torch field, a GPU or ``backend='torch'`` defaults to one worker (torch's own threads carry
    the batch there). Single queries (``plan``) run on the calling thread."""
    worker_chunk: int = 128
    """Queries per chunk of a batch's descent and checks, with any number of workers (so that a query's
    result does not depend on them: in float32, a batch's products round differently from a chunk's).
    Smaller chunks balance the threads better, larger ones batch the kernels better."""
    replan_batch: int = 8
    """Failed queries of a ``plan_many`` batch replanned side by side on one thread, their roadmap
    routes' shortcut checks sharing calls (``lockstep``); every query's answer is the one it gets
    alone (tested), only its cost changes (``lockstep``: 0-9 % of ``plan_many``'s time on the manipulators).
    1: one at a time, as under ``adaptive_time_limit`` (whose clock is each query's own)."""
    straight_joins: bool = True
    """With ``straight_first`` and certificates: every ``join_every`` descent steps, join the two
    branches by a straight segment as soon as the certificates prove it free (the descent's work is
    done once the branches see each other). Off, as ``straight_first``, for the field's own scores."""
    join_every: int = 8
    """Descent steps between two tries of ``straight_joins``."""
    compiled_joins: bool = True
    """With ``straight_joins`` on the compiled backend: the stretches of descent and their joins as one
    compiled loop (``compiled_joins``; the same result bit for bit, without the Python between the
    kernels). Off: the loop in Python, as a reference."""
    certificates: bool = True
    """Let the exact checks skip Drake for configurations that clearance certificates prove free
    (``pc_drake.scene.certify``: the robot's sphere cover against the environment's exact shapes);
    the verdicts are Drake's either way, only faster. A scene without certificates checks as before."""
    collision_proofs: bool = True
    """With ``certificates``: also skip Drake for configurations that a collision proof shows not free
    (``pc_drake.scene.collision_proof``: a point of the robot's shapes closer to an environment shape
    than the padding, or inside a shape of another robot body the checker tests it against); the
    verdicts are Drake's (on the boundary itself, within Drake's own 1e-10 m, the stricter one). The
    planner's checks use this on every thread it plans on (``Scene.check_settings``). The path checks
    ask first about each path's first sample that the certificates leave, as a rule a colliding one, where Drake's
    check of a colliding configuration costs 5-10x a proof (``benchmarks/latency.py``, row
    ``no proofs``; ``benchmarks/probes/collision_proofs.py``)."""
    roadmap: bool = True
    """Route through the scene's roadmap (``models/<scene>/roadmap.npz``, ``pc_drake.data.roadmap``)
    when the descent found no valid path (before the paper's rounds, ``route_after_rounds``;
    a stalled descent always at once, ``roadmap_first``): the start and goal are joined to
    nearby nodes, the cheapest route is shortened with free straight segments, and the exact check
    decides. With a roadmap loaded the global round runs only as its backstop (``global_backstop``);
    without one the global round runs after the rounds."""
    roadmap_first: bool = True
    """With a roadmap loaded, route a descent that stalled before its branches met through the
    roadmap at once, before the paper's rounds (which aim at paths that collide, not at dead ends).
    With ``route_after_rounds`` 0 (the default) every failed descent is routed first, so this matters
    only when that is not 0."""
    straight_first: bool = True
    """Try the straight segment from start to goal before the descent, and return it when the exact
    check passes (it is the shortest path there is; ``stage`` 'straight'). Off for the paper's
    planner and for ``pc_noadapt`` in the benchmark, whose scores are the field's own."""
    fast_fail: bool = True
    """With a roadmap loaded, give a failed descent up at once, before any round, when its start and
    goal reach only different components of the roadmap (all its edges counted) by free straight
    segments (``RoadmapRouter.verdict``; ``Failure.DISCONNECTED``). That is no proof that no path
    exists (the roadmap is sparse): on the benchmarks' 1,000 held-out pairs per scene the default
    planner solved none of those pairs with its rounds, and RRT-Connect solved 1-3 of them on four
    scenes of eleven (``benchmarks/results/roadmap_verdict.md``); without it each spends every round,
    up to a second or more. Off: the rounds try anyway."""
    verdict_after: int = 32
    """With ``fast_fail``, ``adaptive``, a roadmap loaded and the straight joins (``straight_first``,
    ``straight_joins``, certificates): at the end of the first stretch of ``join_every`` descent steps
    that reaches this many, the queries still descending whose ends' nearest roadmap nodes lie in
    different components (``RoadmapRouter.nearest_apart``, no check) get the fast fail's verdict, and
    those whose ends reach only different components, the largest reached from each end of at least
    ``verdict_min_component`` nodes, stop there and fail (``Failure.DISCONNECTED``: their replanning
    gives them up anyway; with ``accept_stalled`` too) instead of descending until ``patience`` or
    ``max_iters``. On the benchmarks' held-out pairs the pairs with that verdict made
    49-75 % of the descent's steps on the manipulators (105-185 steps each), and of those 1,000 pairs
    per scene the planner solved 2 with it on 12 scenes, at step 8 and step 112, the latter with an
    end that reaches only a component of 4 nodes (``benchmarks/probes/early_verdict.py``,
    ``benchmarks/results/early_verdict.md``). ``plan_many`` of those pairs on one worker: arm6 2.19 ->
    1.75 ms a query, ur5_dual 2.55 -> 2.25; on two, level on arm4 and ur5_dual, where a chunk's verdicts
    and the replanning take turns at the GIL (``benchmarks/probes/verdict_after.py``). 0: the verdict
    only in the replanning."""
    verdict_min_component: int = 32
    """The nodes of a component that each end must reach (its largest) for ``verdict_after`` to stop
    a descent: an end that reaches only a few nodes lies where the roadmap is thin, and a way out of
    there may exist that the roadmap lacks (the descent goes on; its replanning still fails fast)."""
    route_after_rounds: int | None = 0
    """With a roadmap loaded, route a descent whose path collides through the roadmap after this
    many of the ``rounds`` (the rest stay as the fallback); 0: before any round; None: after all of
    them. Before any, against after the first round: on 300 held-out pairs of each of the 15 planning
    scenes, one query at a time, the same SR, the successes' mean length 0.96-1.00x, the mean time a query
    0.69-1.00x and the p95 0.54-1.11x (``python benchmarks/replanning_variants.py SCENES --pairs 300
    --variants roadmap_after_one roadmap --out before_rounds``); in ``plan_many`` of 1,000 pairs
    0.75-1.04x the time a query (``benchmarks/results/route_first.md``). After the first, against after
    all five: the same SR on every
    scene measured, 1.3-1.8x less time a query in ``plan_many`` on the manipulators and 1.9-3.6x on the
    cluttered map, the bear and the drone (``benchmarks/probes/route_after_rounds.py``,
    ``benchmarks/results/route_after_rounds.md``)."""
    rounds_after_route: bool = False
    """With a roadmap loaded, run the paper's rounds that are left after the roadmap route has failed
    (with ``route_after_rounds`` 0: all of them). Off: with the route before the rounds, on the
    benchmarks' 1,000 held-out pairs of the 14 planning scenes the rounds rescued no query (stage
    ``adaptive``: none); they ran only where the route had failed, for 11 queries, 0.09-0.59 s each, and
    failed all (without them those fail in 0.02-0.07 s). RRT-Connect solved one of the 11, which the
    route's farthest attachment tier (``RouteConfig.attach_far``) now solves
    (``benchmarks/probes/attach_tiers.py``). The rounds before the route (``route_after_rounds`` > 0) of
    a descent whose path collides run either way; a stalled descent is routed before any round
    (``roadmap_first``), so it gets none after a failed route."""

    pocket_escape_s: float = 1.0
    """With a roadmap loaded: seconds (shared by the two ends) that a failed query may spend growing a
    tree (``pocket_escape``) out of a pocket of the free space where its start or goal reaches no
    roadmap component of ``verdict_min_component`` nodes, and planning again from the tree's end; the
    whole path passes the exact check; 0: off. A call of one query (``plan``) escapes; ``plan_many`` of
    more than one only with ``pocket_escape_batches``. On a generated cell's 48 task queries the escape
    solved all 48 against 44 (each way out found within 34 extension checks); on random pairs it
    left SR, median and p95 the same on seven scenes, but 2-3 % of ur5_dual's random pairs have an end in
    a pocket that is truly closed, which spends the budget and fails (``benchmarks/probes/pocket_escape.py``)."""
    pocket_escape_batches: bool = False
    """Escape in ``plan_many`` calls of more than one query too. Off: a batch of random pairs is where a
    closed pocket's budget costs most (2-3 % of ur5_dual's pairs, each up to ``pocket_escape_s / 2`` an end,
    against about 2 ms a query for the rest), and a batch is planned for its throughput."""
    pocket_escape_step: float = 0.05
    """Longest extension of the pocket escape's tree (normalized units)."""

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        """Raise ``ConfigurationError`` (one line) on a setting no planner can use."""
        check_fields(self, {"alpha": POSITIVE, "tol": POSITIVE, "max_iters": COUNT, "patience": COUNT,
                            "global_candidates": NON_NEGATIVE_INT, "global_descents": NON_NEGATIVE_INT,
                            "adaptive_time_limit": OPTIONAL_NON_NEGATIVE, "seed": NON_NEGATIVE_INT,
                            "numpy_max_batch": COUNT, "join_every": COUNT, "verdict_after": NON_NEGATIVE_INT,
                            "verdict_min_component": NON_NEGATIVE_INT, "pocket_escape_s": NON_NEGATIVE,
                            "pocket_escape_step": POSITIVE,
                            "workers": OPTIONAL_COUNT, "worker_chunk": COUNT, "replan_batch": COUNT,
                            "route_after_rounds": OPTIONAL_NON_NEGATIVE_INT}, "PlannerConfig.")
        try:
            rounds = [(int(check("", n, COUNT)), float(check("", r, POSITIVE))) for n, r in self.rounds]
        except (TypeError, ValueError):
            rounds = None
        if rounds is None:
            raise ConfigurationError(f"PlannerConfig.rounds must be [candidates >= 1, radius > 0] pairs, got {self.rounds!r}")
        if self.compiled_precision not in ("float64", "float32"):
            raise ConfigurationError("PlannerConfig.compiled_precision must be 'float64' or 'float32', "
                                     f"got {self.compiled_precision!r}")
        if self.backend not in ("auto", "torch", "numpy", "compiled"):
            raise ConfigurationError("PlannerConfig.backend must be 'auto', 'torch', 'numpy' or 'compiled', "
                                     f"got {self.backend!r}")

    @classmethod
    def paper(cls, **overrides) -> "PlannerConfig":
        """The paper's planner: descent, then its three adaptive rounds (5/10/15 candidates at
        radius 0.05/0.075/0.1), nothing else."""
        return cls(**{"rounds": [[5, 0.05], [10, 0.075], [15, 0.1]], "global_candidates": 0, "roadmap": False,
                      "straight_first": False, "pocket_escape_s": 0.0, **overrides})

    @classmethod
    def before_fast_path(cls, **overrides) -> "PlannerConfig":
        """The default planner without the straight segment first, with the NumPy descent, without
        certificates, without the fast fail and the pocket escape, with the global backstop and with the
        route after every round, replanning one query at a time (the planner as it was before them: the
        latency benchmark measures it beside the default)."""
        return cls(**{"straight_first": False, "backend": "numpy", "certificates": False, "fast_fail": False,
                      "pocket_escape_s": 0.0,
                      "global_backstop": True, "route_after_rounds": None, "rounds_after_route": True, "replan_batch": 1,
                      **overrides})
