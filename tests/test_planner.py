"""Planner: descent on analytic fields, adaptive replanning, bad input, model files."""

import numpy as np
import pytest
from conftest import colliding_and_free
import torch

from pc_drake.errors import CheckpointError, ConfigurationError
from pc_drake.model import TimeField, TimeFieldConfig
from pc_drake.model.io import load_time_field, save_time_field
from pc_drake.planning import PlannerConfig, TimeFieldPlanner, bidirectional_descent, make_test_pairs
from pc_drake.planning.roadmap_route import RoadmapRouter, RouteConfig


class StraightField(torch.nn.Module):
    """T = |s - g|: free space with unit speed, whose descent path is the straight segment."""

    def tau(self, xs, xg):
        return torch.ones(xs.shape[0], dtype=xs.dtype) + 0.0 * (xs.sum(-1) + xg.sum(-1))

    def travel_time(self, xs, xg):
        return torch.linalg.norm(xg - xs, dim=-1) / self.tau(xs, xg)


def test_descent_on_straight_field_is_a_straight_line():
    xs = torch.tensor([[-0.4, -0.4, 0.0], [0.1, 0.2, 0.3]])
    xg = torch.tensor([[0.4, 0.3, -0.1], [0.1, 0.25, 0.3]])
    res = bidirectional_descent(StraightField(), xs, xg, alpha=0.02, tol=0.03, max_iters=200)
    assert bool(res.converged.all())
    path = res.path(0)
    xs, xg = xs.numpy().astype(float), xg.numpy().astype(float)
    direction = (xg[0] - xs[0]) / np.linalg.norm(xg[0] - xs[0])
    offsets = path - xs[0]
    perpendicular = offsets - (offsets @ direction)[:, None] * direction
    assert float(np.linalg.norm(perpendicular, axis=1).max()) < 1e-5
    # both branches move alpha per iteration: about |s - g| / (2 alpha) iterations
    expected = float(np.linalg.norm(xg[0] - xs[0]) - 0.03) / 0.04
    assert abs(int(res.iterations[0]) - expected) <= 2
    assert int(res.iterations[1]) <= 1  # already within tol after one step


def test_batched_descent_equals_loop():
    torch.manual_seed(0)
    net = TimeField(TimeFieldConfig(dof=3, width=16, encoder_blocks=1, generator_blocks=1, fourier_features=4))
    xs, xg = torch.rand(6, 3) - 0.5, torch.rand(6, 3) - 0.5
    batch = bidirectional_descent(net, xs, xg, max_iters=40)
    for b in range(6):
        single = bidirectional_descent(net, xs[b:b + 1], xg[b:b + 1], max_iters=40)
        assert int(single.iterations[0]) == int(batch.iterations[b])
        np.testing.assert_allclose(single.path(0), batch.path(b), atol=1e-5)


def test_adaptive_replanning_escapes_where_plain_descent_collides(arm4):
    pairs = make_test_pairs(arm4, 60, seed=3)
    idx = np.nonzero(pairs.challenging)[0][:12]
    plain = TimeFieldPlanner(arm4, StraightField(), PlannerConfig(adaptive=False))
    adaptive = TimeFieldPlanner(arm4, StraightField(), PlannerConfig(adaptive=True, seed=0))
    plain_results = plain.plan_many(pairs.q_start[idx], pairs.q_goal[idx])
    assert not any(r.success for r in plain_results)  # straight segments all collide
    adaptive_results = adaptive.plan_many(pairs.q_start[idx], pairs.q_goal[idx])
    rescued = [r for r in adaptive_results if r.success]
    assert rescued, "adaptive replanning found no detour on any challenging pair"
    for r in adaptive_results:
        assert r.replanned
        if r.success:  # every success passes the exact check, endpoints are the query's
            assert arm4.check_path(r.path).free
    for r, i in zip(adaptive_results, idx):
        if r.success:
            assert np.allclose(r.path[0], pairs.q_start[i]) and np.allclose(r.path[-1], pairs.q_goal[i])


def test_adaptive_time_limit_stops_the_rounds(arm4):
    pairs = make_test_pairs(arm4, 60, seed=3)
    idx = np.nonzero(pairs.challenging)[0][:4]
    capped = TimeFieldPlanner(arm4, StraightField(), PlannerConfig(adaptive=True, adaptive_time_limit=0.0))
    results = capped.plan_many(pairs.q_start[idx], pairs.q_goal[idx])
    for r in results:  # a zero budget ends before the first round: no detour is tried
        assert r.replanned and not r.success and "found no valid detour" in r.reason


