"""Every shipped model loads for its scene (the scene hash matches) and plans."""

import json

import numpy as np
import pytest

from pc_drake.model.io import load_time_field
from pc_drake.paths import SHIPPED_MODELS_DIR as MODELS_DIR
from pc_drake.planning import PlannerConfig, TimeFieldPlanner, make_test_pairs

pytestmark = pytest.mark.integration  # end to end: outside the fast subset (-m "not slow and not integration")

SHIPPED = sorted(p for p in MODELS_DIR.glob("*/*.pt") if p.stem != "sadf")
SHIPPED_SADF = sorted(MODELS_DIR.glob("*/sadf.pt"))


def test_models_are_shipped():
    assert SHIPPED, "no trained model under models/"


@pytest.mark.parametrize("path", SHIPPED, ids=[f"{p.parent.name}/{p.stem}" for p in SHIPPED])
def test_shipped_model_matches_its_scene_and_plans(path, scene_by_name):
    scene = scene_by_name(path.parent.name)
    model, manifest = load_time_field(path, scene=scene)  # raises on a scene-hash mismatch
    assert path.stat().st_size < 5_000_000
    for key in ("scene_hash", "method", "settings", "training", "machine", "git_commit", "evaluation"):
        assert key in manifest, key
    assert json.loads(path.with_suffix(".json").read_text())["scene_hash"] == scene.hash
    planner = TimeFieldPlanner(scene, model, PlannerConfig(adaptive=False))
    pairs = make_test_pairs(scene, 8, seed=99)
    results = planner.plan_many(pairs.q_start, pairs.q_goal)
    for r in results:
        if r.success:
            assert scene.check_path(r.path).free
    assert any(r.success for r in results)


@pytest.mark.parametrize("path", SHIPPED_SADF, ids=[p.parent.name for p in SHIPPED_SADF])
def test_shipped_sadf_loads_and_agrees_with_drake(path, scene_by_name):
    from pc_drake.sadf import load_sadf

    scene = scene_by_name(path.parent.name)
    field = load_sadf(scene, path)  # raises on a scene-hash mismatch
    manifest = json.loads(path.with_suffix(".json").read_text())
    assert path.stat().st_size < 5_000_000 and manifest["scene_hash"] == scene.hash
    q = scene.sample_uniform(200, np.random.default_rng(7))
    exact = np.minimum(scene.clearance(q, influence=0.3).environment, 0.3)
    pred = field.distance(q)
    assert np.abs(pred - exact).mean() < 0.06  # shipped: 1.3-3 cm held-out MAE (benchmarks/sadf_eval.py)
    assert np.mean((pred >= scene.d_min) == (exact >= scene.d_min)) > 0.9


SHIPPED_ROADMAPS = sorted(MODELS_DIR.glob("*/roadmap.npz"))


def test_every_scene_with_a_pc_model_ships_a_roadmap():
    scenes = {p.parent.name for p in SHIPPED if p.stem == "pc"}
    assert scenes == {p.parent.name for p in SHIPPED_ROADMAPS}


@pytest.mark.parametrize("path", SHIPPED_ROADMAPS, ids=[p.parent.name for p in SHIPPED_ROADMAPS])
def test_shipped_roadmap_matches_its_scene(path, scene_by_name):
    from pc_drake.data.roadmap import load_roadmap

    scene = scene_by_name(path.parent.name)
    roadmap = load_roadmap(path, scene)  # raises on a scene-hash mismatch
    assert path.stat().st_size < 5_000_000
    rng = np.random.default_rng(0)
    nodes = rng.choice(len(roadmap), size=50, replace=False)
    assert np.all(scene.is_free(roadmap.q[nodes]))
    for e in rng.choice(len(roadmap.edges), size=5, replace=False):  # edges pass the dense exact check
        assert scene.check_path(roadmap.q[roadmap.edges[e]]).free
    assert roadmap.largest_component_share() > 0.9
