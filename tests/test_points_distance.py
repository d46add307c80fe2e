"""The point-cloud distance of the SADF ablation: the closed-form box environment against Drake's
point queries, the 32-point clearance against a slow per-point Drake loop and against the exact
shape distance it over-estimates, and the training entry's bad input."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from pc_drake.errors import ConfigurationError, SceneError
from pc_drake.sadf.points import BoxEnvironment, box_signed_distance, point_cloud_clearance, points_speed_source
from pc_drake.sadf.shapes import link_shapes
from pc_drake.sadf.train import point_ground_truth


@pytest.mark.parametrize("name", ["arm4_crafted", "ur5_single_cabinet"])
def test_box_environment_matches_drake(scene_by_name, name):
    scene = scene_by_name(name)
    env = BoxEnvironment.from_scene(scene)
    rng = np.random.default_rng(1)
    lo, hi = env.centers.numpy().min(0) - 0.3, env.centers.numpy().max(0) + 0.3
    pts = np.concatenate([rng.uniform(lo, hi, (150, 3)),  # inside boxes too: the centres, jittered
                          env.centers.numpy() + rng.normal(0, 0.02, env.centers.shape)])
    ours = env.distance(pts).numpy()
    ref = point_ground_truth(scene, pts, influence=10.0)
    assert (ours < 0).any() and (ours > 0).any()
    np.testing.assert_allclose(ours, ref, atol=1e-9)


def test_box_distance_closed_form():
    # a unit cube rotated 90 degrees about z, at (1, 0, 0)
    R = torch.tensor([[[0.0, -1, 0], [1, 0, 0], [0, 0, 1]]], dtype=torch.float64)
    c = torch.tensor([[1.0, 0, 0]], dtype=torch.float64)
    h = torch.tensor([[0.5, 0.25, 0.5]], dtype=torch.float64)  # rotated: 0.25 along world x
    p = torch.tensor([[1.0, 0, 0], [1.5, 0, 0], [1.0, 1.0, 0], [2.25, 0, 1.5]], dtype=torch.float64)
    d = box_signed_distance(p, R, c, h)[:, 0].numpy()
    np.testing.assert_allclose(d, [-0.25, 0.25, 0.5, np.hypot(1.0, 1.0)])


def test_point_clearance_against_slow_loop_and_exact(arm4):
    q = arm4.sample_uniform(12, np.random.default_rng(2))
    fast = point_cloud_clearance(arm4)(q)
    shapes = link_shapes(arm4)
    kin = arm4.torch_kinematics(dtype=torch.float64)
    idx = [kin.body_names.index(s.name) for s in shapes]
    poses = kin(torch.as_tensor(q))[:, idx].numpy()
    slow = np.array([min(point_ground_truth(arm4, s.sparse @ poses[b, k, :3, :3].T + poses[b, k, :3, 3], 10.0).min()
                         for k, s in enumerate(shapes)) for b in range(len(q))])
    np.testing.assert_allclose(fast, slow, atol=1e-9)
    # points on the surface never see the shape closer than it is: an upper bound of the clearance
    exact = arm4.clearance(q, influence=10.0).environment
    assert np.all(fast >= exact - 1e-9)
    speed = points_speed_source(arm4)(q)
    np.testing.assert_allclose(speed, np.clip(fast, arm4.d_min, arm4.d_max) / arm4.d_max)


def test_no_box_environment_is_refused(scene_by_name):
    with pytest.raises(SceneError, match="environment"):
        BoxEnvironment.from_scene(scene_by_name("manifold_bunny"))


def test_unknown_speed_source(arm4):
    from pc_drake.pipeline import train

    with pytest.raises(ConfigurationError, match="unknown speed source"):
        train(arm4, "pc", steps=1, speeds="lidar", progress=False)


def test_speed_sources_are_a_registry_with_fingerprints(arm4):
    """Each source's speeds, and a fingerprint that keys the training data's cache."""
    from pc_drake.data.speed_sources import SPEED_SOURCES, make_speed_source
    from pc_drake.errors import ConfigurationError

    assert set(SPEED_SOURCES) == {"exact", "points", "sadf"}
    q = arm4.sample_pairs(8, np.random.default_rng(0))[0]
    exact = make_speed_source("exact", arm4)
    np.testing.assert_allclose(exact(q), arm4.speed(q))
    points = make_speed_source("points", arm4)
    assert points.fingerprint == "points" and points(q).shape == (8,)
    with pytest.raises(ConfigurationError, match="unknown speed source"):
        make_speed_source("nope", arm4)
    with pytest.raises(ConfigurationError, match="needs a trained SADF"):
        make_speed_source("sadf", arm4, None)
    from pc_drake.sadf import load_sadf

    field = load_sadf(arm4)  # the shipped SADF: its own fingerprint keys its data
    learned = make_speed_source("sadf", arm4, field)
    assert learned.fingerprint == f"sadf:{field.fingerprint()}" and learned(q).shape == (8,)