def test_global_round_reaches_detours_no_hypersphere_does(arm4):
    pairs = make_test_pairs(arm4, 60, seed=3)
    idx = np.nonzero(pairs.challenging)[0][:10]
    tiny_rounds = [[5, 0.01]]  # candidates hug the failed straight path: next to no rescue
    local = TimeFieldPlanner(arm4, StraightField(), PlannerConfig(rounds=tiny_rounds, global_candidates=0, seed=0))
    wide = TimeFieldPlanner(arm4, StraightField(), PlannerConfig(rounds=tiny_rounds, global_candidates=256,
                                                                  global_descents=16, seed=0))
    local_ok = sum(r.success for r in local.plan_many(pairs.q_start[idx], pairs.q_goal[idx]))
    wide_results = wide.plan_many(pairs.q_start[idx], pairs.q_goal[idx])
    assert sum(r.success for r in wide_results) > local_ok
    for r, i in zip(wide_results, idx):
        if r.success:
            assert r.replanned and arm4.check_path(r.path).free
            assert np.allclose(r.path[0], pairs.q_start[i]) and np.allclose(r.path[-1], pairs.q_goal[i])
    only_global = PlannerConfig(rounds=[], global_candidates=256)
    free = TimeFieldPlanner(arm4, StraightField(), only_global)
    assert any(r.success for r in free.plan_many(pairs.q_start[idx], pairs.q_goal[idx]))
    only_global.adaptive_time_limit = 0.0  # a zero budget skips the global round too
    capped = TimeFieldPlanner(arm4, StraightField(), only_global)
    assert not any(r.success for r in capped.plan_many(pairs.q_start[idx], pairs.q_goal[idx]))


class RecordingOracle:
    """The exact oracle, recording every candidate batch it is asked about."""

    def __init__(self, scene):
        from pc_drake.planning.planner import ExactOracle

        self.exact, self.asked = ExactOracle(scene), []

    def configs_free(self, x):
        self.asked.append(np.array(x))
        return self.exact.configs_free(x)

    def paths_free(self, paths):
        return self.exact.paths_free(paths)


def test_global_round_leaves_the_papers_rounds_unchanged(arm4):
    # the paper's rounds draw the same candidates, query after query, with or without the global
    # round (which has its own random stream), so SR with it can only go up pair by pair
    pairs = make_test_pairs(arm4, 60, seed=3)
    idx = np.nonzero(pairs.challenging)[0][:6]
    asked = {}
    for n in (0, 256):
        oracle = RecordingOracle(arm4)
        planner = TimeFieldPlanner(arm4, StraightField(), PlannerConfig(rounds=[[4, 0.02], [4, 0.05]],
                                                                         global_candidates=n), oracle=oracle)
        for i in idx:
            planner.plan(pairs.q_start[i], pairs.q_goal[i])
        asked[n] = [a for a in oracle.asked if len(a) <= 4]  # the rounds' batches (the global one is 256)
        assert len(asked[n]) == 2 * len(idx)  # both rounds of every query ran (a straight field rescues none)
        if n:
            assert len(oracle.asked) > len(asked[n])  # and the global round ran too
    for a, b in zip(asked[0], asked[256]):
        np.testing.assert_array_equal(a, b)


def test_bad_queries(arm4):
    planner = TimeFieldPlanner(arm4, StraightField())
    good = np.zeros(arm4.dof)
    with pytest.raises(ConfigurationError, match="4 values"):
        planner.plan(np.zeros(3), good)
    with pytest.raises(ConfigurationError, match="NaN"):
        planner.plan(np.array([0, 0, np.nan, 0]), good)
    with pytest.raises(ConfigurationError, match="outside the planning box"):
        planner.plan(np.array([0, 0, 0, 10.0]), good)
    q, free = colliding_and_free(arm4)
    result = planner.plan(q, free)
    assert not result.success and result.reason == "start is in collision"
    result = planner.plan(free, q)
    assert not result.success and result.reason == "goal is in collision"


def test_model_files(tmp_path, arm4, ur5_single):
    net = TimeField(TimeFieldConfig(dof=4, width=16, encoder_blocks=1, generator_blocks=1))
    path = save_time_field(tmp_path / "m.pt", net, scene=arm4, method="pc", manifest={"note": "test"})
    loaded, manifest = load_time_field(path, scene=arm4)
    x = torch.rand(3, 4) - 0.5
    assert torch.allclose(loaded.travel_time(x, -x), net.travel_time(x, -x))
    assert manifest["note"] == "test" and manifest["scene_hash"] == arm4.hash
    with pytest.raises(CheckpointError, match="hash"):
        load_time_field(path, scene=ur5_single)
    with pytest.raises(CheckpointError, match="not found"):
        load_time_field(tmp_path / "missing.pt")
    corrupt = tmp_path / "corrupt.pt"
    corrupt.write_bytes(b"not a torch file")
    with pytest.raises(CheckpointError, match="corrupt.pt"):
        load_time_field(corrupt)
    with pytest.raises(CheckpointError, match="hash"):
        TimeFieldPlanner.load(ur5_single, path=path)


