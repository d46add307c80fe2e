"""Roadmap (ground truth), its route (planner tier), its anchors (training) and the fidelity metric.

Fast paths are tested against independent slow ones: every roadmap edge against the dense exact
check, Simpson's edge cost against a fine quadrature of 1/S, scipy's Dijkstra against a plain
Python one, routes against ``Scene.check_path``.
"""

import heapq

import numpy as np
import pytest
import torch

from pc_drake.benchmark.fidelity import _compare, fmm_fidelity, roadmap_fidelity
from pc_drake.data.anchors import AnchorConfig, DirectionConfig, roadmap_anchors, roadmap_directions
from pc_drake.data.roadmap import (RoadmapConfig, RoadmapError, _segments_collide, build_roadmap, complete_roadmap,
                                  load_roadmap, save_roadmap)
from pc_drake.model import TimeField, TimeFieldConfig
from pc_drake.planning import PlannerConfig, TimeFieldPlanner, make_test_pairs
from pc_drake.planning.roadmap_route import RoadmapRouter
from pc_drake.training.losses import anchor_loss, direction_loss

pytestmark = pytest.mark.integration  # end to end: outside the fast subset (-m "not slow and not integration")

SCENE = "se2_line_cluttered"


@pytest.fixture(scope="module")
def cluttered(scene_by_name):
    return scene_by_name(SCENE)


@pytest.fixture(scope="module")
def roadmap(cluttered):
    return build_roadmap(cluttered, RoadmapConfig(nodes=400, max_nodes=800, seed=1), progress=False)


def test_every_edge_passes_the_dense_exact_check(cluttered, roadmap):
    assert len(roadmap.edges) > 400
    rng = np.random.default_rng(0)
    for e in rng.choice(len(roadmap.edges), size=60, replace=False):
        a, b = roadmap.edges[e]
        assert cluttered.check_path(np.stack([roadmap.q[a], roadmap.q[b]])).free
    assert np.all(roadmap.cost > 0)
    assert np.all(cluttered.is_free(roadmap.q))


def test_edge_cost_matches_a_fine_quadrature_of_the_speed_model(cluttered, roadmap):
    rng = np.random.default_rng(1)
    for e in rng.choice(len(roadmap.edges), size=8, replace=False):
        a, b = roadmap.edges[e]
        t = np.linspace(0.0, 1.0, 201)[:, None]
        q = roadmap.q[a] + t * (roadmap.q[b] - roadmap.q[a])
        inv = 1.0 / cluttered.speed(q, workers=1)
        length = np.linalg.norm(roadmap.x[b] - roadmap.x[a])
        fine = length * np.trapezoid(inv, dx=1.0 / 200)
        # three speed samples against 201: close for short edges, and 1/S is bounded by d_max/d_min
        assert roadmap.cost[e] == pytest.approx(fine, rel=0.35)
        assert length <= roadmap.cost[e] <= length * cluttered.d_max / cluttered.d_min + 1e-9


def _python_dijkstra(roadmap, source):
    adj = {}
    for (u, v), w in zip(roadmap.edges, roadmap.cost):
        adj.setdefault(int(u), []).append((int(v), float(w)))
        adj.setdefault(int(v), []).append((int(u), float(w)))
    dist = {source: 0.0}
    heap = [(0.0, source)]
    while heap:
        d, u = heapq.heappop(heap)
        if d > dist.get(u, np.inf):
            continue
        for v, w in adj.get(u, []):
            if d + w < dist.get(v, np.inf):
                dist[v] = d + w
                heapq.heappush(heap, (d + w, v))
    return dist


def test_anchors_are_shortest_roadmap_times(roadmap):
    anchors = roadmap_anchors(roadmap, AnchorConfig(pairs=300, sources=5, seed=2), progress=False)
    assert len(anchors) == 300
    index = {tuple(np.round(x, 6)): i for i, x in enumerate(roadmap.x.astype(np.float32))}
    checked = 0
    for k in range(0, 300, 37):
        s, g = index[tuple(np.round(anchors.xs[k], 6))], index[tuple(np.round(anchors.xg[k], 6))]
        expected = _python_dijkstra(roadmap, s)[g]
        assert anchors.time[k] == pytest.approx(expected, rel=1e-4)
        checked += 1
    assert checked >= 8
    # roadmap times bound the straight-line time from above (speed <= 1)
    assert np.all(anchors.time >= np.linalg.norm(anchors.xg - anchors.xs, axis=1) - 1e-5)


