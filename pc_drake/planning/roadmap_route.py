"""Route a query through the scene's roadmap when the descent dead-ends.

The start and the goal are joined to their nearest roadmap nodes by straight segments that pass
the exact check; the cheapest route (travel time) runs over the roadmap's verified edges; the
route is then shortened greedily: from each waypoint, the farthest later waypoint whose straight
segment is free (checked coarse to fine, exactly) is the next one. Every segment of the result
has passed the exact Drake check at ``path_resolution``; the planner checks the whole path once
more before it reports success.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from pc_drake.data.roadmap import Roadmap
from pc_drake.planning.graph_search import cheapest_route, edge_cost_scale
from pc_drake.planning.lockstep import Check, Steps, run
from pc_drake.planning.seeding import query_rng
from pc_drake.planning.shortcut import partial_shortcut_steps
from pc_drake.settings import COUNT, NON_NEGATIVE, NON_NEGATIVE_INT, OPTIONAL_COUNT, check_fields

if TYPE_CHECKING:
    from pc_drake.scene.scene import Scene

__all__ = ["RoadmapRouter", "RouteConfig"]


@dataclass
class RouteConfig:
    """How a query is joined to the roadmap and how its route is shortened."""

    attach: int = 16
    """Nearest nodes tried as attachments of the start and of the goal."""
    attach_wide: int = 64
    """Tried next when none of the nearest ``attach`` is reachable by a free segment."""
    attach_far: int = 256
    """Tried last when none of the nearest ``attach_wide`` is: an end in a pocket of the free space
    (on the benchmarks' held-out pairs, the one pair of 11 such that RRT-Connect solved, which no
    tier before it reached; ``benchmarks/probes/attach_tiers.py``)."""
    shortcut: bool = True
    """Shorten the route greedily with free straight segments."""
    partial_shortcuts: int = 24
    """Then at most this many random partial shortcuts (a point on one segment to a point on a later one,
    kept when free and shorter), as OMPL's path simplifier does."""
    partial_min_gain: float = 0.002
    """A partial shortcut that could save less than this fraction of the route's length is not
    checked (``benchmarks/probes/partial_shortcuts.py``)."""
    partial_patience: int | None = 6
    """The partial shortcuts stop after this many attempts in a row that shortened nothing (OMPL's
    ``maxEmptySteps``; None: all ``partial_shortcuts`` attempts; ``benchmarks/probes/partial_shortcuts.py``)."""
    seed: int = 0
    """Seed of the partial shortcuts."""
    lazy_rounds: int = 32
    """A route over edges the roadmap has not checked yet checks them; when some collide they are
    dropped and the route is searched again, at most this many times per query."""

    def __post_init__(self) -> None:
        check_fields(self, {"attach": COUNT, "attach_wide": COUNT, "attach_far": COUNT, "partial_shortcuts": NON_NEGATIVE_INT,
                            "partial_min_gain": NON_NEGATIVE, "partial_patience": OPTIONAL_COUNT, "seed": NON_NEGATIVE_INT,
                            "lazy_rounds": COUNT}, "RouteConfig.")


_TIERS = (0, 1, 2)
"""The attachment tiers (``RoadmapRouter._tier``)."""
_REMEMBERED = 8
"""Points whose attachments a router remembers (``verdict`` and ``route`` of one query share them)."""


@dataclass
class _Candidates:
    """One point's attachment candidates: roadmap nodes in order of distance, and each segment's
    verdict once checked (-1 not yet, 0 collides, 1 free)."""

    x: np.ndarray
    idx: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    dist: np.ndarray = field(default_factory=lambda: np.zeros(0))
    free: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int8))