def test_a_model_moved_without_its_roadmap_says_so(tmp_path, arm4):
    import shutil
    import warnings

    from pathlib import Path

    shipped = Path(__file__).resolve().parents[1] / "models" / "arm4_crafted"
    for name in ("pc.pt", "pc.json"):
        shutil.copy(shipped / name, tmp_path / name)
    with pytest.warns(UserWarning, match="without the roadmap tier"):
        planner = TimeFieldPlanner.load(arm4, path=tmp_path / "pc.pt")
    assert planner.router is None
    shutil.copy(shipped / "roadmap.npz", tmp_path / "roadmap.npz")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert TimeFieldPlanner.load(arm4, path=tmp_path / "pc.pt").router is not None
        # asked for no roadmap: nothing to say
        assert TimeFieldPlanner.load(arm4, path=tmp_path / "pc.pt", config=PlannerConfig(roadmap=False)).router is None


def test_failures_are_an_enum_and_results_keyword_only(arm4):
    from pc_drake.planning import Failure, PlanResult

    planner = TimeFieldPlanner.load(arm4)
    q_bad = np.array([0.0, -1.0, 1.0, 0.0])  # in contact with the environment
    assert not arm4.is_free(q_bad)
    free = arm4.sample_free(1, np.random.default_rng(0))[0]
    assert planner.plan(q_bad, free).failure is Failure.START_IN_COLLISION
    assert planner.plan(free, q_bad).failure is Failure.GOAL_IN_COLLISION
    ok = planner.plan(free, free)
    assert ok.success and ok.failure is Failure.NONE and ok.to_dict()["failure"] == ""
    with pytest.raises(TypeError):
        PlanResult(True, np.zeros((0, 4)), 0.0, 0.0, 0.0, 0, False)  # positional records are refused


def test_straight_segment_first_and_the_field_alone(arm4):
    """The default planner returns the straight segment where it is free (checked densely, stage
    'straight'), descends elsewhere, and a planner with straight_first off never does; batched and
    one by one agree; replanning is seeded per query, so the order of queries changes nothing."""
    rng = np.random.default_rng(11)
    qs, qg = arm4.sample_pairs(30, rng)
    straight_free = arm4.paths_free([np.stack([a, b]) for a, b in zip(qs, qg)])
    assert straight_free.any() and not straight_free.all()
    # (without the pocket escape, which a call of one query gets and a batch does not: test_pocket_escape.py)
    default = TimeFieldPlanner.load(arm4, config=PlannerConfig(pocket_escape_s=0.0))
    results = default.plan_many(qs, qg)
    for r, free, a, b in zip(results, straight_free, qs, qg):
        if free:
            assert r.success and r.stage == "straight" and r.iterations == 0
            np.testing.assert_array_equal(r.path, np.stack([a, b]))
        else:
            assert r.stage != "straight"
        if r.success:
            assert arm4.check_path(r.path).free
    alone = TimeFieldPlanner.load(arm4, config=PlannerConfig(adaptive=False, straight_first=False))
    assert all(r.stage in ("descent", "") for r in alone.plan_many(qs, qg))
    # (the paths themselves agree up to round-off: BLAS adds batches of other sizes in other orders)
    one_by_one = [default.plan(a, b) for a, b in zip(qs[::-1], qg[::-1])][::-1]
    assert [(r.success, r.stage) for r in results] == [(s.success, s.stage) for s in one_by_one]


def test_verdict_checks_one_free_segment_per_component_and_agrees_with_every_attachment(arm4, monkeypatch):
    """The fast fail's verdict reads the components that the attachments reach without checking every
    free attachment; it must say what the full attachments say, with fewer segments checked, and the
    route's attachments found after it must be the full ones."""

    scene = arm4
    roadmap = TimeFieldPlanner.load(scene).router.roadmap
    pairs = make_test_pairs(scene, 40, seed=7)
    xs, xg = scene.to_normalized(pairs.q_start), scene.to_normalized(pairs.q_goal)
    lazy, full = RoadmapRouter(scene, roadmap), RoadmapRouter(scene, roadmap)
    counted = {"lazy": 0, "full": 0}
    original = scene.paths_free

    def counting(label):
        def paths_free(paths, *a, **k):
            counted[label] += len(paths)
            return original(paths, *a, **k)
        return paths_free

    verdicts = []
    for a, b in zip(xs, xg):
        # (the full attachments are checked against a plain loop of exact checks in the next test)
        monkeypatch.setattr(scene, "paths_free", counting("full"))
        comps = [set(roadmap.component[full._attachments(x)[0]].tolist()) for x in (a, b)]
        want = "attach" if not all(comps) else ("same" if comps[0] & comps[1] else "components")
        monkeypatch.setattr(scene, "paths_free", counting("lazy"))
        verdicts.append(lazy.verdict(a, b))
        monkeypatch.setattr(scene, "paths_free", original)
        assert verdicts[-1] == want
        for x in (a, b):  # the route's attachments after the verdict: the full set, the same costs
            got, cost = lazy._attachments(x)
            ref, ref_cost = full._attachments(x)
            np.testing.assert_array_equal(got, ref)
            np.testing.assert_array_equal(cost, ref_cost)
    assert "same" in verdicts and "components" in verdicts
    assert counted["lazy"] < 0.6 * counted["full"]


