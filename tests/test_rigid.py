"""SE(2) rigid robots: configuration handling, geometry against hand-computed distances, FK."""

import math

import numpy as np
import pytest
import torch

from conftest import SE2_MAP_SCENES
from pc_drake.errors import ConfigurationError, SceneError
from pc_drake.scene import Scene
from pc_drake.scene.rigid import se2_pose, wrap_angle, wrap_into_box


def test_wrap_angle():
    assert wrap_angle(4.0) == pytest.approx(4.0 - 2 * math.pi)
    assert wrap_angle(-4.0) == pytest.approx(-4.0 + 2 * math.pi)
    assert wrap_angle(math.pi) == pytest.approx(-math.pi)  # the interval is [-pi, pi)
    assert wrap_angle(0.3 + 6 * math.pi) == pytest.approx(0.3)
    a = np.linspace(-20, 20, 101)
    w = wrap_angle(a)
    assert np.all((w >= -math.pi) & (w < math.pi))
    assert np.allclose(np.cos(w), np.cos(a)) and np.allclose(np.sin(w), np.sin(a))  # same rotation


def test_wrap_into_box_only_touches_periodic_joints():
    q_min, q_max = np.array([-0.5, -0.5, -3.14159]), np.array([0.5, 0.5, 3.14159])
    q = np.array([[0.9, 0.1, 4.0], [0.1, 0.2, 3.1415926], [0.0, 0.0, -7.0]])
    out = wrap_into_box(q, [2], q_min, q_max)
    assert out[0, 0] == 0.9  # x is not an angle: left for the limit check to reject
    assert out[0, 2] == pytest.approx(4.0 - 2 * math.pi)
    assert out[1, 2] == 3.14159  # rounding of the limits: clipped by < 3e-6 rad
    assert out[2, 2] == pytest.approx(-7.0 + 2 * math.pi)
    assert np.all(out[:, 2] >= q_min[2]) and np.all(out[:, 2] <= q_max[2])
    assert q[0, 2] == 4.0  # the input is not modified


@pytest.mark.parametrize("name", SE2_MAP_SCENES)
def test_se2_scene_layout(scene_by_name, name):
    scene = scene_by_name(name)
    assert scene.dof == 3 and scene.joint_names == ["x", "y", "yaw"] and scene.periodic == [2]
    assert scene.coordinate_units == ["m", "m", "rad"] and scene.joint_units == "m/rad"
    assert np.allclose(scene.q_min, [-0.5, -0.5, -3.14159]) and np.allclose(scene.q_max, [0.5, 0.5, 3.14159])
    # a yaw outside the box wraps (same pose); x outside the box is still an error
    q = scene.validate_q([0.1, -0.2, 4.0])
    assert q[2] == pytest.approx(4.0 - 2 * math.pi)
    with pytest.raises(ConfigurationError, match="outside the planning box"):
        scene.validate_q([0.7, 0.0, 0.0])
    # torch kinematics of the planar chain against Drake and against the closed form
    qs = scene.sample_uniform(20, np.random.default_rng(3))
    poses = scene.torch_kinematics(dtype=torch.float64)(torch.as_tensor(qs))
    body = scene.torch_kinematics().body_names.index("body")
    for i in (0, 7, 19):
        drake = scene.body_poses(qs[i])["body"]
        assert np.abs(poses[i, body].numpy() - drake).max() < 1e-9
        assert np.abs(drake - se2_pose(*qs[i])).max() < 1e-9


def test_clearance_matches_hand_computed_distances(scene_by_name):
    # fixed map: 0.14 m squares centred at (0, +-0.25) are the nearest obstacles to the origin
    line = scene_by_name("se2_line_fixed")
    d = line.clearance(np.array([0.0, 0.0, 0.0])).environment[0]
    assert d == pytest.approx(0.25 - 0.07 - 0.005, abs=1e-6)  # line half-width 5 mm
    d = line.clearance(np.array([0.0, 0.0, math.pi / 2])).environment[0]
    assert d == pytest.approx(0.25 - 0.07 - 0.06, abs=1e-6)  # now its half-length 6 cm points at them
    tri = scene_by_name("se2_triangle_fixed")
    d = tri.clearance(np.array([0.0, 0.0, 0.0])).environment[0]
    assert d == pytest.approx(0.25 - 0.07 - 0.0275, abs=1e-5)  # the triangle's half-base 2.75 cm
    # against the east wall (inner face x = 0.5): the apex of the triangle points at it
    d = tri.clearance(np.array([0.4, 0.0, 0.0])).environment[0]
    apex = 0.05 + (0.05 - 0.06) / -3  # apex x relative to the centroid
    assert d == pytest.approx(0.5 - 0.4 - apex, abs=1e-5)
    assert not tri.is_free(np.array([0.47, 0.0, 0.0]))