class RoadmapRouter:
    """Plans over a ``Roadmap`` for a scene (normalized coordinates in, normalized path out).

    Args:
        scene: the ``Scene`` the roadmap was built for.
        roadmap: its ``Roadmap``.
        config: ``RouteConfig``.
    """

    def __init__(self, scene: Scene, roadmap: Roadmap, config: RouteConfig | None = None):
        self.scene, self.roadmap = scene, roadmap
        self.config = config or RouteConfig()
        self._n = len(roadmap)
        self._checked = roadmap.checked.copy()  # edges found free (at build time or by an earlier route)
        self._alive = np.ones(len(roadmap.edges), dtype=bool)  # edges not found in collision
        self._keys = roadmap.edges[:, 0] * self._n + roadmap.edges[:, 1]
        self._key_order = np.argsort(self._keys)
        self._graph_from_alive()
        self._component_sizes = np.bincount(roadmap.component, minlength=1)
        self._attached: dict[bytes, _Candidates] = {}
        self._segments: dict[tuple[int, int], bool] = {}
        """The exact verdicts of straight node-to-node segments that ``shorten`` asked (deterministic
        functions of the two nodes: routes through the same nodes share them)."""
        self.lazy_checks = 0
        """Unchecked edges this router has checked so far (and how many of them collided: ``lazy_blocked``)."""
        self.lazy_blocked = 0
        self.last_failure = ""
        """Why the last ``route`` returned None: 'attach' (no free segment from the start or the goal
        to the roadmap), 'components' (they reach different components), 'lazy' (every route tried
        ran into edges that collide), '' (it found a route)."""

    def _graph_from_alive(self) -> None:
        rm, alive = self.roadmap, self._alive
        e, c = rm.edges[alive], rm.cost[alive]
        rows, cols, vals = np.r_[e[:, 0], e[:, 1]], np.r_[e[:, 1], e[:, 0]], np.r_[c, c]
        # both directions of every live edge, built once per change of the live edges
        self._graph = coo_matrix((vals, (rows, cols)), shape=(self._n, self._n)).tocsr()
        self._graph.sort_indices()
        g = self._graph
        # the route search's arrays in its own index type (scipy's are int32: no copy per route)
        self._csr = (g.indptr.astype(np.int64), g.indices.astype(np.int64), g.data)
        self._cost_scale = edge_cost_scale(*self._csr, rm.x)  # the route search's estimate
        if alive.all():
            self.component = rm.component
        else:
            self.component = connected_components(self._graph, directed=False)[1]

    def _route_chain(self, ns: np.ndarray, cs: np.ndarray, ng: np.ndarray, cg: np.ndarray) -> list[int] | None:
        """The roadmap nodes of the cheapest route from the start (joined to nodes ``ns`` at costs
        ``cs``) to the goal (joined to ``ng`` at ``cg``) over the live edges, or None
        (``graph_search.cheapest_route``: A* guided by the straight-line distance to the goal's
        attachments, which no edge beats per unit of length)."""
        chain, total = cheapest_route(*self._csr, ns, cs, ng, cg, self.roadmap.x, self._cost_scale)
        if not np.isfinite(total):
            return None
        return chain.tolist()

    def _edge_ids(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        keys = np.minimum(a, b) * self._n + np.maximum(a, b)
        return self._key_order[np.searchsorted(self._keys, keys, sorter=self._key_order)]

    def _check_route_edges(self, chain: list[int]) -> bool:
        """Check the route's edges that were never checked; False (and those edges dropped) when
        some collide."""
        if len(chain) < 2:
            return True
        ids = self._edge_ids(np.asarray(chain[:-1]), np.asarray(chain[1:]))
        todo = np.unique(ids[~self._checked[ids]])
        if len(todo) == 0:
            return True
        rm = self.roadmap
        free = self.scene.paths_free([rm.q[rm.edges[k]] for k in todo])
        self.lazy_checks += len(todo)
        self.lazy_blocked += int((~free).sum())
        self._checked[todo[free]] = True
        if free.all():
            return True
        self._alive[todo[~free]] = False
        self._graph_from_alive()
        return False

    def _candidates(self, x: np.ndarray) -> _Candidates:
        """The attachment candidates of ``x`` and what is known of their segments (remembered for the
        last few points: ``verdict`` and ``route`` of one query share them)."""
        key = np.asarray(x, float).tobytes()
        cand = self._attached.get(key)
        if cand is None:
            cand = _Candidates(np.array(x, float))  # a copy: the caller's array may change
            self._remember(key, cand)
        return cand

    def _remember(self, key: bytes, cand: _Candidates) -> None:
        if key not in self._attached:
            while len(self._attached) >= _REMEMBERED:
                self._attached.pop(next(iter(self._attached)), None)
        self._attached[key] = cand

    def known_attachments(self, x: np.ndarray) -> _Candidates | None:
        """A copy of what this router knows of the attachments of ``x`` (its candidates and their
        verdicts), or None: for another router of the same roadmap to ``remember`` (a copy: this
        router goes on with its own, maybe on another thread)."""
        cand = self._attached.get(np.asarray(x, float).tobytes())
        if cand is None:
            return None
        return _Candidates(cand.x.copy(), cand.idx.copy(), cand.dist.copy(), cand.free.copy())

    def remember(self, cand: _Candidates | None) -> None:
        """Take another router's ``known_attachments`` (of the same roadmap and scene: the verdicts are
        exact functions of the segments; the object becomes this router's), so that a route after a
        verdict there checks none of them again."""
        if cand is not None:
            self._remember(cand.x.tobytes(), cand)

    def _tier_sizes(self) -> list[int]:
        """How many nearest nodes each tier reaches: ``attach``, ``attach_wide``, ``attach_far`` (each at
        least the one before, at most the roadmap)."""
        c, n = self.config, len(self.roadmap)
        sizes = [min(int(c.attach), n)]
        for k in (c.attach_wide, c.attach_far):
            sizes.append(max(sizes[-1], min(int(k), n)))
        return sizes

    def _tier(self, cand: _Candidates, tier: int) -> np.ndarray:
        """Positions in ``cand`` of the nodes of a tier: 0 the nearest ``attach``, 1 the rest of the
        nearest ``attach_wide`` (tried only when no node of tier 0 is reachable), 2 the rest of the
        nearest ``attach_far`` (only when none of tier 1 is)."""
        rm = self.roadmap
        sizes = self._tier_sizes()
        if len(cand.idx) < sizes[tier]:
            dist, idx = rm.tree.query(cand.x, k=sizes[tier])
            idx, dist = np.atleast_1d(idx)[len(cand.idx):], np.atleast_1d(dist)[len(cand.idx):]  # the nearer ones are known
            cand.idx, cand.dist = np.r_[cand.idx, idx].astype(np.int64), np.r_[cand.dist, dist]
            cand.free = np.r_[cand.free, np.full(len(idx), -1, dtype=np.int8)]
        low = 0 if tier == 0 else sizes[tier - 1]
        return np.arange(low, max(low, sizes[tier]))

    def _check_candidates(self, cand: _Candidates, pos: np.ndarray) -> None:
        """Exact checks of the straight segments from ``cand.x`` to the nodes at ``pos`` whose verdict
        is not known yet, coarse to fine with the certificates (a colliding segment stops at its first
        colliding sample; a collision proof at each segment's middle first)."""
        pos = pos[cand.free[pos] < 0]
        if len(pos):
            rm, q = self.roadmap, self.scene.from_normalized(cand.x)
            cand.free[pos] = self.scene.paths_free([np.stack([q, rm.q[i]]) for i in cand.idx[pos]], middle_first=True)

    def _attachments(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Roadmap nodes joined to ``x`` by a free straight segment (among the nearest ``attach``, or
        when none of those is, among the nearest ``attach_wide``, then ``attach_far``), and the segments' travel times at
        the nodes' speeds (the query's own clearance is not computed)."""
        cand = self._candidates(x)
        for tier in _TIERS:
            pos = self._tier(cand, tier)
            self._check_candidates(cand, pos)
            pos = pos[cand.free[pos] == 1]
            if len(pos):
                return self._attachment_costs(cand, pos)
        return np.zeros(0, dtype=np.int64), np.zeros(0)

    def _reached_components(self, x: np.ndarray) -> set[int]:
        """The roadmap components (all its edges counted) that the attachments of ``x`` reach, i.e.
        ``component[_attachments(x)[0]]``, found with fewer checks: per component, its candidates in
        order of distance until one is free (a free segment costs every sample, a colliding one
        stops at its first collision), the components side by side in one batch."""
        cand, comp = self._candidates(x), self.roadmap.component
        for tier in _TIERS:
            pos = self._tier(cand, tier)
            while True:
                c = comp[cand.idx[pos]]
                reached = set(c[cand.free[pos] == 1].tolist())
                unknown = pos[(cand.free[pos] < 0) & ~np.isin(c, list(reached))]
                if len(unknown) == 0:
                    break
                # the nearest unknown candidate of each component not reached yet
                _, first = np.unique(comp[cand.idx[unknown]], return_index=True)
                self._check_candidates(cand, unknown[first])
            if reached:
                return reached
        return set()

    def reach(self, x: np.ndarray) -> int:
        """Nodes of the largest roadmap component that the attachments of ``x`` reach (0: none): every
        component among its tier's candidates settled (``_reached_components``)."""
        reached = self._reached_components(np.asarray(x, float))
        return int(self._component_sizes[list(reached)].max()) if reached else 0

    def reaches(self, x: np.ndarray, nodes: int) -> bool:
        """Whether the attachments of ``x`` reach a component of ``nodes`` nodes or more (``reach(x) >=
        nodes``), found with fewer checks: a free candidate of such a component known already, else
        the candidates of those components alone, each one's nearest unknown first."""
        cand = self._candidates(np.asarray(x, float))
        tier = self._free_tier(cand)
        if tier is None:
            return False
        pos = self._tier(cand, tier)
        big = pos[self._component_sizes[self.roadmap.component[cand.idx[pos]]] >= nodes]
        while True:
            if (cand.free[big] == 1).any():
                return True
            unknown = big[cand.free[big] < 0]
            if not len(unknown):
                return False
            self._check_nearest_per_component(cand, unknown)

    def nearest_apart(self, xs: np.ndarray, xg: np.ndarray) -> bool:
        """Whether the nearest roadmap nodes of ``xs`` and ``xg`` lie in different components, with no
        segment checked: a hint of ``verdict``. On 1,000 held-out pairs per scene (seed 54321) of arm4,
        arm6, ur5_single, ur5_dual and the piano, it held for 89-100 % of the pairs whose verdict is
        'components' and for 0-0.3 % of those whose verdict is 'same'
        (``benchmarks/probes/nearest_apart.py``, ``benchmarks/results/nearest_apart.md``)."""
        nearest = [self._nearest(np.asarray(x, float)) for x in (xs, xg)]
        return bool(self.roadmap.component[nearest[0]] != self.roadmap.component[nearest[1]])

    def _nearest(self, x: np.ndarray) -> int:
        """The roadmap node nearest ``x`` (its attachment candidates' first)."""
        cand = self._candidates(x)
        self._tier(cand, 0)  # (the candidates' nodes, nearest first)
        return int(cand.idx[0])

    def verdict(self, xs: np.ndarray, xg: np.ndarray) -> str:
        """What the attachments alone say of a query: 'same' (start and goal reach a common component
        by free straight segments), 'components' (only different ones) or 'attach' (one reaches no
        node). The components are the roadmap's (every edge, checked or not), so the verdict never
        depends on the queries before. 'components' is no proof that no path exists (the roadmap is
        sparse): on the benchmarks' held-out pairs RRT-Connect solved a few such pairs on four scenes of
        eleven, the default planner's rounds none (``benchmarks/roadmap_verdict.py``). The verdict is
        that of the attachments (``_attachments``), found with few of their checks: each side's tier
        from its nearest candidates, then only the candidates of components that both sides may still
        reach, the nearest of each first; 'same' as soon as one component is reached from both."""
        # the roadmap's own components (all its edges, unchecked ones included), not the live graph's:
        # edges found to collide by earlier queries must not change this query's verdict
        sides = (self._candidates(np.asarray(xs, float)), self._candidates(np.asarray(xg, float)))
        tiers = []
        for cand in sides:  # each side's tier: the first with a free candidate (nearest first)
            tier = self._free_tier(cand)
            if tier is None:
                return "attach"
            tiers.append(tier)
        comp = self.roadmap.component
        pos = [self._tier(cand, tier) for cand, tier in zip(sides, tiers)]
        while True:
            # components both sides may still reach (a candidate there not known to collide on each side)
            c = [comp[cand.idx[p]] for cand, p in zip(sides, pos)]
            reached = [set(ci[cand.free[p] == 1].tolist()) for ci, cand, p in zip(c, sides, pos)]
            if reached[0] & reached[1]:
                return "same"
            possible = set(c[0][sides[0].free[pos[0]] != 0].tolist()) & set(c[1][sides[1].free[pos[1]] != 0].tolist())
            asked = False
            for ci, cand, p, own in zip(c, sides, pos, reached):
                # per possible component this side has not reached: its nearest unknown candidate
                unknown = p[(cand.free[p] < 0) & np.isin(ci, list(possible - own))]
                if len(unknown):
                    self._check_nearest_per_component(cand, unknown)
                    asked = True
            if not asked:
                return "components"

    def _check_nearest_per_component(self, cand: _Candidates, pos: np.ndarray) -> None:
        """Check, of the candidates at ``pos`` (nearest first), the first of each roadmap component."""
        _, first = np.unique(self.roadmap.component[cand.idx[pos]], return_index=True)
        self._check_candidates(cand, pos[first])

    def _free_tier(self, cand: _Candidates) -> int | None:
        """The first tier of ``cand`` with a free candidate, or None: its candidates checked nearest
        first until one is free, one, then two, four, ... at a time (the nearest is free as a rule; an
        end in a pocket, whose candidates all collide, costs a few batches, not a call per candidate)."""
        for tier in _TIERS:
            pos = self._tier(cand, tier)
            if (cand.free[pos] == 1).any():
                return tier
            todo, batch = pos[cand.free[pos] < 0], 1
            while len(todo):
                self._check_candidates(cand, todo[:batch])
                if (cand.free[todo[:batch]] == 1).any():
                    return tier
                todo, batch = todo[batch:], 2 * batch
        return None

    def route(self, xs: np.ndarray, xg: np.ndarray) -> np.ndarray | None:
        """A free path ``(M, dof)`` (normalized) from ``xs`` to ``xg`` through the roadmap, or None.

        The attachments are checked lazily, as the unchecked edges are: the search runs over every
        candidate not known to collide (of the nearest ``attach``; of the nearest ``attach_wide``, then
        ``attach_far``, where all of those collide), and only the two segments the route uses are
        checked; where one collides, the rest of that tier is checked at once and the search runs
        again, and so where no route is found over a side's tier before any of its nodes is known to
        be free. The route is the one over the free attachments (``_attachments``), at a fraction of
        their checks; ``lazy_rounds`` bounds the searches that ran into colliding edges."""
        return run(self.scene, self.route_steps(xs, xg))

    def route_steps(self, xs: np.ndarray, xg: np.ndarray) -> Steps:
        """``route`` as a routine whose shortcuts' exact checks are requests (``lockstep``: several
        queries' routes share their calls); the attachments and the route's edges are checked here.
        ``last_failure`` is set when it returns, after its last request."""
        xs, xg = np.asarray(xs, float), np.asarray(xg, float)
        sides = (self._candidates(xs), self._candidates(xg))
        rm = self.roadmap
        searches = 0  # the searches whose route ran into unchecked edges that collide (``lazy_rounds``)
        while True:
            self.last_failure = "attach"
            opened = [self._open_attachments(cand) for cand in sides]
            if any(len(pos) == 0 for pos in opened):
                return None
            (ns, cs), (ng, cg) = [self._attachment_costs(cand, pos) for cand, pos in zip(sides, opened)]
            chain = None
            if set(self.component[ns].tolist()) & set(self.component[ng].tolist()):
                chain = self._route_chain(ns, cs, ng, cg)
            if chain is None:
                # no route over the attachments not known to collide: final once each side's tier holds
                # a node known to be free (then it is the tier of the free attachments); else that
                # side's tier is checked and the search runs again
                open_sides = [(cand, pos) for cand, pos in zip(sides, opened) if not (cand.free[pos] == 1).any()]
                if not open_sides:
                    self.last_failure = "components"
                    return None  # start and goal reach different components: no route exists here
                for cand, pos in open_sides:
                    self._check_candidates(cand, pos)
                continue
            if not self._attachments_free(sides, (chain[0], chain[-1])):
                continue  # (each such pass checks a candidate more: bounded by the tiers)
            if self._check_route_edges(chain):
                break
            searches += 1
            if searches >= max(1, int(self.config.lazy_rounds)):
                self.last_failure = "lazy"
                return None
        path = np.concatenate([xs[None], rm.x[chain], xg[None]])
        if self.config.shortcut:
            path = yield from self.shorten_steps(path, np.r_[-1, chain, -1])
        # seeded by the query itself: its shortcuts do not depend on the queries routed before it
        path = yield from self.partial_shortcut_steps(path, self.config.partial_shortcuts,
                                                      query_rng(self.config.seed, xs, xg))
        self.last_failure = ""  # (after the requests: other routines on this router may have set it meanwhile)
        return path

    def _open_attachments(self, cand: _Candidates) -> np.ndarray:
        """Positions in ``cand`` of the attachments a route may use: the nodes of tier 0 not known to
        collide, or where all of them collide, those of the next tier (``_tier``); none checked here."""
        for tier in _TIERS:
            pos = self._tier(cand, tier)
            pos = pos[cand.free[pos] != 0]
            if len(pos):
                return pos
        return np.zeros(0, dtype=np.int64)

    def _attachment_costs(self, cand: _Candidates, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The nodes at ``pos`` and their segments' travel times at the nodes' speeds."""
        nodes = cand.idx[pos]
        return nodes, np.maximum(cand.dist[pos], 1e-9) / self.roadmap.speed[nodes]

    def _attachments_free(self, sides: tuple[_Candidates, _Candidates], nodes: tuple[int, int]) -> bool:
        """Whether the route's attachments (start to ``nodes[0]``, ``nodes[1]`` to goal) are free, each
        checked if not known; where one collides, the rest of its tier is checked too (the next search
        then sees every free attachment of that side)."""
        free = True
        for cand, node in zip(sides, nodes):
            p = np.nonzero(cand.idx == node)[0][:1]
            self._check_candidates(cand, p)
            if cand.free[p[0]] == 0:
                free = False
                tier = int(np.searchsorted(self._tier_sizes(), p[0], side="right"))
                self._check_candidates(cand, self._tier(cand, tier))
        return free

    def shorten(self, path: np.ndarray, nodes: np.ndarray | None = None) -> np.ndarray:
        """Greedy shortcutting of a free path: from each kept waypoint, jump to the farthest later
        waypoint whose straight segment passes the exact check (checked coarse to fine, each segment's
        middle first). ``nodes``: per waypoint its roadmap node or -1; the verdicts of node-to-node
        segments are remembered for later routes (``_segments``)."""
        return run(self.scene, self.shorten_steps(path, nodes))

    def shorten_steps(self, path: np.ndarray, nodes: np.ndarray | None = None) -> Steps:
        """``shorten`` as a routine (``lockstep``)."""
        scene = self.scene
        q = scene.from_normalized(path)
        nodes = np.full(len(path), -1) if nodes is None else np.asarray(nodes)
        keep, i, last = [0], 0, len(path) - 1
        while i < last:
            j = i + 1  # free: every route edge was checked
            targets = np.arange(last, i + 1, -1)  # farthest first, a few at a time
            for a in range(0, len(targets), 4):
                chunk = targets[a:a + 4]
                free = yield from self._segments_free(q, nodes, i, chunk)
                if free.any():
                    j = int(chunk[np.argmax(free)])
                    break
            keep.append(j)
            i = j
        return path[keep]

    def _segments_free(self, q: np.ndarray, nodes: np.ndarray, i: int, targets: np.ndarray) -> Steps:
        """The exact verdicts of the straight segments from waypoint ``i`` to each of ``targets``
        (``shorten``), those between two roadmap nodes from ``_segments`` where asked before."""
        free = np.zeros(len(targets), dtype=bool)
        ask = []  # (position in targets, key or None)
        for m, t in enumerate(targets):
            key = (int(nodes[i]), int(nodes[t])) if nodes[i] >= 0 and nodes[t] >= 0 else None
            known = self._segments.get(key) if key is not None else None
            if known is None:
                ask.append((m, key))
            else:
                free[m] = known
        if ask:
            verdicts = yield Check([np.stack([q[i], q[targets[m]]]) for m, _ in ask], middle_first=True)
            if len(self._segments) > 1_000_000:  # a bound on the memory (about 150 MB), seldom reached
                self._segments.clear()
            for (m, key), f in zip(ask, verdicts):
                free[m] = f
                if key is not None:
                    self._segments[key] = bool(f)
        return free

    def partial_shortcuts(self, path: np.ndarray, attempts: int, rng: np.random.Generator) -> np.ndarray:
        """Random partial shortcuts of a free normalized path (``pc_drake.planning.shortcut``)."""
        return run(self.scene, self.partial_shortcut_steps(path, attempts, rng))

    def partial_shortcut_steps(self, path: np.ndarray, attempts: int, rng: np.random.Generator) -> Steps:
        """``partial_shortcuts`` as a routine (``lockstep``)."""
        scene = self.scene
        short = yield from partial_shortcut_steps(scene.from_normalized(path), attempts, rng,
                                                  min_gain=self.config.partial_min_gain,
                                                  patience=self.config.partial_patience)
        return scene.to_normalized(short)