def test_fast_fail_gives_up_only_the_pairs_whose_ends_reach_different_components(arm4):
    from pc_drake.planning import Failure

    fast = TimeFieldPlanner.load(arm4)
    slow = TimeFieldPlanner.load(arm4, config=PlannerConfig(fast_fail=False, rounds_after_route=True))
    router = fast.router
    pairs = make_test_pairs(arm4, 40, seed=7)
    xs, xg = arm4.to_normalized(pairs.q_start), arm4.to_normalized(pairs.q_goal)
    verdict = [router.verdict(a, b) for a, b in zip(xs, xg)]
    apart = [i for i, v in enumerate(verdict) if v == "components"]
    assert apart and "same" in verdict
    rm = router.roadmap
    for i in apart[:2] + [verdict.index("same")]:  # the attachments against a plain loop of exact checks
        for x in (xs[i], xg[i]):
            order = np.argsort(np.linalg.norm(rm.x - x, axis=1))
            q = arm4.from_normalized(x)
            free = []
            for low, high in ((0, 16), (16, 64), (64, 256)):  # the tiers, each only where those before reach none
                if not free:
                    free = [int(n) for n in order[low:high] if arm4.check_path(np.stack([q, rm.q[n]]), exact=True).free]
            assert sorted(router._attachments(x)[0].tolist()) == sorted(free)
    rounds = []
    for planner in (fast, slow):  # count the paper's rounds each planner runs
        original = planner.replanner._through_candidates
        planner.replanner._through_candidates = lambda *a, _f=original, _p=planner, **k: (rounds.append(_p), _f(*a, **k))[1]
    idx = np.array(apart[:3] + [i for i, v in enumerate(verdict) if v == "same"][:5])
    n_apart = len(apart[:3])
    got, want = fast.plan_many(pairs.q_start[idx], pairs.q_goal[idx]), slow.plan_many(pairs.q_start[idx], pairs.q_goal[idx])
    for k, (g, w) in enumerate(zip(got, want)):
        if k < n_apart:  # given up at once; the rounds find nothing there either
            assert not g.success and not w.success
            assert g.failure is Failure.DISCONNECTED and g.reason == Failure.DISCONNECTED.value
        else:  # the others are planned exactly as before
            assert g.success == w.success and g.stage == w.stage and np.array_equal(g.path, w.path)
    assert rounds.count(slow) > rounds.count(fast)
    # the verdict reads the roadmap's own components: edges that earlier queries found colliding
    # (dropped from the live graph, which may split) do not change a later query's verdict
    same = verdict.index("same")
    ns, ng = router._attachments(xs[same])[0], router._attachments(xg[same])[0]
    shared = set(rm.component[ns].tolist()) & set(rm.component[ng].tolist())
    inside = np.isin(rm.component[rm.edges[:, 0]], list(shared))
    router._alive[inside] = False  # as if every edge of their component had collided
    router._graph_from_alive()
    assert not set(router.component[ns].tolist()) & set(router.component[ng].tolist())
    assert router.verdict(xs[same], xg[same]) == "same"