def test_directions_follow_the_shortest_route_walked_in_python(roadmap):
    """Each direction against a slow walk: from the start, the neighbour on a shortest path to the
    goal (Python Dijkstra from the goal), hop by hop, to the point ``lookahead`` along the route."""
    config = DirectionConfig(pairs=200, sources=4, seed=3, lookahead=0.08)
    data = roadmap_directions(roadmap, config, progress=False)
    assert len(data) == 200 and np.allclose(np.linalg.norm(data.direction, axis=1), 1.0, atol=1e-5)
    index = {tuple(np.round(x, 6)): i for i, x in enumerate(roadmap.x.astype(np.float32))}
    adj = {}
    for (u, v), w in zip(roadmap.edges, roadmap.cost):
        adj.setdefault(int(u), []).append((int(v), float(w)))
        adj.setdefault(int(v), []).append((int(u), float(w)))
    dist_by_goal, agree, checked = {}, 0, 0
    for k in range(0, 200, 9):
        s, g = index[tuple(np.round(data.xs[k], 6))], index[tuple(np.round(data.xg[k], 6))]
        dist = dist_by_goal.setdefault(g, _python_dijkstra(roadmap, g))
        node, walked, aim = s, 0.0, roadmap.x[g]
        while node != g:
            nxt = min(adj[node], key=lambda vw: vw[1] + dist.get(vw[0], np.inf))[0]
            step = float(np.linalg.norm(roadmap.x[nxt] - roadmap.x[node]))
            if walked + step >= config.lookahead:
                aim = roadmap.x[node] + (config.lookahead - walked) / step * (roadmap.x[nxt] - roadmap.x[node])
                break
            walked, node = walked + step, nxt
        expected = (aim - roadmap.x[s]) / np.linalg.norm(aim - roadmap.x[s])
        agree += float(np.dot(expected, data.direction[k])) > 0.999
        checked += 1
    assert agree >= checked - 1  # a tie between two shortest routes may pick the other one


def test_direction_loss_is_zero_along_the_direction_and_its_gradient_turns_towards_it():
    d = torch.tensor([[1.0, 0.0], [1.0, 0.0]])
    grad = torch.tensor([[-2.0, 0.0], [0.0, -1.0]], requires_grad=True)  # descent along d; at 90 degrees
    loss = direction_loss(grad, d)
    assert loss.item() == pytest.approx(0.5)  # (0 + 1) / 2
    loss.backward()
    assert torch.allclose(grad.grad[0], torch.zeros(2), atol=1e-7)
    assert grad.grad[1, 0] > 0  # a larger x component turns -grad away from d: the loss rises


def test_anchor_loss_is_zero_inside_the_band_and_pushes_towards_it():
    upper = torch.tensor([1.0, 1.0, 1.0])
    T = torch.tensor([0.9, 2.0, 0.5], requires_grad=True)
    loss = anchor_loss(T, upper, slack=0.25)  # band [0.8, 1.0]
    loss.backward()
    assert T.grad[0] == 0.0
    assert T.grad[1] > 0 and T.grad[2] < 0  # too long is pulled down, too short pushed up
    inside = anchor_loss(torch.tensor([0.8, 1.0]), torch.tensor([1.0, 1.0]), slack=0.25)
    assert float(inside) == pytest.approx(0.0, abs=1e-6)


def test_save_load_and_bad_files(tmp_path, cluttered, roadmap, scene_by_name):
    path = save_roadmap(roadmap, tmp_path / "roadmap.npz")
    back = load_roadmap(path, cluttered)
    np.testing.assert_allclose(back.q, roadmap.q, atol=1e-6)
    np.testing.assert_array_equal(back.edges, roadmap.edges)
    assert back.num_components == roadmap.num_components
    with pytest.raises(RoadmapError, match="another version of scene"):
        load_roadmap(path, scene_by_name("se2_line_fixed"))
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(path.read_bytes()[:200])
    with pytest.raises(RoadmapError, match="cannot read roadmap"):
        load_roadmap(truncated, cluttered)
    empty = tmp_path / "empty.npz"
    empty.write_bytes(b"")
    with pytest.raises(RoadmapError):
        load_roadmap(empty, cluttered)


