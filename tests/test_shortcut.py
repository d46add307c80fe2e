"""Partial shortcuts (``pc_drake.planning.shortcut``): the pieces cut from old segments are checked
once at the end, against the slow version that checks every window whole before keeping it, and
every result against the dense exact check."""

import numpy as np
import pytest

from pc_drake.planning import PlannerConfig, TimeFieldPlanner, make_test_pairs
from pc_drake.planning.shortcut import _attempts, _drop_duplicates_marked, drop_duplicates, partial_shortcuts

pytestmark = pytest.mark.integration  # end to end: outside the fast subset (-m "not slow and not integration")


def _marked(path):
    """The path without repeated waypoints and its segments' flags (none open)."""
    return _drop_duplicates_marked(path, np.zeros(len(path) - 1, dtype=bool))


@pytest.fixture(scope="module")
def paths(arm4):
    """Free descent paths of arm4 with many waypoints (joint units)."""
    planner = TimeFieldPlanner.load(arm4, config=PlannerConfig(adaptive=False, straight_first=False))
    pairs = make_test_pairs(arm4, 40, seed=11)
    out = [r.path for r in planner.plan_many(pairs.q_start, pairs.q_goal) if r.success and len(r.path) >= 8]
    assert len(out) >= 12
    return out[:12]


def test_deferred_pieces_give_the_whole_window_paths_free_and_never_longer(arm4, paths):
    for k, path in enumerate(paths):
        fast = partial_shortcuts(arm4, path, 24, np.random.default_rng(k), min_gain=0.002)
        slow, pending = _attempts(arm4, *_marked(path), 24, np.random.default_rng(k), 0.002, None, whole_windows=True)
        assert not pending.any()
        # the same windows kept: on these paths no piece that the slow version checks collides (the
        # fast one checks only the pieces left at the end; a piece cut away later is never checked)
        np.testing.assert_array_equal(fast, slow)
        assert arm4.check_path(fast, exact=True).free  # every sample to Drake, no certificates
        assert arm4.path_length(fast) <= arm4.path_length(path) + 1e-12
        np.testing.assert_array_equal(fast[[0, -1]], path[[0, -1]])


def test_a_piece_that_fails_at_the_end_falls_back_to_checking_every_window(arm4, paths, monkeypatch):
    """The pieces' check at the end rejected (as if one grazed): the result is the slow version's from
    the same draws, and free."""
    path = paths[0]
    slow, _ = _attempts(arm4, *_marked(path), 24, np.random.default_rng(3), 0.0, None, whole_windows=True)
    original = arm4.paths_free
    rejected, windows = [], []

    def paths_free(batch, *args, **kwargs):
        # the new pieces a-b are asked middle first; the first other call is the pieces' check at the
        # end, the later ones the rerun's whole windows (two pieces each)
        if not kwargs.get("middle_first"):
            if not rejected:
                rejected.append(len(batch))
                return np.zeros(len(batch), dtype=bool)
            windows.append(len(batch))
        return original(batch, *args, **kwargs)

    monkeypatch.setattr(arm4, "paths_free", paths_free)
    fast = partial_shortcuts(arm4, path, 24, np.random.default_rng(3))
    monkeypatch.setattr(arm4, "paths_free", original)
    assert rejected and rejected[0] >= 1
    assert windows and set(windows) == {2}  # the rerun checked each kept window's pieces before keeping it
    np.testing.assert_array_equal(fast, slow)
    assert arm4.check_path(fast, exact=True).free


def test_attempts_that_could_save_little_are_not_checked(arm4, paths, monkeypatch):
    path = drop_duplicates(paths[1])
    calls = []
    original = arm4.paths_free
    monkeypatch.setattr(arm4, "paths_free", lambda batch, *a, **k: (calls.append(len(batch)), original(batch, *a, **k))[1])
    same = partial_shortcuts(arm4, path, 24, np.random.default_rng(0), min_gain=1.0)  # no shortcut saves the whole path
    assert not calls
    np.testing.assert_array_equal(same, path)
    partial_shortcuts(arm4, path, 24, np.random.default_rng(0), min_gain=0.0)
    every = len(calls)
    calls.clear()
    partial_shortcuts(arm4, path, 24, np.random.default_rng(0), min_gain=0.01)
    assert 0 < len(calls) < every