def test_the_early_verdict_stops_only_descents_whose_ends_reach_different_large_components(arm4):
    """``verdict_after``: the descents still running at that step whose ends' nearest roadmap nodes lie
    in different components and whose ends reach only different components (each of
    ``verdict_min_component`` nodes or more) stop there and fail as the replanning
    would have failed them; every other query is planned as with the verdict in the replanning alone
    (float64: a smaller batch's products round alike), and with a threshold no component meets,
    bit for bit."""
    from pc_drake.planning import Failure

    pairs = make_test_pairs(arm4, 200, seed=7)
    idx = np.nonzero(pairs.challenging)[0]

    def plan(**kw):
        config = PlannerConfig(workers=1, compiled_precision="float64", **kw)
        return TimeFieldPlanner.load(arm4, config=config).plan_many(pairs.q_start[idx], pairs.q_goal[idx])

    early, late, never = plan(), plan(verdict_after=0), plan(verdict_min_component=10**9)
    after = PlannerConfig().verdict_after
    stopped = [k for k, (e, w) in enumerate(zip(early, late)) if e.iterations < w.iterations]
    assert stopped
    for k in stopped:
        assert early[k].iterations == after and late[k].iterations > after
        assert early[k].failure is late[k].failure is Failure.DISCONNECTED and not late[k].success
        assert early[k].replanned and early[k].replan_time_s > 0
    for k, (e, w, n) in enumerate(zip(early, late, never)):
        assert (e.success, e.stage, e.failure, e.reason) == (w.success, w.stage, w.failure, w.reason)
        assert (n.success, n.stage, n.failure, n.reason, n.iterations) == (
            w.success, w.stage, w.failure, w.reason, w.iterations)
        np.testing.assert_array_equal(n.path, w.path)
        if k not in stopped:
            assert e.iterations == w.iterations
            np.testing.assert_allclose(e.path, w.path, rtol=0, atol=1e-9)
        if e.success:
            assert arm4.check_path(e.path, exact=True).free
    # the threshold: a component of fewer nodes than it at either end lets the descent go on
    router = TimeFieldPlanner.load(arm4).router
    xs, xg = arm4.to_normalized(pairs.q_start[idx]), arm4.to_normalized(pairs.q_goal[idx])
    for k in stopped:
        assert router.nearest_apart(xs[k], xg[k]) and router.verdict(xs[k], xg[k]) == "components"
        assert min(router.reach(xs[k]), router.reach(xg[k])) >= PlannerConfig().verdict_min_component
    # the hint that picks the rows to ask (``nearest_apart``) against the nearest nodes by brute force
    rm = router.roadmap
    for k in range(0, len(idx), 4):
        near = [int(np.argmin(np.linalg.norm(rm.x - x, axis=1))) for x in (xs[k], xg[k])]
        assert router.nearest_apart(xs[k], xg[k]) == (rm.component[near[0]] != rm.component[near[1]])
    # ``reaches`` (the stop's test, with fewer checks) against ``reach`` (every component settled)
    for k in range(0, len(idx), 3):
        for x in (xs[k], xg[k]):
            size = RoadmapRouter(arm4, router.roadmap).reach(x)
            for nodes in (1, 5, 32, 10**9):
                assert RoadmapRouter(arm4, router.roadmap).reaches(x, nodes) == (size >= nodes)


def test_a_router_takes_what_another_learned_of_the_attachments(arm4, monkeypatch):
    """``remember``: a router given another's ``known_attachments`` gives the same verdict and route
    without checking a segment again, and holds its own copy."""
    roadmap = TimeFieldPlanner.load(arm4).router.roadmap
    pairs = make_test_pairs(arm4, 40, seed=7)
    xs, xg = arm4.to_normalized(pairs.q_start), arm4.to_normalized(pairs.q_goal)
    first, second, fresh = (RoadmapRouter(arm4, roadmap) for _ in range(3))
    checked = []
    original = arm4.paths_free
    seen = set()
    for a, b in zip(xs, xg):
        verdict = first.verdict(a, b)
        seen.add(verdict)
        for x in (a, b):
            second.remember(first.known_attachments(x))
        monkeypatch.setattr(arm4, "paths_free", lambda paths, *p, **k: (checked.append(len(paths)), original(paths, *p, **k))[1])
        assert second.verdict(a, b) == verdict
        assert not checked
        monkeypatch.setattr(arm4, "paths_free", original)
        if verdict == "same":
            got, want = second.route(a, b), fresh.route(a, b)
            np.testing.assert_array_equal(got, want)
    assert {"same", "components"} <= seen
    cand = first.known_attachments(xs[-1])  # (the last pair: a router remembers the last few points)
    cand.free[:] = -1  # the other router's copy is its own
    assert (second.known_attachments(xs[-1]).free >= 0).any()


def test_join_probes_spare_walks_and_keep_the_paths(arm4, monkeypatch):
    """The straight joins' quarter-point probes spare walks that would fail: fewer walks, and on these
    queries the same paths as walking every join (the walk alone accepts a join), with the Python loop
    (whose walks are counted here) and with the compiled one."""
    import pc_drake.planning.planner as planner_module

    pairs = make_test_pairs(arm4, 30, seed=21)
    planner = TimeFieldPlanner.load(arm4, config=PlannerConfig(adaptive=False, compiled_joins=False))
    compiled = TimeFieldPlanner.load(arm4, config=PlannerConfig(adaptive=False))
    certifier = arm4.certifier if arm4.enable_certificates() else None
    walks = []
    monkeypatch.setattr(certifier, "proves_free", lambda q, _f=certifier.proves_free, **k: (walks.append(1), _f(q, **k))[1])
    probed = [planner.plan(a, b) for a, b in zip(pairs.q_start, pairs.q_goal)]
    probed_compiled = [compiled.plan(a, b) for a, b in zip(pairs.q_start, pairs.q_goal)]
    with_probes, walks[:] = len(walks), []
    monkeypatch.setattr(planner_module, "JOIN_PROBES", ())
    walked = [planner.plan(a, b) for a, b in zip(pairs.q_start, pairs.q_goal)]
    walked_compiled = [compiled.plan(a, b) for a, b in zip(pairs.q_start, pairs.q_goal)]
    assert sum(r.stage == "descent" for r in probed) >= 5
    assert with_probes < len(walks)
    for runs in ((probed, walked), (probed_compiled, walked_compiled), (probed, probed_compiled)):
        for p, w in zip(*runs):
            assert p.success == w.success and p.stage == w.stage and np.array_equal(p.path, w.path)


