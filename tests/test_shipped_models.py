"""Every shipped model loads for its scene (the scene hash matches) and plans."""

import json

import numpy as np
import pytest

from pc_drake.model.io import load_time_field
from pc_drake.paths import MODELS_DIR
from pc_drake.planning import PlannerConfig, TimeFieldPlanner, make_test_pairs

SHIPPED = sorted(MODELS_DIR.glob("*/*.pt"))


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
