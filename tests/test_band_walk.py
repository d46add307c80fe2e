"""Band walks draw the near-obstacle band's distribution at a fraction of rejection's queries.

Checked twice: against an analytic distribution (a spherical shell in 4-D, where the radius of a
uniform sample has a closed-form CDF, and a plausible biased sampler fails the same test), and on
a sparse Drake scene against rejection sampling of the same scene (the speed distribution, the
speed queries per sample).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import ks_2samp, kstest

from pc_drake.data.band_walk import band_walk, walk_queries_per_sample
from pc_drake.data.pairs import PairDataConfig, data_estimate, exact_speed_source, generate_pairs
from pc_drake.errors import PcDrakeError
from pc_drake.paths import SYSTEMS_DIR
from pc_drake.scene import Scene

# a shell a <= |x| <= b in the unit box of 4-D: 2.0 % of its volume
A, B = 0.25, (0.25 ** 4 + 0.02 * 2 / np.pi ** 2) ** 0.25


def shell_speed(x: np.ndarray) -> np.ndarray:
    """A speed that lies strictly between 0 and 1 exactly on the shell."""
    return np.clip((np.linalg.norm(x, axis=1) - A) / (B - A), 0.0, 1.0)


def in_shell(sp: np.ndarray) -> np.ndarray:
    return (sp > 0.0) & (sp < 1.0)


def shell_cdf(r):
    return np.clip((np.asarray(r) ** 4 - A ** 4) / (B ** 4 - A ** 4), 0.0, 1.0)


def rejection(rng, n_candidates: int):
    x = rng.random((n_candidates, 4)) - 0.5
    sp = shell_speed(x)
    keep = in_shell(sp)
    return x[keep], sp[keep]


def test_walks_draw_the_uniform_distribution_on_the_shell():
    rng = np.random.default_rng(0)
    seeds_x, seeds_s = rejection(rng, 100_000)
    assert 0.018 < len(seeds_x) / 100_000 < 0.022  # the band holds 2 % of the box
    calls = []

    def speed_of(x):
        calls.append(len(x))
        return shell_speed(x)

    wx, ws, stats = band_walk(speed_of, in_shell, seeds_x, seeds_s, 20, rng)
    assert wx.shape == (20 * len(seeds_x), 4) and np.all(in_shell(shell_speed(wx)))
    assert np.allclose(ws, shell_speed(wx))
    assert stats.queries == sum(calls) and stats.stayed < 0.01
    assert len(np.unique(wx, axis=0)) > 0.99 * len(wx)  # steps move: no repeated states
    # every recorded step is distributed as a uniform sample of the shell: the radius's CDF
    for k in (0, 9, 19):
        step = wx[k * len(seeds_x):(k + 1) * len(seeds_x)]
        assert kstest(np.linalg.norm(step, axis=1), shell_cdf).statistic < 0.04
    assert kstest(np.linalg.norm(wx, axis=1), shell_cdf).statistic < 0.02
    # and over the directions: each coordinate's mean stays at 0
    assert np.all(np.abs(wx.mean(axis=0)) < 0.01)
    # the cost: 100,000 candidate queries, then about 2-3 per step, instead of 50 per sample
    per_sample = (100_000 + stats.queries) / (len(seeds_x) + len(wx))
    assert per_sample < 50 / 5
    assert stats.tries == pytest.approx(stats.queries / (24 * len(seeds_x)), rel=0.3)


def test_a_biased_sampler_fails_the_same_check():
    """Bisecting from a point inside the inner sphere to one outside finds band points, but not
    uniformly: the check above can tell."""
    rng = np.random.default_rng(1)
    inner = rng.normal(size=(4000, 4))
    inner *= (A * rng.random((4000, 1)) ** 0.25) / np.linalg.norm(inner, axis=1, keepdims=True)
    outer = rng.random((4000, 4)) - 0.5
    outer = outer[np.linalg.norm(outer, axis=1) > B][:len(inner)]
    inner = inner[:len(outer)]
    lo, hi = np.zeros(len(outer)), np.ones(len(outer))
    for _ in range(30):  # to the first band point along the segment
        mid = 0.5 * (lo + hi)
        sp = shell_speed(inner + mid[:, None] * (outer - inner))
        below = sp <= 0.0
        lo[below], hi[~below] = mid[below], mid[~below]
    found = inner + hi[:, None] * (outer - inner)
    assert kstest(np.linalg.norm(found, axis=1), shell_cdf).statistic > 0.3


def test_queries_per_sample_formula():
    assert walk_queries_per_sample(0.02, 20, 4, tries=2.5) == pytest.approx((50 + 24 * 2.5) / 21)
    est = data_estimate(0.02, 6.0, 200_000, 150_000, walk_steps=20)
    assert est["queries"] == pytest.approx(150_000 * walk_queries_per_sample(0.02, 20, 4) + 50_000 + 200_000)


def test_an_empty_first_chunk_is_estimated_without_dividing_by_zero():
    est = data_estimate(0.0, 6.0, 1000, 750, walk_steps=20)
    assert np.isfinite(est["minutes"]) and est["queries"] > 750 * 1e4


def test_auto_keeps_the_cache_key_and_the_setting_is_checked():
    import hashlib
    import json

    old = json.dumps({"scene": "h", "num_pairs": 10, "near_fraction": 0.75, "seed": 0, "source": "exact"},
                     sort_keys=True)
    assert PairDataConfig(num_pairs=10).key("h") == hashlib.sha256(old.encode()).hexdigest()[:16]
    assert PairDataConfig(num_pairs=10, band_sampler="walk").key("h") != PairDataConfig(num_pairs=10).key("h")
    from pc_drake.training import train_config_for

    arm4 = Scene.load("arm4_crafted")
    with pytest.raises(PcDrakeError, match="band_sampler"):
        train_config_for(arm4, "pc", {"data": {"band_sampler": "metropolis"}})
    with pytest.raises(PcDrakeError, match="walk_steps"):
        train_config_for(arm4, "pc", {"data": {"walk_steps": 0}})
    with pytest.raises(PcDrakeError, match="lookahead"):
        train_config_for(arm4, "pc", {"directions": {"lookahead": -1}})
    with pytest.raises(PcDrakeError, match="needs the probe"):
        train_config_for(arm4, "pc", {"early_stop_patience": 2, "probe_pairs": 0})
    from pc_drake.errors import ConfigurationError

    with pytest.raises(ConfigurationError, match="band_sampler"):  # the API checks it too
        generate_pairs(arm4, PairDataConfig(num_pairs=10, band_sampler="metropolis"), use_cache=False, progress=False)


SPARSE_BOX = """<?xml version="1.0"?>
<sdf version="1.9">
  <model name="obstacle">
    <link name="base">
      <collision name="box"><pose>0.35 0 0.3 0 0 0</pose><geometry><box><size>0.08 0.08 0.08</size></box></geometry></collision>
    </link>
  </model>