def test_the_joining_descent_of_a_batch_is_that_of_each_query_alone(arm4):
    """The joining descent of a batch (its patience counted per row) is each query's alone: the same
    steps, paths and joins for a batch of 12 and one at a time (in float64: a batch's products and
    one query's differ in float32's rounding)."""
    planner = TimeFieldPlanner.load(arm4, config=PlannerConfig(adaptive=False, compiled_precision="float64"))
    pairs = make_test_pairs(arm4, 60, seed=31)
    idx = np.nonzero(pairs.challenging)[0][:12]
    xs, xg = arm4.to_normalized(pairs.q_start[idx]), arm4.to_normalized(pairs.q_goal[idx])
    paths, iters, conv, proven = planner._descend(xs, xg)
    assert len(idx) == 12 and any(k >= 0 for k in proven) and not all(conv)
    for m in range(len(idx)):
        p1, i1, c1, k1 = planner._descend(xs[m:m + 1], xg[m:m + 1])
        assert (i1[0], c1[0], k1[0]) == (iters[m], conv[m], proven[m])
        np.testing.assert_allclose(p1[0], paths[m], rtol=0, atol=1e-9)


def _unattached_queries(arm4):
    """arm4's roadmap, attachments narrowed to the single nearest node, and queries of which one end
    reaches no node with them (their route fails: 'attach')."""
    roadmap = TimeFieldPlanner.load(arm4).router.roadmap
    narrow = RouteConfig(attach=1, attach_wide=1, attach_far=1)
    pairs = make_test_pairs(arm4, 120, seed=5)
    xs, xg = arm4.to_normalized(pairs.q_start), arm4.to_normalized(pairs.q_goal)
    probe = RoadmapRouter(arm4, roadmap, narrow)
    idx = [i for i in np.nonzero(pairs.challenging)[0] if probe.verdict(xs[i], xg[i]) == "attach"][:3]
    assert idx
    return roadmap, narrow, pairs, idx


def test_global_backstop_runs_only_when_asked(arm4):
    # with a roadmap, the global round backs the route up (start or goal without a free attachment)
    # only with global_backstop; attachments narrowed to the single nearest node make such queries
    roadmap, narrow, pairs, idx = _unattached_queries(arm4)
    asked = {}
    for on in (False, True):
        oracle = RecordingOracle(arm4)
        config = PlannerConfig(rounds=[[4, 0.02]], global_backstop=on, pocket_escape_s=0.0)
        planner = TimeFieldPlanner(arm4, StraightField(), config, oracle=oracle, roadmap=roadmap)
        planner.replanner.router = RoadmapRouter(arm4, roadmap, narrow)
        results = [planner.plan(pairs.q_start[i], pairs.q_goal[i]) for i in idx]
        asked[on] = sum(len(a) == config.global_candidates for a in oracle.asked)
        assert all(arm4.check_path(r.path).free for r in results if r.success)
    assert asked[False] == 0 and asked[True] >= 1


def test_route_after_rounds_routes_before_the_remaining_rounds(arm4):
    # route_after_rounds=k: a path that collides gets k rounds, then the roadmap route, then the rest (the
    # default: 0)
    roadmap = TimeFieldPlanner.load(arm4).router.roadmap
    pairs = make_test_pairs(arm4, 60, seed=3)
    idx = np.nonzero(pairs.challenging)[0][:8]
    rounds = [[4, 0.02], [4, 0.05]]  # around the failed straight path: next to no rescue
    batches, stages = {}, {}
    for after in (None, 0, 1, "default"):
        oracle = RecordingOracle(arm4)
        config = (PlannerConfig(rounds=rounds, global_candidates=0, pocket_escape_s=0.0) if after == "default" else
                  PlannerConfig(rounds=rounds, route_after_rounds=after, global_candidates=0, pocket_escape_s=0.0))
        planner = TimeFieldPlanner(arm4, StraightField(), config, oracle=oracle, roadmap=roadmap)
        batches[after], stages[after] = [], []
        for i in idx:
            oracle.asked.clear()
            r = planner.plan(pairs.q_start[i], pairs.q_goal[i])
            batches[after].append(sum(len(a) <= 4 for a in oracle.asked))  # the rounds' candidate batches
            stages[after].append(r.stage)
            assert not r.success or arm4.check_path(r.path).free
    routed = [j for j, s in enumerate(stages[0]) if s == "roadmap"]
    assert routed  # the route rescues some of these pairs
    assert stages["default"] == stages[0] and batches["default"] == batches[0]  # the default: the route first
    for j in routed:
        assert batches[0][j] == 0 and batches[1][j] == 1  # the route came before any round / after one
        # after all rounds: both ran first (unless one of them rescued the pair)
        assert batches[None][j] == (2 if stages[None][j] == "roadmap" else batches[None][j]) >= 1