def test_periodic_joint_errors(tmp_path):
    text = (Scene.load("se2_line_fixed").config.path.read_text())
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace("periodic: [yaw]", "periodic: [theta]"))
    with pytest.raises(SceneError, match="periodic names 'theta'"):
        Scene.load(bad)
    bad.write_text(text.replace("periodic: [yaw]", "periodic: [x]"))
    with pytest.raises(SceneError, match="must span 2 pi"):
        Scene.load(bad)
    bad.write_text(text.replace("periodic: [yaw]", "periodic: yaw"))
    with pytest.raises(SceneError, match="list of joint names"):
        Scene.load(bad)


@pytest.mark.parametrize("name", ["se2_triangle_fixed", "se2_house_toy_car", "se3_house_drone", "manifold_bunny"])
def test_tiny_end_to_end_plan_per_robot_type(scene_by_name, name, tmp_path):
    """Shipped model -> batched plans -> exact check -> top view and meshcat playback."""
    from pc_drake.planning import TimeFieldPlanner, make_test_pairs
    from pc_drake.planning.plots import plot_rigid_paths
    from pc_drake.scene.viewer import SceneViewer

    scene = scene_by_name(name)
    planner = TimeFieldPlanner.load(scene)
    pairs = make_test_pairs(scene, 6, seed=5)
    results = planner.plan_many(pairs.q_start, pairs.q_goal)
    ok = [(i, r) for i, r in enumerate(results) if r.success]
    assert ok, [r.reason for r in results]
    for i, r in ok:
        assert np.allclose(r.path[0], pairs.q_start[i]) and np.allclose(r.path[-1], pairs.q_goal[i])
        assert scene.check_path(r.path).free
    path = ok[0][1].path
    if scene.surface is None:
        png = plot_rigid_paths(scene, [path], tmp_path / "top.png", footprints=4)
        assert png.stat().st_size > 10_000
    viewer = SceneViewer(scene)
    assert viewer.animate(path) >= 1.0
    assert "set_animation" in viewer.save_html(tmp_path / "motion.html").read_text()


def test_se3_orientation_parameterization_and_interpolation(scene_by_name):
    from pc_drake.scene.rigid import rotation_angle, rpy_rotation, se3_pose

    scene = scene_by_name("se3_house_drone")
    assert scene.joint_names == ["x", "y", "z", "yaw", "pitch", "roll"] and scene.periodic == [3]
    assert np.allclose(scene.q_min[3:], [-3.14159, -math.pi / 2, -math.pi / 2], atol=1e-5)
    assert scene.validate_q([5.0, 4.0, 1.0, -4.0, 0.2, 0.1])[3] == pytest.approx(-4.0 + 2 * math.pi)
    rng = np.random.default_rng(11)
    for q in scene.sample_uniform(10, rng):  # the joint chain is Rz(yaw) Ry(pitch) Rx(roll)
        assert np.abs(scene.body_poses(q)["body"] - se3_pose(*q)).max() < 1e-9
    # a segment interpolated in the angles (as the path check does) turns smoothly: each step
    # rotates by at most the sum of its angle steps, and the midpoint is the angles' midpoint
    a, b = np.array([2.0, 2.0, 1.0, -2.5, -1.2, 0.8]), np.array([6.0, 5.0, 1.5, 2.9, 1.3, -1.4])
    dense, _ = scene.densify(np.stack([a, b]))
    rots = [scene.body_poses(q)["body"][:3, :3] for q in dense]
    steps = np.abs(np.diff(dense[:, 3:], axis=0)).sum(axis=1)  # composed rotations: the L1 step bounds the turn
    turns = np.array([rotation_angle(r0, r1) for r0, r1 in zip(rots[:-1], rots[1:])])
    assert np.all(turns <= steps + 1e-9) and turns.max() < 0.05
    mid = dense[len(dense) // 2]
    assert np.allclose(rots[len(dense) // 2], rpy_rotation(*mid[3:]), atol=1e-9)
    assert rotation_angle(rpy_rotation(0.3, 0.0, 0.0), rpy_rotation(0.3 + 2 * math.pi, 0.0, 0.0)) < 1e-6