</sdf>
"""


@pytest.fixture(scope="module")
def sparse_scene(tmp_path_factory):
    """arm4 beside one small box, without the crafted cell: 1.6 % of the box in a 1-5 cm band."""
    folder = tmp_path_factory.mktemp("sparse")
    (folder / "box.sdf").write_text(SPARSE_BOX)
    text = (SYSTEMS_DIR / "arm4_crafted.yaml").read_text()
    text = text.replace("d_max: 0.1", "d_max: 0.05").replace("package://pc_drake/environments/crafted.sdf",
                                                             (folder / "box.sdf").as_uri())
    path = folder / "sparse.yaml"
    path.write_text(text.replace("name: crafted", "name: obstacle").replace("crafted::base", "obstacle::base"))
    return Scene.load(path)


@pytest.mark.integration
def test_walks_on_a_sparse_drake_scene_match_rejection_at_a_fifth_of_the_queries(sparse_scene):
    scene, n = sparse_scene, 3000
    results = {}
    for sampler in ("rejection", "walk", "auto"):
        count = [0]
        exact = exact_speed_source(scene)

        def source(q, count=count):
            count[0] += len(q)
            return exact(q)

        data = generate_pairs(scene, PairDataConfig(num_pairs=n, near_fraction=1.0, band_sampler=sampler),
                              speed_source=source, use_cache=False, progress=False)
        results[sampler] = (data, count[0] - n)  # less the goals' queries
    (rej, rej_q), (walk, walk_q), (auto, _) = results["rejection"], results["walk"], results["auto"]
    assert rej_q / n > 30  # about 1.6 % of the box is in the band
    assert rej_q >= 5 * walk_q
    # the speeds are the exact ones and lie in the band, with the distribution rejection gives
    lo, hi = scene.speed_range()
    assert np.all((walk.speed_s > lo) & (walk.speed_s < hi))
    assert np.allclose(walk.speed_s[:40], scene.speed(scene.from_normalized(walk.xs[:40])), atol=1e-6)
    assert ks_2samp(rej.speed_s, walk.speed_s).statistic < 0.06
    assert len(np.unique(walk.xs, axis=0)) > 0.98 * n
    assert np.array_equal(auto.xs, walk.xs)  # 'auto' walks where the band is this thin
    assert (rej.sampler, walk.sampler, auto.sampler) == ("rejection", "walk", "walk")