def test_a_failed_route_ends_the_replanning_unless_the_rounds_are_asked_for(arm4):
    """``rounds_after_route`` off (the default): a query whose route fails runs no round; on: the
    paper's rounds follow. Queries whose route fails are made with attachments narrowed to the single
    nearest node."""
    roadmap, narrow, pairs, idx = _unattached_queries(arm4)
    batches = {}
    for on in (False, True):
        oracle = RecordingOracle(arm4)
        config = PlannerConfig(rounds=[[4, 0.02], [4, 0.05]], rounds_after_route=on, pocket_escape_s=0.0)
        planner = TimeFieldPlanner(arm4, StraightField(), config, oracle=oracle, roadmap=roadmap)
        planner.replanner.router = RoadmapRouter(arm4, roadmap, narrow)
        results = [planner.plan(pairs.q_start[i], pairs.q_goal[i]) for i in idx]
        batches[on] = sum(len(a) <= 4 for a in oracle.asked)  # the rounds' candidate batches
        assert all(arm4.check_path(r.path).free for r in results if r.success)
        assert all(r.stage != "roadmap" for r in results)
    assert batches[False] == 0 and batches[True] >= len(idx)


def test_the_lazy_route_is_the_route_over_the_checked_attachments(arm4):
    """Without a verdict before it (``fast_fail`` off), with the default tiers and with tiers of 1, 2
    and 32 nodes (the far one in use): the lazy route gives the path and the outcome ('', 'components',
    'attach') of a router whose attachments were all checked first, on a roadmap of several components."""
    roadmap = TimeFieldPlanner.load(arm4).router.roadmap
    pairs = make_test_pairs(arm4, 40, seed=7)
    xs, xg = arm4.to_normalized(pairs.q_start), arm4.to_normalized(pairs.q_goal)
    for config in (RouteConfig(), RouteConfig(attach=1, attach_wide=2, attach_far=32)):
        outcomes = []
        for a, b in zip(xs, xg):
            lazy, eager = RoadmapRouter(arm4, roadmap, config), RoadmapRouter(arm4, roadmap, config)
            got = lazy.route(a, b)
            eager._attachments(a), eager._attachments(b)
            want = eager.route(a, b)
            assert lazy.last_failure == eager.last_failure
            assert (got is None) == (want is None)
            if got is not None:
                np.testing.assert_array_equal(got, want)
            outcomes.append(lazy.last_failure)
        assert "" in outcomes and "components" in outcomes


def test_the_far_attachment_tier_is_tried_only_where_the_nearer_ones_reach_nothing(arm4):
    """Tiers of 1, 2 and 32 nearest nodes: an end none of whose two nearest is reachable gets the
    free ones among its 32 nearest (a plain loop of exact checks), the route uses them, and an end
    that reaches its nearest never asks the far tier."""
    roadmap = TimeFieldPlanner.load(arm4).router.roadmap
    config = RouteConfig(attach=1, attach_wide=2, attach_far=32)
    pairs = make_test_pairs(arm4, 60, seed=21)
    far = near = 0
    for q in np.concatenate([pairs.q_start, pairs.q_goal]):
        x = arm4.to_normalized(q)
        order = np.argsort(np.linalg.norm(roadmap.x - x, axis=1))
        free = []
        for low, high in ((0, 1), (1, 2), (2, 32)):
            if not free:
                free = [int(n) for n in order[low:high] if arm4.check_path(np.stack([q, roadmap.q[n]]), exact=True).free]
        router = RoadmapRouter(arm4, roadmap, config)
        got = router._attachments(x)[0]
        assert sorted(got.tolist()) == sorted(free)
        cand = router._candidates(x)
        if free and free[0] == int(order[0]):
            near += 1
            assert len(cand.idx) == 1  # the far tiers were never looked up
        elif free and int(np.nonzero(order == free[0])[0][0]) >= 2:
            far += 1
    assert near and far


