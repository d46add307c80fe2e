"""``lockstep``: routines whose exact checks are requests give the same results one at a time and side
by side, the latter with fewer ``paths_free`` calls; the planner's batches of replanned queries change
no answer."""

import numpy as np
import pytest

from pc_drake.planning import PlannerConfig, TimeFieldPlanner, make_test_pairs
from pc_drake.planning.lockstep import Check, run, run_lockstep


class _Scene:
    """A stand-in for ``Scene.paths_free`` alone: a path is free when its first waypoint's sum is even;
    each call is logged with its paths and kind."""

    def __init__(self):
        self.calls = []

    def paths_free(self, paths, middle_first=False):
        self.calls.append((len(paths), middle_first))
        return np.array([int(p[0].sum()) % 2 == 0 for p in paths])


def _routine(seed):
    """A routine of a few checks of both kinds, each depending on the verdicts before it."""
    rng = np.random.default_rng(seed)
    verdicts = []
    for step in range(int(rng.integers(0, 6))):
        paths = [rng.integers(0, 5, size=(2, 3)).astype(float) for _ in range(int(rng.integers(0, 4)))]
        got = yield Check(paths, middle_first=bool(step % 2))
        assert len(got) == len(paths)
        verdicts.append(got.tolist())
        if verdicts[-1] and not any(verdicts[-1]):
            break  # a branch on the verdicts
    return seed, verdicts


def test_side_by_side_gives_each_routine_its_own_results_with_fewer_calls():
    alone = _Scene()
    want = [run(alone, _routine(k)) for k in range(40)]
    together = _Scene()
    got, seconds = run_lockstep(together, [_routine(k) for k in range(40)])
    assert got == want
    assert len(seconds) == 40 and (seconds >= 0).all()
    asked = sum(n for n, _ in alone.calls)
    assert sum(n for n, _ in together.calls) == asked  # the same paths asked
    assert len([c for c in alone.calls if c[0]]) > 3 * len(together.calls)  # in far fewer calls
    assert run_lockstep(together, []) == ([], pytest.approx(np.zeros(0)))


def test_an_error_in_a_routine_is_raised_and_the_others_closed():
    def broken():
        yield Check([np.zeros((2, 3))])
        raise RuntimeError("boom")

    other = _routine(3)
    with pytest.raises(RuntimeError, match="boom"):
        run_lockstep(_Scene(), [other, broken()])
    assert other.gi_frame is None  # closed


def test_a_shared_call_is_shared_by_samples():
    """Of a shared call's time, a routine checking a path of many samples gets the larger share."""
    import time

    class Slow(_Scene):
        path_resolution = 0.01

        def paths_free(self, paths, middle_first=False):
            time.sleep(0.02)
            return super().paths_free(paths, middle_first)

    def one(length):
        yield Check([np.array([[0.0, 0.0, 0.0], [length, 0.0, 0.0]])])
        return length

    got, seconds = run_lockstep(Slow(), [one(1.0), one(0.01)])
    assert got == [1.0, 0.01]
    assert seconds[0] > 10 * seconds[1] and seconds.sum() >= 0.02


def test_a_time_limit_replans_one_query_at_a_time(arm4):
    """Under ``adaptive_time_limit`` each query's clock is its own: no batches."""
    jobs = list(range(20))
    assert [len(b) for b in TimeFieldPlanner.load(arm4)._replan_batches(jobs)] == [8, 8, 4]
    limited = TimeFieldPlanner.load(arm4, config=PlannerConfig(adaptive_time_limit=1.0))
    assert [len(b) for b in limited._replan_batches(jobs)] == [1] * 20


@pytest.mark.integration
@pytest.mark.parametrize("name", ["arm4_crafted", "ur5_single_cabinet"])
def test_replanning_side_by_side_changes_no_answer(name, scene_by_name):
    """The same paths (bit for bit), stages, failures and reasons whatever ``replan_batch``, on one
    worker and on two, with queries the roadmap route solves."""
    scene = scene_by_name(name)
    pairs = make_test_pairs(scene, 160, seed=778)
    one = TimeFieldPlanner.load(scene, config=PlannerConfig(workers=1, replan_batch=1)).plan_many(
        pairs.q_start, pairs.q_goal)
    assert sum(r.stage == "roadmap" for r in one) >= 2 and sum(r.replanned for r in one) >= 6
    for workers, batch in ((1, 8), (1, 3), (2, 8)):
        got = TimeFieldPlanner.load(scene, config=PlannerConfig(workers=workers, replan_batch=batch)).plan_many(
            pairs.q_start, pairs.q_goal)
        for x, y in zip(one, got, strict=True):
            assert (x.success, x.stage, x.failure, x.reason, x.iterations, x.replanned) == (
                y.success, y.stage, y.failure, y.reason, y.iterations, y.replanned)
            np.testing.assert_array_equal(x.path, y.path)
            assert y.replan_time_s > 0 or not y.replanned