def test_route_is_free_joins_the_query_and_shortcuts_shorten(cluttered, roadmap):
    router = RoadmapRouter(cluttered, roadmap)
    pairs = make_test_pairs(cluttered, 30, seed=4)
    found = 0
    for qs, qg in zip(pairs.q_start[:12], pairs.q_goal[:12]):
        xs, xg = cluttered.to_normalized(qs), cluttered.to_normalized(qg)
        path = router.route(xs, xg)
        if path is None:
            continue
        found += 1
        assert np.allclose(path[0], xs) and np.allclose(path[-1], xg)
        assert cluttered.check_path(cluttered.from_normalized(path)).free
    assert found >= 10  # the map is one connected component


def test_lazy_attachments_route_as_the_checked_ones_with_fewer_checks(cluttered, roadmap, monkeypatch):
    """The route checks only the attachments it uses (and a side's whole tier where one collides):
    the same path and outcome as a router whose attachments were all checked first, in fewer checks."""
    pairs = make_test_pairs(cluttered, 30, seed=12)
    original = cluttered.paths_free
    counted = {"lazy": 0, "eager": 0}

    def counting(label):
        def paths_free(paths, *a, **k):
            counted[label] += len(paths)
            return original(paths, *a, **k)
        return paths_free

    found = 0
    for qs, qg in zip(pairs.q_start, pairs.q_goal):
        xs, xg = cluttered.to_normalized(qs), cluttered.to_normalized(qg)
        lazy, eager = RoadmapRouter(cluttered, roadmap), RoadmapRouter(cluttered, roadmap)
        monkeypatch.setattr(cluttered, "paths_free", counting("lazy"))
        got = lazy.route(xs, xg)
        monkeypatch.setattr(cluttered, "paths_free", counting("eager"))
        eager._attachments(xs), eager._attachments(xg)  # every candidate of the tiers checked
        want = eager.route(xs, xg)
        monkeypatch.setattr(cluttered, "paths_free", original)
        assert lazy.last_failure == eager.last_failure
        assert (got is None) == (want is None)
        if got is not None:
            np.testing.assert_array_equal(got, want)
            found += 1
    assert found >= 20
    assert counted["lazy"] < 0.8 * counted["eager"]


def test_route_chain_is_the_cheapest_route_and_remembered_verdicts_change_nothing(cluttered, roadmap):
    """The route's Dijkstra (the live graph plus the start's row) against a plain Python Dijkstra over
    the roadmap with the start and the goal joined to their attachments; the node-to-node verdicts
    that ``shorten`` remembers are the dense exact check's, and a router that remembers many gives
    the same paths as a fresh one."""
    pairs = make_test_pairs(cluttered, 40, seed=9)
    warm = RoadmapRouter(cluttered, roadmap)
    routes = []
    for qs, qg in zip(pairs.q_start, pairs.q_goal):
        xs, xg = cluttered.to_normalized(qs), cluttered.to_normalized(qg)
        routes.append(warm.route(xs, xg))
    assert sum(r is not None for r in routes) >= 30 and len(warm._segments) > 50
    for (a, b), free in list(warm._segments.items())[::7]:
        assert free == cluttered.check_path(np.stack([roadmap.q[a], roadmap.q[b]]), exact=True).free
    checked = 0
    for k in range(0, 40, 5):
        xs, xg = cluttered.to_normalized(pairs.q_start[k]), cluttered.to_normalized(pairs.q_goal[k])
        fresh = RoadmapRouter(cluttered, roadmap)
        path = fresh.route(xs, xg)
        assert (path is None) == (routes[k] is None)
        if path is None:
            continue
        assert np.array_equal(path, routes[k])  # the same path, with or without remembered verdicts
        ns, cs = fresh._attachments(xs)
        ng, cg = fresh._attachments(xg)
        chain = fresh._route_chain(ns, cs, ng, cg)
        cost = cs[list(ns).index(chain[0])] + cg[list(ng).index(chain[-1])]
        cost += sum(roadmap.cost[fresh._edge_ids(np.array([u]), np.array([v]))[0]] for u, v in zip(chain, chain[1:]))
        # the slow reference: from each attachment of the start, the cheapest way to each of the goal's
        from_start = [_python_dijkstra(roadmap, int(u)) for u in ns]
        best = min(c + dist.get(int(v), np.inf) + d for dist, c in zip(from_start, cs) for v, d in zip(ng, cg))
        assert cost == pytest.approx(best, rel=1e-9)
        checked += 1
    assert checked >= 6