@pytest.mark.parametrize("name", ["arm4_crafted", "ur5_single_cabinet"])
def test_plan_many_gives_each_query_the_same_result_with_any_number_of_workers(name, scene_by_name):
    """Worker threads change nothing but the wall time: the same paths (bit for bit), stages,
    failures, reasons and iterations with one, two and three workers, over chunks small enough that
    each worker gets several and queries that replan (ur5_single: descents of more than 16 rows,
    whose BLAS products would round differently on several BLAS threads); a planner called again
    (its replanners' copies reused), and two threads planning on one planner at once, too."""
    import threading

    scene = scene_by_name(name)
    pairs = make_test_pairs(scene, 160, seed=777)
    chunk = 16 if name == "arm4_crafted" else 64

    def same(a, b):
        for x, y in zip(a, b, strict=True):
            assert (x.success, x.stage, x.failure, x.reason, x.iterations, x.replanned) == (
                y.success, y.stage, y.failure, y.reason, y.iterations, y.replanned)
            np.testing.assert_array_equal(x.path, y.path)

    serial = TimeFieldPlanner.load(scene, config=PlannerConfig(workers=1, worker_chunk=chunk)).plan_many(
        pairs.q_start, pairs.q_goal)
    assert any(r.replanned for r in serial) and any(r.stage == "straight" for r in serial)
    assert any(r.stage == "descent" for r in serial)
    for workers in (2, 3):
        planner = TimeFieldPlanner.load(scene, config=PlannerConfig(workers=workers, worker_chunk=chunk))
        assert planner.workers == workers
        same(serial, planner.plan_many(pairs.q_start, pairs.q_goal))
        same(serial, planner.plan_many(pairs.q_start, pairs.q_goal))  # the replanners' copies again
    # two threads at once on one planner (and its BLAS limit counted, not undone by the first to leave)
    out = {}

    def run(key):
        out[key] = planner.plan_many(pairs.q_start, pairs.q_goal)

    threads = [threading.Thread(target=run, args=(k,)) for k in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    same(serial, out[0])
    same(serial, out[1])
    # every success passes the dense exact check, Drake's own verdict on every sample
    for r in out[0]:
        if r.success:
            assert scene.check_path(r.path, exact=True).free


def test_workers_setting_is_checked_and_defaults_to_the_compute_threads(arm4, monkeypatch):
    with pytest.raises(ConfigurationError, match="workers"):
        PlannerConfig(workers=0)
    with pytest.raises(ConfigurationError, match="worker_chunk"):
        PlannerConfig(worker_chunk=0)
    planner = TimeFieldPlanner.load(arm4, config=PlannerConfig(adaptive=False))
    monkeypatch.setattr(torch, "get_num_threads", lambda: 1)
    assert planner.workers == 1
    monkeypatch.setattr(torch, "get_num_threads", lambda: 64)
    assert 1 <= planner.workers <= 64
    # where torch carries the batch, one worker unless asked
    assert TimeFieldPlanner.load(arm4, config=PlannerConfig(adaptive=False, backend="torch")).workers == 1
    assert TimeFieldPlanner.load(arm4, config=PlannerConfig(backend="torch", workers=2)).workers == 2


def test_the_kernels_release_the_gil():
    """``plan_many``'s workers run the compiled descent and the certificates side by side only when
    their kernels release the GIL."""
    from pc_drake.planning import compiled_field
    from pc_drake.scene import certify, path_check

    for kernel in (compiled_field._descend, certify._certify, path_check._densify):
        assert kernel.targetoptions.get("nogil") is True, kernel


def test_the_certificates_kernel_lets_other_threads_run(arm4):
    """At run time too (a kernel loaded from a cache compiled before ``nogil`` would hold the GIL):
    while the certificates check a large batch on another thread, this thread keeps counting, about
    as fast as while that thread sleeps (a kernel holding the GIL stops it for the whole call)."""
    import threading
    import time

    arm4.enable_certificates()
    certifier = arm4.certifier
    q = arm4.from_normalized(np.random.default_rng(5).uniform(-0.5, 0.5, (60_000, arm4.dof)))
    certifier.certified(q[:10])  # compiled (or loaded) before the clock
    t0 = time.perf_counter()
    certifier.certified(q)
    busy = time.perf_counter() - t0
    assert busy > 0.02, "the batch is too small to measure"

    def spins_while(work) -> int:
        worker = threading.Thread(target=work)
        count = 0
        worker.start()
        while worker.is_alive():
            count += 1
        worker.join()
        return count

    idle = spins_while(lambda: time.sleep(busy))
    during = spins_while(lambda: certifier.certified(q))
    assert during > 0.2 * idle, (during, idle)