def test_patience_stops_after_attempts_in_a_row_that_shortened_nothing(arm4, paths):
    """With ``patience`` the attempts are a prefix of the unbounded ones (the same draws, the same kept
    shortcuts up to the stop), the stop comes only after that many fruitless attempts in a row, and the
    result is free and never longer than the input."""
    for k, path in enumerate(paths[:6]):
        every, kept = [], []
        for patience in (None, 3):
            log = []
            rng = np.random.default_rng(k)
            short = partial_shortcuts(arm4, path, 24, _Recording(rng, log), min_gain=0.002, patience=patience)
            every.append(log)
            kept.append(short)
            assert arm4.check_path(short, exact=True).free
            assert arm4.path_length(short) <= arm4.path_length(path) + 1e-12
        unbounded, patient = every
        assert patient == unbounded[:len(patient)]  # a prefix of the same draws
        if len(patient) < len(unbounded):
            assert len(patient) >= 3
    # patience as large as the attempts changes nothing
    for k, path in enumerate(paths[:3]):
        np.testing.assert_array_equal(partial_shortcuts(arm4, path, 24, np.random.default_rng(k), patience=24),
                                      partial_shortcuts(arm4, path, 24, np.random.default_rng(k)))


class _Recording:
    """A generator that logs the draws of each attempt (its ``choice`` calls)."""

    def __init__(self, rng, log):
        self._rng, self._log = rng, log
        self.bit_generator = rng.bit_generator

    def choice(self, *args, **kwargs):
        out = self._rng.choice(*args, **kwargs)
        self._log.append(tuple(np.atleast_1d(out).tolist()))
        return out

    def random(self, *args, **kwargs):
        return self._rng.random(*args, **kwargs)


def test_a_moved_segment_is_checked_and_a_colliding_one_gives_back_the_input(arm4, paths, monkeypatch):
    """A repeated waypoint (1e-12 apart) dropped moves the segment after it: that segment is checked at
    the end like a piece, and where every check at the end fails the input comes back unchanged."""
    path = paths[2]
    doubled = np.concatenate([path[:3], path[2:3] + 1e-12, path[3:]])
    short = partial_shortcuts(arm4, doubled, 0, np.random.default_rng(0))  # no attempt: the moved segment alone
    np.testing.assert_array_equal(short, drop_duplicates(doubled))
    original = arm4.paths_free
    asked = []

    def paths_free(batch, *args, **kwargs):
        if not kwargs.get("middle_first"):
            asked.append(len(batch))
            return np.zeros(len(batch), dtype=bool)  # every check at the end (and every whole window) fails
        return original(batch, *args, **kwargs)

    monkeypatch.setattr(arm4, "paths_free", paths_free)
    back = partial_shortcuts(arm4, doubled, 0, np.random.default_rng(0))
    assert asked == [1, 1]  # the moved segment, once per pass
    np.testing.assert_array_equal(back, doubled)


def test_marked_duplicates_against_a_loop():
    rng = np.random.default_rng(0)
    for _ in range(200):
        n = int(rng.integers(2, 9))
        path = rng.integers(0, 3, size=(n, 2)).astype(float)  # many repeated points
        pending = rng.random(n - 1) < 0.5
        got, flags = _drop_duplicates_marked(path, pending)
        np.testing.assert_array_equal(got, drop_duplicates(path))
        if len(drop_duplicates(path)) == 2 and not np.any(np.diff(path, axis=0)):
            continue  # one repeated point: a zero-length segment, flagged
        # the loop: a kept segment is the old one ending at its end point; flagged when that old one was,
        # or when it did not start at the kept segment's start (a duplicate before it was dropped)
        kept = [0] + [i for i in range(1, n) if np.linalg.norm(path[i] - path[i - 1]) > 1e-9]
        want = [bool(pending[q - 1]) or q - 1 != p for p, q in zip(kept, kept[1:])]
        np.testing.assert_array_equal(flags, want)
