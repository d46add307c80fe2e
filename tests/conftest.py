"""Shared fixtures: every built-in scene is loaded once per test session.

Loading a scene builds a Drake plant, a scene graph and a collision checker; tests
share those objects and must not change them (no new collision filters, no new
models). A test that needs a modified scene builds its own.
"""

from __future__ import annotations

import numpy as np
import pytest

from pc_drake.scene import Scene, list_scenes

MANIPULATOR_SCENES = ["arm4_crafted", "arm6_crafted", "panda_cabinet", "ur5_dual_cabinet", "ur5_single_cabinet"]
SE2_MAP_SCENES = ["se2_line_cluttered", "se2_line_fixed", "se2_triangle_cluttered", "se2_triangle_fixed"]
ROOM_SCENES = ["se2_apartment_bear", "se2_apartment_mobile_base", "se2_house_piano", "se2_house_toy_car",
               "se3_apartment_bird", "se3_house_drone"]
RIGID_SCENES = SE2_MAP_SCENES + ROOM_SCENES + ["manifold_bunny"]
BUILTIN_SCENES = MANIPULATOR_SCENES + RIGID_SCENES
UR5_SCENES = [name for name in MANIPULATOR_SCENES if name.startswith("ur5_")]

_CACHE: dict[str, Scene] = {}


def load_cached(name: str) -> Scene:
    """The built-in scene ``name``, loaded on first use and then shared."""
    if name not in _CACHE:
        _CACHE[name] = Scene.load(name)
    return _CACHE[name]


@pytest.fixture(scope="session")
def scene_by_name():
    """A function ``name -> Scene`` that loads each built-in scene once per session."""
    assert sorted(list_scenes()) == sorted(BUILTIN_SCENES), "systems/ changed: update BUILTIN_SCENES"
    return load_cached


@pytest.fixture(scope="session", params=MANIPULATOR_SCENES)
def scene(request, scene_by_name) -> Scene:
    """Each built-in manipulator scene in turn (tests using it are parametrized over all four)."""
    return scene_by_name(request.param)


@pytest.fixture(scope="session", params=UR5_SCENES)
def ur5_scene(request, scene_by_name) -> Scene:
    """Each UR5 scene in turn (the scenes with an SRDF)."""
    return scene_by_name(request.param)


@pytest.fixture(scope="session")
def arm4(scene_by_name) -> Scene:
    return scene_by_name("arm4_crafted")


@pytest.fixture(scope="session")
def ur5_single(scene_by_name) -> Scene:
    return scene_by_name("ur5_single_cabinet")


def colliding_and_free(scene, seed: int = 0):
    """One configuration in collision and one free configuration of ``scene`` (seeded)."""
    import numpy as np

    rng = np.random.default_rng(seed)
    while True:
        q = scene.sample_uniform(1, rng)[0]
        if not scene.is_free(q):
            return q, scene.sample_free(1, rng)[0]


def grazing_configurations(scene: Scene, rng, n: int, steps: int = 14) -> np.ndarray:
    """Configurations near the boundary of the free space (within 2^-steps of a uniform draw's
    distance: 1e-4 rad for 14 steps): bisected along segments between free and colliding
    configurations (both sides of it, up to ``n`` of each)."""
    q = scene.sample_uniform(8 * n, rng)
    free = scene.is_free(q, exact=True)
    a, b = q[free][:n], q[~free][:n]
    m = min(len(a), len(b))
    a, b = a[:m].copy(), b[:m].copy()
    for _ in range(steps):
        mid = 0.5 * (a + b)
        ok = scene.is_free(mid, exact=True)
        a[ok], b[~ok] = mid[ok], mid[~ok]
    return np.concatenate([a, b])
