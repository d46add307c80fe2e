"""Constraint-manifold planning: the speed model, the bunny surface, fast vs exact distance."""

import math

import numpy as np
import pytest

from pc_drake.errors import SceneError
from pc_drake.scene import Scene
from pc_drake.scene.manifold import ManifoldSurface, bunny_mesh, manifold_speed, sample_surface


def test_manifold_speed_model():
    d_max, beta = 0.1, 0.3
    assert manifold_speed(0.0, d_max, beta) == 1.0
    assert manifold_speed(d_max, d_max, beta) == pytest.approx(math.exp(-1 / beta))
    assert manifold_speed(5.0, d_max, beta) == pytest.approx(math.exp(-1 / beta))  # clipped at d_max
    assert manifold_speed(-0.05, d_max, beta) == manifold_speed(0.05, d_max, beta)
    d = np.linspace(0, 0.2, 50)
    s = manifold_speed(d, d_max, beta)
    assert np.all(np.diff(s) <= 1e-15)  # slower away from the surface
    assert s[10] == pytest.approx(math.exp(-(d[10] ** 2) / (beta * d_max**2)))


def test_bunny_mesh_is_closed_deterministic_and_bunny_sized():
    mesh = bunny_mesh()  # the shipped resolution (subdivision 5): coarser ones miss the thin ears
    assert mesh.is_watertight and mesh.euler_number == 2  # closed, genus 0
    assert np.array_equal(bunny_mesh(subdivisions=3).vertices, bunny_mesh(subdivisions=3).vertices)
    lo, hi = mesh.bounds
    assert hi[2] > 0.4  # the ears stand up above the head (0.24)
    assert np.all(hi - lo < 0.8) and np.all(hi - lo > 0.3)


def test_fast_distance_matches_exact():
    surface = ManifoldSurface(bunny_mesh(subdivisions=3), d_max=0.1, beta=0.3, samples=50_000)
    rng = np.random.default_rng(0)
    on = sample_surface(surface.mesh, 100, seed=5)
    normals_off = rng.normal(size=(100, 3))
    points = np.concatenate([on, on + 0.08 * normals_off / np.linalg.norm(normals_off, axis=1, keepdims=True)])
    fast, exact = surface.distance(points), surface.exact_distance(points)
    assert np.abs(fast - exact).max() < 2e-3
    assert np.mean(np.abs(fast - exact) < 1e-9) > 0.9  # mostly the very same triangle
    assert np.all(fast >= exact - 1e-9)  # a nearest sample is never nearer than the surface
    far = surface.distance(np.array([[2.0, 0.0, 0.0]]))
    assert far[0] == pytest.approx(0.12)  # beyond 1.2 d_max: reported as the bound (same speed)


def test_manifold_scene(scene_by_name):
    scene = scene_by_name("manifold_bunny")
    assert scene.dof == 3 and scene.surface is not None
    on = sample_surface(scene.surface.mesh, 50, seed=1)
    assert np.all(scene.speed(on) > 0.97)
    lo, hi = scene.speed_range()
    assert lo == pytest.approx(math.exp(-1 / 0.3)) and hi == 1.0
    corner = scene.q_max.copy()
    assert scene.speed(corner)[0] == pytest.approx(lo)
    assert np.allclose(scene.end_effector_positions(on), on)  # the point robot's body origin is q
    assert scene.is_free(scene.sample_uniform(50, np.random.default_rng(2))).all()  # nothing to hit


@pytest.mark.parametrize("edit, message", [
    (("speed_model: manifold", "speed_model: surface"), "must be 'clearance' or 'manifold'"),
    (("  manifold_mesh: package://pc_drake/environments/bunny.obj\n", ""), "needs planning.manifold_mesh"),
    (("manifold_beta: 0.3", "manifold_beta: -1"), "manifold_beta must be a positive"),
    (("package://pc_drake/environments/bunny.obj", "missing.obj"), "cannot read the manifold mesh"),
])
def test_manifold_scene_errors(tmp_path, edit, message):
    text = Scene.load("manifold_bunny").config.path.read_text()
    assert edit[0] in text
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace(*edit))
    with pytest.raises(SceneError, match=message):
        Scene.load(bad)
