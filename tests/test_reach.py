"""Reach starts (pc_drake.data.reach) against an independent check through Drake's plant."""

from __future__ import annotations

import numpy as np
import pytest

from pc_drake.data.pairs import PairDataConfig, generate_pairs
from pc_drake.data.reach import reach_candidates
from pc_drake.errors import ConfigurationError, SceneError
from pc_drake.scene import Scene
from pc_drake.scene.geometry import environment_geometry_ids


@pytest.fixture(scope="module")
def arm4():
    return Scene.load("arm4_crafted")


def drake_tool_clearance(scene: Scene, q: np.ndarray) -> float:
    """The end effector's distance to the environment with the plant set to ``q`` (Drake's own
    kinematics and a query object at that configuration)."""
    diagram = scene.diagram
    context = diagram.CreateDefaultContext()
    plant, sg = scene.plant, diagram.scene_graph()
    plant_context = plant.GetMyContextFromRoot(context)
    plant.SetPositions(plant_context, q)
    body = plant.GetBodyByName(scene.end_effector, scene.robot_instance)
    point = plant.EvalBodyPoseInWorld(plant_context, body).translation()
    query = sg.get_query_output_port().Eval(sg.GetMyContextFromRoot(context))
    env = set(environment_geometry_ids(scene))
    hits = [h.distance for h in query.ComputeSignedDistanceToPoint(point, 10.0) if h.id_G in env]
    return min(hits)


def test_reach_candidates_agree_with_drakes_plant(arm4):
    x = np.random.default_rng(3).random((400, arm4.dof)) - 0.5
    keep = reach_candidates(arm4, x, 0.1)
    q = arm4.from_normalized(x)
    free = np.asarray(arm4.is_free(q, exact=True), dtype=bool)
    d = np.array([drake_tool_clearance(arm4, qi) for qi in q])
    expected = free & (d > 0.0) & (d <= 0.1)
    assert 5 <= keep.sum() < 0.9 * free.sum()  # some, not all, free configurations reach
    # the same verdicts, but where the tool is within a micrometre of the band's edges
    edge = (np.abs(d) < 1e-6) | (np.abs(d - 0.1) < 1e-6)
    assert np.array_equal(keep[~edge], expected[~edge])


def test_pairs_hold_the_share_of_reach_starts_and_the_settings_are_checked(arm4):
    config = PairDataConfig(num_pairs=600, near_fraction=0.5, reach_fraction=0.25)
    data = generate_pairs(arm4, config, use_cache=False, progress=False)
    reach = reach_candidates(arm4, data.xs.astype(float), config.reach_distance)
    assert reach.mean() >= 0.25  # the reach starts, and whatever uniform or band start reaches too
    plain = generate_pairs(arm4, PairDataConfig(num_pairs=600, near_fraction=0.5), use_cache=False, progress=False)
    assert reach.mean() > reach_candidates(arm4, plain.xs.astype(float), config.reach_distance).mean() + 0.15
    assert np.allclose(data.speed_s[:20], arm4.speed(arm4.from_normalized(data.xs[:20])), atol=1e-6)
    # data without reach starts keeps its cache key
    assert PairDataConfig(num_pairs=10, reach_distance=0.3).key("h") == PairDataConfig(num_pairs=10).key("h")
    assert PairDataConfig(num_pairs=10, reach_fraction=0.1).key("h") != PairDataConfig(num_pairs=10).key("h")
    with pytest.raises(ConfigurationError, match="reach_fraction"):
        PairDataConfig(near_fraction=0.75, reach_fraction=0.5).validate()
    with pytest.raises(ConfigurationError, match="reach_distance"):
        PairDataConfig(reach_fraction=0.1, reach_distance=0.0).validate()


def test_reach_starts_need_an_end_effector(arm4, monkeypatch):
    monkeypatch.setattr(arm4, "end_effector", None)
    with pytest.raises(SceneError, match="end_effector"):
        reach_candidates(arm4, np.zeros((2, arm4.dof)), 0.1)
