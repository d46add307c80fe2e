"""The compiled descent with joins (``compiled_joins``) against the Python loop it compiles
(``TimeFieldPlanner._descend_joining``, ``PlannerConfig(compiled_joins=False)``): the same branches,
iterations, joins and stops bit for bit, and the same plans."""

from __future__ import annotations

import numpy as np
import pytest

from pc_drake.planning import PlannerConfig, TimeFieldPlanner, make_test_pairs
from pc_drake.planning import compiled_joins
from pc_drake.planning.planner import JOIN_PROBES

pytestmark = pytest.mark.skipif(not compiled_joins.available(), reason="numba is not installed")


def _planners(scene, **settings):
    return (TimeFieldPlanner.load(scene, config=PlannerConfig(**settings)),
            TimeFieldPlanner.load(scene, config=PlannerConfig(compiled_joins=False, **settings)))


def _same_descent(a, b):
    (ra, ja, sa), (rb, jb, sb) = a, b
    for x, y in ((ra.start_branch, rb.start_branch), (ra.goal_branch, rb.goal_branch), (ra.iterations, rb.iterations),
                 (ra.converged, rb.converged), (ja, jb), (sa, sb)):
        assert x.shape == y.shape and np.array_equal(x, y)


@pytest.mark.parametrize("name", ["arm6_crafted", "ur5_dual_cabinet", "se2_house_piano"])
def test_the_compiled_loop_is_the_python_loop_bit_for_bit(scene_by_name, name):
    """A batch of descents from random free pairs (the straight join tried at the start too, and a
    verdict that stops every third row still descending): every array the same."""
    scene = scene_by_name(name)
    fused, python = _planners(scene)
    pairs = make_test_pairs(scene, 40, seed=31)
    xs, xg = scene.to_normalized(pairs.q_start), scene.to_normalized(pairs.q_goal)
    c = fused.config
    asked = []

    def stop(rows):
        asked.append(rows.copy())
        return rows % 3 == 0

    with fused._checking():
        backend = fused.backends.pick(len(xs))
        for join_at_start, verdict in ((False, None), (True, stop)):
            ours = compiled_joins.descend_joining(
                backend.compiled, scene.certifier, scene, xs, xg, alpha=c.alpha, tol=c.tol, max_iters=c.max_iters,
                patience=c.patience, join_every=c.join_every, probes=JOIN_PROBES, join_at_start=join_at_start,
                stop=verdict, verdict_after=c.verdict_after)
            theirs = python._descend_joining(backend, xs, xg, join_at_start, verdict)
            _same_descent(ours, theirs)
    assert len(asked) == 2 and np.array_equal(asked[0], asked[1])  # the verdict asked of the same rows
    joined = ours[1]
    assert joined.any() and not joined.all()


def test_plans_are_the_same_with_either_loop(scene_by_name):
    """The default planner, one query at a time and batched on two workers: the same stages, iterations
    and paths with the compiled loop as with the Python one."""
    scene = scene_by_name("arm4_crafted")
    fused, python = _planners(scene, workers=2, worker_chunk=8)
    pairs = make_test_pairs(scene, 40, seed=5)
    singles = [fused.plan(a, b) for a, b in zip(pairs.q_start, pairs.q_goal)]
    for many in (fused.plan_many(pairs.q_start, pairs.q_goal), python.plan_many(pairs.q_start, pairs.q_goal),
                 [python.plan(a, b) for a, b in zip(pairs.q_start, pairs.q_goal)]):
        for r, s in zip(singles, many):
            assert (r.success, r.stage, r.iterations) == (s.success, s.stage, s.iterations)
            assert r.path.shape == s.path.shape and np.array_equal(r.path, s.path)
    assert {r.stage for r in singles} >= {"straight", "descent"}


def test_a_changed_source_compiles_again(tmp_path, monkeypatch):
    """The cache marker names the digest of every file compiled in: another digest is another marker."""
    digest = compiled_joins._sources_digest()
    assert len(digest) == 16 and digest == compiled_joins._sources_digest()
    files = {rel: (compiled_joins._PACKAGE / rel).read_bytes() for rel in compiled_joins.SOURCES}
    assert all(files.values())  # every file named exists
    changed = tmp_path / "pc_drake"
    for rel, text in files.items():
        (changed / rel).parent.mkdir(parents=True, exist_ok=True)
        (changed / rel).write_bytes(text + (b"\n# edited\n" if rel.endswith("certify.py") else b""))
    monkeypatch.setattr(compiled_joins, "_PACKAGE", changed)
    assert compiled_joins._sources_digest() != digest
