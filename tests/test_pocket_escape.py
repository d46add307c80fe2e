"""Pocket escape (pc_drake.planning.pocket_escape): trees out of pockets that the roadmap does not
reach, checked against a denser exact check and a fresh router's attachments."""

from __future__ import annotations

import numpy as np
import pytest

from pc_drake.data.roadmap import Roadmap
from pc_drake.errors import ConfigurationError
from pc_drake.planning import PlannerConfig, TimeFieldPlanner
from pc_drake.planning.pocket_escape import escape_path
from pc_drake.planning.roadmap_route import RoadmapRouter, RouteConfig

NODES = 32


def half_roadmap(roadmap: Roadmap) -> Roadmap:
    """``roadmap`` without its nodes in the lower half of the first joint's range (and their edges)."""
    keep = roadmap.x[:, 0] > 0.0
    index = np.cumsum(keep) - 1
    edges = roadmap.edges[keep[roadmap.edges].all(axis=1)]
    cost = roadmap.cost[keep[roadmap.edges].all(axis=1)]
    return Roadmap(roadmap.q[keep], roadmap.x[keep], index[edges], cost, roadmap.speed[keep], roadmap.info)


NEAREST = RouteConfig(attach=1, attach_wide=1, attach_far=1)
"""Attachments to the nearest node only: the lower half of the box becomes pockets."""


@pytest.fixture(scope="module")
def pockets(arm4):
    """arm4's roadmap, halved, and free configurations in the other half whose nearest node is not
    joined by a free segment to a component of NODES nodes."""
    roadmap = half_roadmap(TimeFieldPlanner.load(arm4).router.roadmap)
    router = RoadmapRouter(arm4, roadmap, NEAREST)
    x = np.random.default_rng(11).random((400, arm4.dof)) - 0.5
    x[:, 0] = -0.5 + 0.3 * np.random.default_rng(12).random(len(x))
    x = x[np.asarray(arm4.is_free(arm4.from_normalized(x)), dtype=bool)]
    found = [xi for xi in x if not router.reaches(xi, NODES)]
    assert len(found) >= 3, "too few pockets"
    return roadmap, found


def test_escapes_are_free_and_end_where_the_roadmap_is_reached(arm4, pockets):
    roadmap, ends = pockets
    escaped = 0
    for k, x in enumerate(ends[:6]):
        router = RoadmapRouter(arm4, roadmap, NEAREST)
        path = escape_path(arm4, router, x, min_component=NODES, seconds=2.0, step=0.05,
                           rng=np.random.default_rng(k))
        if path is None:
            continue
        escaped += 1
        assert np.array_equal(path[0], x) and len(path) >= 2
        assert np.all(np.linalg.norm(np.diff(path, axis=0), axis=1) <= 0.05 + 1e-9)
        # every sample free at half the path resolution, Drake asked about each
        assert arm4.check_path(arm4.from_normalized(path), arm4.path_resolution / 2, exact=True).free
        assert RoadmapRouter(arm4, roadmap, NEAREST).reaches(path[-1], NODES)
    assert escaped >= 1
    inside = ends[0]
    assert escape_path(arm4, RoadmapRouter(arm4, roadmap, NEAREST), inside, min_component=10 ** 9, seconds=0.2, step=0.05,
                       rng=np.random.default_rng(0)) is None  # no component that large: no way out counts


def test_the_planner_plans_on_from_the_escape_and_checks_the_whole_path(arm4, pockets):
    roadmap, ends = pockets
    off = TimeFieldPlanner.load(arm4, roadmap=roadmap, config=PlannerConfig(pocket_escape_s=0.0))
    on = TimeFieldPlanner.load(arm4, roadmap=roadmap, config=PlannerConfig(pocket_escape_s=4.0))
    for planner in (off, on):
        planner.router.config = NEAREST
    router = RoadmapRouter(arm4, roadmap, NEAREST)
    goals = np.random.default_rng(5).random((200, arm4.dof)) - 0.5
    goals = [g for g in goals[:60] if arm4.is_free(arm4.from_normalized(g)) and router.reaches(g, 1000)]
    rescued = 0
    for x, g in zip(ends, goals * 4):
        qs, qg = arm4.from_normalized(x), arm4.from_normalized(g)
        before = off.plan(qs, qg)
        if before.success:  # the field finds its own way out of most
            continue
        after = on.plan(qs, qg)
        if after.success:
            rescued += 1
            assert after.stage == "pocket" and after.replanned
            assert np.allclose(after.path[0], qs) and np.allclose(after.path[-1], qg)
            assert arm4.check_path(after.path, arm4.path_resolution / 2, exact=True).free
            if rescued == 1:  # a batch of two escapes only when told to: it is planned for throughput
                pair = (np.stack([qs, qg]), np.stack([qg, qs]))
                assert not on.plan_many(*pair)[0].success
                on.config.pocket_escape_batches = True
                try:
                    batch = on.plan_many(*pair)
                finally:
                    on.config.pocket_escape_batches = False
                assert batch[0].success and batch[0].stage == "pocket"
                assert arm4.check_path(batch[0].path, arm4.path_resolution / 2, exact=True).free
        else:
            assert after.failure is before.failure
        if rescued >= 2:
            break
    assert rescued >= 1
    with pytest.raises(ConfigurationError, match="pocket_escape_s"):
        PlannerConfig(pocket_escape_s=-1.0)