def test_planner_roadmap_tier_rescues_a_field_that_knows_nothing(cluttered, roadmap):
    torch.manual_seed(0)
    untrained = TimeField(TimeFieldConfig(dof=3, width=16, encoder_blocks=1, generator_blocks=1, fourier_features=4))
    pairs = make_test_pairs(cluttered, 40, seed=5)
    idx = np.nonzero(pairs.challenging)[0][:8]
    paper = TimeFieldPlanner(cluttered, untrained, PlannerConfig.paper(max_iters=60), roadmap=roadmap)
    assert paper.router is None  # the paper's planner has no roadmap tier
    hier = TimeFieldPlanner(cluttered, untrained, PlannerConfig(max_iters=60), roadmap=roadmap)
    paper_ok = sum(r.success for r in paper.plan_many(pairs.q_start[idx], pairs.q_goal[idx]))
    results = hier.plan_many(pairs.q_start[idx], pairs.q_goal[idx])
    assert sum(r.success for r in results) > paper_ok
    assert any(r.stage == "roadmap" for r in results)
    for r, i in zip(results, idx):
        if r.success:
            assert r.stage in ("descent", "adaptive", "roadmap")
            assert cluttered.check_path(r.path).free
            assert np.allclose(r.path[0], pairs.q_start[i]) and np.allclose(r.path[-1], pairs.q_goal[i])
        else:
            assert r.stage == ""


def test_fidelity_compare_and_runs(cluttered, roadmap):
    ref = np.array([1.0, 2.0, 3.0, 4.0, np.inf])
    assert _compare(ref.copy(), ref) == (0.0, 1.0)
    rel, rho = _compare(2 * np.array([1.0, 2.0, 3.0, 4.0, 9.0]), ref)
    assert rel == pytest.approx(1.0) and rho == pytest.approx(1.0)  # right order, wrong scale
    torch.manual_seed(0)
    net = TimeField(TimeFieldConfig(dof=3, width=16, encoder_blocks=1, generator_blocks=1, fourier_features=4))
    res = roadmap_fidelity(roadmap, net, starts=3)
    assert res["starts"] == 3 and -1.0 <= res["spearman_median"] <= 1.0
    fmm = fmm_fidelity(cluttered, net, starts=2, cells=16, progress=False)
    assert fmm["starts"] == 2 and fmm["rel_error_median"] >= 0


def test_detour_share_draws_the_pairs_across_walls(roadmap):
    def mean_detour(anchors):
        straight = np.linalg.norm(anchors.xg - anchors.xs, axis=1)
        return float(np.mean(anchors.time / straight))

    uniform = roadmap_anchors(roadmap, AnchorConfig(pairs=2000, sources=20, seed=3, detour_share=0.0), progress=False)
    detour = roadmap_anchors(roadmap, AnchorConfig(pairs=2000, sources=20, seed=3, detour_share=1.0), progress=False)
    assert len(detour) == 2000
    assert mean_detour(detour) > mean_detour(uniform)


@pytest.fixture(scope="module")
def lazy_roadmap(cluttered):
    """The same recipe with an edge-check budget too small to check them all (checked in chunks of
    200, so that the budget cuts the first stage on any machine)."""
    import pc_drake.data.roadmap as module

    chunk, module._EDGE_CHUNK = module._EDGE_CHUNK, 200
    try:
        return build_roadmap(cluttered, RoadmapConfig(nodes=400, max_nodes=800, seed=1, minutes=0.0015),
                             progress=False)
    finally:
        module._EDGE_CHUNK = chunk


