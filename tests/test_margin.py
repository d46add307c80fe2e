"""The check's margin between samples: the lever-arm bound holds against Drake's kinematics, and
paths the exact check accepts keep the guaranteed clearance everywhere, grazing paths included."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import BUILTIN_SCENES
from pc_drake.scene.margin import body_radii, margin_guarantee

SCENES = ["arm4_crafted", "ur5_single_cabinet", "se2_house_piano", "se3_apartment_bird"]


@pytest.mark.parametrize("name", BUILTIN_SCENES)
def test_every_shipped_scene_is_contact_free_between_samples(scene_by_name, name):
    guarantee = margin_guarantee(scene_by_name(name))
    assert guarantee.contact_free, guarantee.to_dict()


@pytest.mark.parametrize("name", SCENES)
def test_lever_arm_bound_holds_against_drake_kinematics(scene_by_name, name):
    """Points anywhere within each body's geometry radius move at most point_speed * |dq|."""
    scene = scene_by_name(name)
    guarantee = margin_guarantee(scene)
    radii = body_radii(scene)
    rng = np.random.default_rng(0)
    worst = 0.0
    for _ in range(60):
        q = scene.sample_uniform(1, rng)[0]
        dq = rng.normal(size=scene.dof)
        dq *= rng.uniform(0.1, 1.0) * scene.path_resolution / np.linalg.norm(dq)
        a, b = scene.body_poses(q), scene.body_poses(q + dq)
        for body, radius in radii.items():
            d = rng.normal(size=(32, 3))
            pts = radius * d / np.linalg.norm(d, axis=1, keepdims=True) * rng.uniform(0, 1, (32, 1))
            pts_h = np.c_[pts, np.ones(len(pts))].T
            moved = np.linalg.norm((b[body] @ pts_h - a[body] @ pts_h)[:3], axis=0).max()
            worst = max(worst, moved / np.linalg.norm(dq))
    assert worst <= guarantee.point_speed * (1 + 1e-9)
    assert worst >= 0.3 * guarantee.point_speed  # the bound is not vacuous


@pytest.mark.parametrize("name", SCENES)
def test_accepted_grazing_segments_keep_the_guaranteed_clearance(scene_by_name, name):
    scene = scene_by_name(name)
    guarantee = margin_guarantee(scene)
    rng = np.random.default_rng(1)
    q = scene.sample_free(4000, rng)
    near = q[scene.clearance(q).environment < 3 * scene.d_min][:150]  # grazing: starts close to an obstacle
    accepted, lowest = 0, np.inf
    for a in near:
        step = rng.normal(size=scene.dof)
        b = a + step * 4 * scene.path_resolution / np.linalg.norm(step)
        if not scene.check_path(np.stack([a, b])).free:
            continue
        accepted += 1
        dense, _ = scene.densify(np.stack([a, b]), scene.path_resolution / 20)
        lowest = min(lowest, float(scene.clearance(dense).environment.min()))
    assert accepted >= 20
    assert lowest >= guarantee.clearance - 1e-6 and lowest > 0