def test_a_budget_leaves_edges_unchecked_and_stops_growing(lazy_roadmap, tmp_path, cluttered):
    rm = lazy_roadmap
    assert 0 < rm.checked.sum() < len(rm.edges) and len(rm) == 400  # cut short in the first stage
    assert rm.info["unchecked_edges"] == int((~rm.checked).sum())
    back = load_roadmap(save_roadmap(rm, tmp_path / "lazy.npz"), cluttered)
    np.testing.assert_array_equal(back.checked, rm.checked)
    verified = rm.verified()
    assert len(verified.edges) == rm.checked.sum() and verified.fully_checked
    anchors = roadmap_anchors(rm, AnchorConfig(pairs=300, sources=10), progress=False)
    again = roadmap_anchors(verified, AnchorConfig(pairs=300, sources=10), progress=False)
    np.testing.assert_array_equal(anchors.time, again.time)  # bounds only from checked edges


def test_lazy_routes_check_their_edges_and_pass_the_exact_check(cluttered, lazy_roadmap, roadmap):
    """Routes over unchecked edges check them, drop those that collide, and still pass the full exact
    check; they find about as many routes as the eagerly checked roadmap of the same nodes."""
    lazy, eager = RoadmapRouter(cluttered, lazy_roadmap), RoadmapRouter(cluttered, roadmap)
    pairs = make_test_pairs(cluttered, 30, seed=5)
    found = {"lazy": 0, "eager": 0}
    for qs, qg in zip(pairs.q_start, pairs.q_goal):
        xs, xg = cluttered.to_normalized(qs), cluttered.to_normalized(qg)
        for label, router in (("lazy", lazy), ("eager", eager)):
            path = router.route(xs, xg)
            if path is not None:
                found[label] += 1
                assert cluttered.check_path(cluttered.from_normalized(path)).free
    assert lazy.lazy_checks > 0 and eager.lazy_checks == 0
    assert lazy.lazy_blocked > 0  # some unchecked edges collided and were dropped
    dropped = ~lazy._alive
    assert not lazy._checked[dropped].any()
    for e in np.nonzero(dropped)[0][:10]:  # every dropped edge really collides
        a, b = lazy_roadmap.edges[e]
        assert not cluttered.check_path(np.stack([lazy_roadmap.q[a], lazy_roadmap.q[b]])).free
    assert found["lazy"] >= found["eager"] - 3 and found["lazy"] >= 20


@pytest.mark.parametrize("name", [SCENE, "ur5_dual_cabinet"])
def test_edge_checks_give_the_dense_verdict_and_leave_the_scene_as_it_was(name, scene_by_name):
    """The roadmap's edge checks (certificates and collision proofs) against Drake on every sample,
    on random node pairs and on edges that end just past a collision (bisected to the boundary)."""
    scene = scene_by_name(name)
    rng = np.random.default_rng(3)
    q = scene.sample_free(160, rng)
    pairs = rng.choice(len(q), size=(150, 2))
    pairs = pairs[pairs[:, 0] != pairs[:, 1]]
    a, b = q[pairs[:, 0]], q[pairs[:, 1]]
    dense = scene.segment_collides(a, b)  # certificates off: Drake on every sample
    # grazing edges: from a free node toward a colliding segment's first collision, stopped just past it
    starts, ends = [], []
    for i in np.nonzero(dense)[0][:20]:
        lo, hi = 0.0, 1.0  # the segment's first collision, bisected
        for _ in range(30):
            mid = 0.5 * (lo + hi)
            lo, hi = (lo, mid) if scene.segment_collides(a[i:i + 1], (a[i] + mid * (b[i] - a[i]))[None])[0] else (mid, hi)
        for eps in (-1e-6, 0.0, 1e-6, 1e-3):
            starts.append(a[i])
            ends.append(np.clip(a[i] + (hi + eps) * (b[i] - a[i]), scene.q_min, scene.q_max))
    n_g = len(starts)
    assert n_g >= 40
    q_all = np.concatenate([q, np.asarray(starts), np.asarray(ends)])
    e_all = np.concatenate([pairs, np.stack([len(q) + np.arange(n_g), len(q) + n_g + np.arange(n_g)], 1)])
    was = scene.certificates, scene.collision_proofs
    fast, done = _segments_collide(scene, q_all, e_all, False, "")
    assert done == len(e_all) and (scene.certificates, scene.collision_proofs) == was
    np.testing.assert_array_equal(fast, scene.segment_collides(q_all[e_all[:, 0]], q_all[e_all[:, 1]]))
    assert fast[:len(pairs)].any() and not fast[:len(pairs)].all()


def test_completing_a_budgeted_roadmap_checks_every_edge_and_drops_only_colliding_ones(cluttered, lazy_roadmap, tmp_path):
    rm = lazy_roadmap
    done = complete_roadmap(cluttered, rm, progress=False)
    assert done.fully_checked and len(done) == len(rm) and done.info["unchecked_edges"] == 0
    np.testing.assert_array_equal(done.q, rm.q)
    key = lambda e: set(map(tuple, e.tolist()))  # noqa: E731
    kept, old = key(done.edges), key(rm.edges)
    assert key(rm.edges[rm.checked]) <= kept <= old  # every checked edge stays; nothing new
    dropped = np.array(sorted(old - kept))
    assert len(dropped) and done.info["completion_s"] > 0
    assert done.info["build_s"] == pytest.approx(rm.info["build_s"] + done.info["completion_s"])
    new = np.array(sorted(kept - key(rm.edges[rm.checked])))
    np.testing.assert_array_equal(cluttered.segment_collides(rm.q[dropped[:, 0]], rm.q[dropped[:, 1]]), True)
    np.testing.assert_array_equal(cluttered.segment_collides(rm.q[new[:40, 0]], rm.q[new[:40, 1]]), False)
    assert done.num_components >= rm.num_components  # the free graph can only split what unchecked edges joined
    back = load_roadmap(save_roadmap(done, tmp_path / "done.npz"), cluttered)
    assert back.fully_checked and len(back.edges) == len(done.edges)
    assert complete_roadmap(cluttered, done, progress=False) is done  # nothing left to check


def test_training_reuses_a_roadmap_only_when_it_serves(monkeypatch):
    from pc_drake.pipeline import _serves

    recipe = {"nodes": 0, "nodes_per_dof": 1000, "max_nodes": 24000, "merge_gain": 0.01, "neighbors": 12, "seed": 0}
    full, budget = {**recipe, "minutes": None}, {**recipe, "minutes": 3.0}
    assert _serves(full, True, budget) and _serves(full, True, full)
    assert not _serves(budget, False, full)  # a budgeted roadmap does not serve an unbudgeted training
    assert _serves({**recipe, "minutes": 5.0}, False, budget) and not _serves({**recipe, "minutes": 1.0}, False, budget)
    assert not _serves({**full, "neighbors": 8}, True, full)


def test_training_reuses_a_shipped_roadmap_when_its_own_folder_has_none(arm4, tmp_path):
    """With a data home apart from the shipped models, a training of a built-in scene reads the shipped
    roadmap (``also``) instead of building one, and builds (into its own folder) when none serves."""
    from pc_drake.data.roadmap import save_roadmap
    from pc_drake.pipeline import _roadmap_for
    from pc_drake.training import train_config_for

    config = train_config_for(arm4, "pc", {"roadmap": {"nodes": 40, "max_nodes": 40}})
    shipped = save_roadmap(build_roadmap(arm4, config.roadmap, progress=False), tmp_path / "shipped" / "roadmap.npz")
    own = tmp_path / "home" / "roadmap.npz"
    roadmap, info = _roadmap_for(arm4, config, own, progress=False, also=shipped)
    assert info["reused"] and info["file"] == str(shipped) and not own.exists() and len(roadmap) == 40
    other = train_config_for(arm4, "pc", {"roadmap": {"nodes": 50, "max_nodes": 50}})
    roadmap, info = _roadmap_for(arm4, other, own, progress=False, also=shipped)
    assert not info["reused"] and own.is_file() and len(roadmap) == 50
