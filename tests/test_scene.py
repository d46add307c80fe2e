"""The scene layer against Drake, for every built-in scene.

The checks compare the scene's answers with a second, independent source wherever
one exists: the boolean collision checker against exact clearances, the clearances
against a direct SceneGraph query, torch kinematics against Drake's body poses.
"""

from __future__ import annotations

import dataclasses
import itertools
import re
import time
import zlib

import numpy as np
import pytest
import torch

from pc_drake.errors import ConfigurationError
from pc_drake.scene import Scene, load_scene_config, speed_from_distance
from pc_drake.scene.path_check import drake_early_stop_free
from pc_drake.scene import clearance as clearance_module

TOL = 1e-6


def rng_for(scene: Scene, salt: str = "") -> np.random.Generator:
    """A generator seeded from the scene's name, so every scene gets its own stable draws."""
    return np.random.default_rng(zlib.crc32(f"{scene.name}/{salt}".encode()))


def free_by_clearance(scene: Scene, clear) -> np.ndarray:
    """The definition of "free" from the module docstring, evaluated on exact clearances."""
    return (clear.environment >= scene.d_min) & (clear.self >= 0.0)


# --------------------------------------------------------------------------- 1
def test_clearance_sign_agrees_with_collision_checker(scene):
    q = scene.sample_uniform(200, rng_for(scene, "sign"))
    free = scene.is_free(q)
    clear = scene.clearance(q, workers=1)
    predicted = free_by_clearance(scene, clear)
    near_threshold = (np.abs(clear.environment - scene.d_min) < TOL) | (np.abs(clear.self) < TOL)
    disagree = (free != predicted) & ~near_threshold
    assert not disagree.any(), (
        f"{disagree.sum()} configurations disagree, e.g. q={q[disagree][0]}, "
        f"env={clear.environment[disagree][0]}, self={clear.self[disagree][0]}, free={free[disagree][0]}"
    )
    # The draw must exercise both outcomes, or the agreement says nothing.
    assert free.any() and (~free).any()
    # One configuration at a time goes through a different checker call.
    for i in range(5):
        assert scene.is_free(q[i]) == bool(free[i])


# --------------------------------------------------------------------------- 2
class _DirectEnvironmentClearance:
    """Robot-environment clearance from SceneGraph's pairwise signed distances, no checker."""

    def __init__(self, scene: Scene):
        plant = scene.plant
        self.plant = plant
        self.diagram = scene.diagram
        self.context = self.diagram.CreateDefaultContext()
        self.plant_context = plant.GetMyMutableContextFromRoot(self.context)
        self.scene_graph = self.diagram.scene_graph()
        self.sg_context = self.scene_graph.GetMyContextFromRoot(self.context)
        # BodyIndex hashes by identity: compare plain ints.
        self.robot = {int(i) for i in plant.GetBodyIndices(scene.robot_instance)}
        self.world_welded = {int(b.index()) for b in plant.GetBodiesWeldedTo(plant.world_body())}

    def __call__(self, q: np.ndarray, influence: float) -> float:
        self.plant.SetPositions(self.plant_context, q)
        query = self.scene_graph.get_query_output_port().Eval(self.sg_context)
        inspector = query.inspector()
        best = np.inf
        for pair in query.ComputeSignedDistancePairwiseClosestPoints(influence):
            a = int(self.plant.GetBodyFromFrameId(inspector.GetFrameId(pair.id_A)).index())
            b = int(self.plant.GetBodyFromFrameId(inspector.GetFrameId(pair.id_B)).index())
            if (a in self.robot) == (b in self.robot):
                continue  # robot-robot (self) or environment-environment
            if a in self.world_welded and b in self.world_welded:
                continue  # e.g. the robot's fixed base on the table: never changes
            best = min(best, pair.distance)
        return min(best, influence)


@pytest.mark.parametrize("influence", [0.5, 0.05])
def test_environment_clearance_matches_direct_scene_graph_query(scene, influence):
    direct = _DirectEnvironmentClearance(scene)
    q = scene.sample_uniform(20, rng_for(scene, f"direct{influence}"))
    expected = np.array([direct(qi, influence) for qi in q])
    got = scene.clearance(q, influence=influence, workers=1).environment
    np.testing.assert_allclose(got, expected, atol=TOL, rtol=0)
    # Meaningful only if some configurations are within the influence distance.
    assert (expected < influence).any()


# --------------------------------------------------------------------------- 3
def test_torch_kinematics_matches_drake_body_poses(scene):
    kin = scene.torch_kinematics(dtype=torch.float64)
    q = scene.sample_uniform(10, rng_for(scene, "fk"))
    poses = kin(torch.as_tensor(q)).numpy()
    assert poses.shape == (len(q), len(kin.body_names), 4, 4)
    for i, qi in enumerate(q):
        drake_poses = scene.body_poses(qi)
        assert sorted(drake_poses) == sorted(kin.body_names)
        for j, name in enumerate(kin.body_names):
            np.testing.assert_allclose(poses[i, j], drake_poses[name], atol=TOL, rtol=0, err_msg=f"{name} at q={qi}")


# --------------------------------------------------------------------------- 4
def test_normalization_round_trip_and_box_corners(scene):
    q = scene.sample_uniform(50, rng_for(scene, "norm"))
    x = scene.to_normalized(q)
    assert np.all(np.abs(x) <= 0.5 + 1e-12)
    np.testing.assert_allclose(scene.from_normalized(x), q, atol=1e-12, rtol=0)
    np.testing.assert_allclose(scene.to_normalized(scene.from_normalized(x)), x, atol=1e-12, rtol=0)
    corners = np.array(list(itertools.product(*zip(scene.q_min, scene.q_max))))
    signs = np.array(list(itertools.product((-0.5, 0.5), repeat=scene.dof)))
    np.testing.assert_allclose(scene.to_normalized(corners), signs, atol=1e-12, rtol=0)
    np.testing.assert_allclose(scene.from_normalized(signs), corners, atol=1e-12, rtol=0)
    np.testing.assert_allclose(scene.to_normalized(scene.q_center), 0.0, atol=1e-12)


# --------------------------------------------------------------------------- 5
def test_sample_free_is_free_and_inside_the_box(scene):
    q = scene.sample_free(64, rng_for(scene, "free"))
    assert q.shape == (64, scene.dof)
    assert np.all(q >= scene.q_min) and np.all(q <= scene.q_max)
    assert np.all(scene.is_free(q))
    clear = scene.clearance(q, workers=1)
    assert np.all(clear.environment >= scene.d_min - TOL) and np.all(clear.self >= -TOL)
    assert len(np.unique(q, axis=0)) == len(q)


def test_sample_pairs_is_deterministic_given_the_seed(scene):
    start_a, goal_a = scene.sample_pairs(8, np.random.default_rng(123))
    start_b, goal_b = scene.sample_pairs(8, np.random.default_rng(123))
    start_c, _ = scene.sample_pairs(8, np.random.default_rng(124))
    assert start_a.shape == goal_a.shape == (8, scene.dof)
    np.testing.assert_array_equal(start_a, start_b)
    np.testing.assert_array_equal(goal_a, goal_b)
    assert not np.array_equal(start_a, start_c)
    assert not np.any(np.all(start_a == goal_a, axis=1))
    assert np.all(scene.is_free(start_a)) and np.all(scene.is_free(goal_a))


# --------------------------------------------------------------------------- 6
_PAIRS: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}


def _colliding_and_free_pairs(scene: Scene):
    """Random free (start, goal) pairs and whether each straight segment collides (cached per scene)."""
    if scene.name not in _PAIRS:
        starts, goals = scene.sample_pairs(24, rng_for(scene, "pairs"))
        _PAIRS[scene.name] = starts, goals, scene.segment_collides(starts, goals)
    starts, goals, collides = _PAIRS[scene.name]
    assert collides.any(), "no sampled straight segment passes through an obstacle"
    return starts, goals, collides


def test_check_path_finds_the_obstacle_on_a_colliding_segment(scene):
    starts, goals, collides = _colliding_and_free_pairs(scene)
    i = int(np.flatnonzero(collides)[0])
    a, b = starts[i], goals[i]
    result = scene.check_path(np.stack([a, b]))
    assert not result.free
    assert result.segment == 0
    samples, _ = scene.densify(np.stack([a, b]))
    assert result.num_checked == len(samples)
    # The reported sample is the first one that is not free, by exact clearance.
    clear = scene.clearance(samples[: result.first_collision + 1], workers=1)
    ok = free_by_clearance(scene, clear)
    assert result.first_collision > 0  # the start itself is free
    assert np.all(ok[:-1]) and not ok[-1]

    # Insert the last free sample as a waypoint: the collision moves to segment 1.
    waypoint = samples[result.first_collision - 1]
    result2 = scene.check_path(np.stack([a, waypoint, b]))
    assert not result2.free and result2.segment == 1

    # Both path checks agree with segment_collides on every sampled pair.
    for k in range(6):
        assert scene.check_path(np.stack([starts[k], goals[k]])).free == (not collides[k])


def test_check_path_passes_a_free_segment(scene):
    starts, goals, collides = _colliding_and_free_pairs(scene)
    if collides.all():
        pytest.skip("every sampled segment collides in this scene")
    i = int(np.flatnonzero(~collides)[0])
    result = scene.check_path(np.stack([starts[i], goals[i]]))
    assert result.free and result.first_collision is None and result.segment is None
    assert result.num_checked > 2


def test_coarse_to_fine_paths_free_equals_the_full_check(scene, monkeypatch):
    rng = rng_for(scene, "paths_free")
    free_q = scene.sample_free(12, rng)
    paths = [np.stack([free_q[i], free_q[(i + 1) % 12], free_q[(i + 5) % 12]]) for i in range(12)]
    paths += [np.stack([free_q[i], free_q[i]]) for i in range(2)]  # degenerate: one point repeated
    expect = np.array([scene.check_path(p).free for p in paths])
    calls = []
    original = scene.is_free
    monkeypatch.setattr(scene, "is_free", lambda q, **kw: calls.append(len(q)) or original(q, **kw))
    for stride in (1, 3, 16):
        calls.clear()
        np.testing.assert_array_equal(scene.paths_free(paths, first_stride=stride), expect)
        total = sum(len(scene.densify(p)[0]) for p in paths)
        assert sum(calls) <= total  # never more samples than the full check
    assert (~expect).any() and sum(calls) < total  # colliding paths stop early
    assert scene.paths_free([]).shape == (0,)
    with pytest.raises(ConfigurationError):
        scene.paths_free(paths, first_stride=0)


def test_early_stop_asks_drake_only_up_to_a_paths_first_collision():
    # a plain function of samples: "free" where x < 0.5; "certified" where x < 0.2
    rng = np.random.default_rng(3)
    samples = [rng.random((int(n), 1)) for n in rng.integers(1, 40, 60)] + [np.zeros((0, 1))]
    asked = []

    def drake_free(q):
        asked.append(len(q))
        return q[:, 0] < 0.5

    ok = drake_early_stop_free(samples, lambda q: q[:, 0] < 0.2, drake_free)
    np.testing.assert_array_equal(ok, [bool((x[:, 0] < 0.5).all()) for x in samples])
    uncertified = sum(int((x[:, 0] >= 0.2).sum()) for x in samples)
    assert sum(asked) < uncertified  # colliding paths stopped early
    free_paths = [x for x in samples if (x[:, 0] < 0.5).all()]
    assert all(drake_early_stop_free(free_paths, lambda q: q[:, 0] < 0.2, drake_free))
    assert drake_early_stop_free([], lambda q: q, drake_free).shape == (0,)


@pytest.mark.parametrize("resolution", [None, 0.05, 0.3])
def test_densify_respects_the_resolution(scene, resolution):
    rng = rng_for(scene, f"densify{resolution}")
    path = scene.sample_uniform(4, rng)
    path[2] = path[1]  # a zero-length segment must not break anything
    res = scene.path_resolution if resolution is None else resolution
    samples, segs = scene.densify(path, resolution)
    steps = np.linalg.norm(np.diff(samples, axis=0), axis=1)
    assert np.all(steps <= res + 1e-12)
    np.testing.assert_array_equal(samples[0], path[0])
    np.testing.assert_allclose(samples[-1], path[-1], atol=1e-12)
    for waypoint in path:  # every waypoint is itself a sample
        assert np.min(np.linalg.norm(samples - waypoint, axis=1)) < 1e-12
    assert np.all(np.diff(segs) >= 0) and segs[0] == 0 and segs[-1] == len(path) - 2
    # No needless over-sampling: each segment uses the fewest steps that fit.
    expected = 1 + sum(max(1, int(np.ceil(np.linalg.norm(b - a) / res))) for a, b in zip(path[:-1], path[1:]))
    assert len(samples) == expected
    with pytest.raises(ConfigurationError):
        scene.densify(path, 0.0)
    pieces, owner = [path[:1]], [[0]]  # the batched expression against a plain loop over segments
    for i, (a, b) in enumerate(zip(path[:-1], path[1:])):
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / res)))
        pieces.append(a + (np.arange(1, n + 1)[:, None] / n) * (b - a))
        owner.append([i] * n)
    np.testing.assert_array_equal(samples, np.concatenate(pieces))
    np.testing.assert_array_equal(segs, np.concatenate(owner))
    one, one_seg = scene.densify(path[:1], resolution)
    np.testing.assert_array_equal(one, path[:1])
    assert one_seg.tolist() == [0]
    none, none_seg = scene.densify(path[:0], resolution)
    assert none.shape == (0, scene.dof) and none_seg.shape == (0,)
    far = path[:2].copy()
    far[1, 0] = 1e12  # a typo in a waypoint: a clear error, not 1e14 samples
    for bad in (far, np.where(np.arange(scene.dof) == 0, np.nan, path[:2])):
        with pytest.raises(ConfigurationError):
            scene.densify(bad, resolution)


# --------------------------------------------------------------------------- 7
def test_speed_follows_the_clearance_model(scene):
    q = scene.sample_uniform(200, rng_for(scene, "speed"))
    speed = scene.speed(q, workers=1)
    assert speed.shape == (len(q),)
    assert np.all(speed >= scene.d_min / scene.d_max - 1e-12) and np.all(speed <= 1.0 + 1e-12)
    clear = scene.clearance(q, workers=1)
    no_self = clear.self >= 0
    assert no_self.any()
    expected = np.clip(clear.environment, scene.d_min, scene.d_max) / scene.d_max
    np.testing.assert_allclose(speed[no_self], expected[no_self], atol=TOL, rtol=0)
    np.testing.assert_allclose(speed[~no_self], scene.d_min / scene.d_max, atol=1e-12)
    # The model saturates: near obstacles it is slow, and it never exceeds 1.
    assert speed.min() == pytest.approx(scene.d_min / scene.d_max)
    np.testing.assert_allclose(speed_from_distance(torch.as_tensor(clear.environment), scene.d_min, scene.d_max)
                               .numpy(), expected)


# --------------------------------------------------------------------------- 8
def test_parallel_clearance_equals_serial(scene_by_name, monkeypatch):
    scene = scene_by_name("ur5_dual_cabinet")
    n = clearance_module.PARALLEL_THRESHOLD + 500
    q = scene.sample_uniform(n, rng_for(scene, "parallel"))
    serial = scene.clearance(q, workers=1)

    # The in-process computation is now off limits: only the worker processes may answer.
    def no_serial(*args, **kwargs):
        raise AssertionError("workers=2 on a large batch must not run in-process")

    monkeypatch.setattr(scene, "_clearance_serial", no_serial)
    start = time.perf_counter()
    parallel = scene.clearance(q, workers=2)
    elapsed = time.perf_counter() - start
    np.testing.assert_array_equal(parallel.environment, serial.environment)
    np.testing.assert_array_equal(parallel.self, serial.self)
    assert elapsed < 30.0, f"parallel clearance took {elapsed:.1f} s"


# --------------------------------------------------------------------------- 9
def _body(scene: Scene, name: str, instance: str | None = None):
    plant = scene.plant
    model = scene.robot_instance if instance is None else plant.GetModelInstanceByName(instance)
    return plant.GetBodyByName(name, model)


def test_ur5_srdf_filters_the_welded_end_effector(ur5_scene, scene_by_name):
    scene = ur5_scene
    assert scene.disabled_pairs, "the UR5 SRDF disables collision pairs"
    assert ("wrist_2_link", "wrist_3_link") in scene.disabled_pairs
    wrist_2, ee_link = _body(scene, "wrist_2_link"), _body(scene, "ee_link")
    assert scene.checker.IsCollisionFilteredBetween(wrist_2, ee_link)
    # ...and it is the SRDF that filters it: the same scene without one does not.
    config = load_scene_config(scene.config.path, scene.name)
    bare = Scene(dataclasses.replace(config, robot=dataclasses.replace(config.robot, srdf=None)))
    assert bare.disabled_pairs == []
    assert not bare.checker.IsCollisionFilteredBetween(_body(bare, "wrist_2_link"), _body(bare, "ee_link"))

    # The SRDF changes robot-robot pairs only, never the robot against the environment.
    plant = scene.plant
    robot = {int(i) for i in plant.GetBodyIndices(scene.robot_instance)}
    with_srdf, without = scene.checker.GetFilteredCollisionMatrix(), bare.checker.GetFilteredCollisionMatrix()
    changed = np.argwhere(with_srdf != without)
    assert len(changed) > 0
    for i, j in changed:
        assert int(i) in robot and int(j) in robot, f"SRDF changed the filter of body pair ({i}, {j})"
    assert not scene.checker.IsCollisionFilteredBetween(_body(scene, "shoulder_link"), _body(scene, "base", "floor"))
    assert not scene.checker.IsCollisionFilteredBetween(_body(scene, "wrist_3_link"), _body(scene, "base", "cabinet"))


def test_srdf_pair_filters_the_welded_groups_on_both_sides(scene_by_name, tmp_path):
    """A pair names one link of each welded group, in either order; the filter covers both groups."""
    srdf = tmp_path / "one_pair.srdf"
    srdf.write_text('<robot name="ur5"><disable_collisions link1="ee_link" link2="wrist_1_link" reason="test"/></robot>')
    config = load_scene_config(scene_by_name("ur5_single_cabinet").config.path, "ur5_single_cabinet")
    scene = Scene(dataclasses.replace(config, robot=dataclasses.replace(config.robot, srdf=str(srdf))))
    assert scene.disabled_pairs == [("ee_link", "wrist_1_link")]
    wrist_1 = _body(scene, "wrist_1_link")
    for name in ("ee_link", "wrist_3_link"):  # wrist_3_link only through its weld to ee_link
        assert scene.checker.IsCollisionFilteredBetween(_body(scene, name), wrist_1), name
    assert not scene.checker.IsCollisionFilteredBetween(_body(scene, "forearm_link"), _body(scene, "wrist_3_link"))


def test_crafted_arms_have_no_srdf(scene_by_name):
    for name in ("arm4_crafted", "arm6_crafted"):
        assert scene_by_name(name).disabled_pairs == []


# -------------------------------------------------------------------- extras
def test_validate_q_rejects_bad_configurations(scene):
    q = scene.q_center
    assert scene.validate_q(q).shape == (scene.dof,)
    bad = [
        np.zeros(scene.dof + 1),
        np.r_[q[:-1], np.nan],
        np.r_[q[:-1], np.inf],
        np.r_[q[:-1], scene.q_max[-1] + 0.1],
        ["a"] * scene.dof,
    ]
    for value in bad:
        with pytest.raises(ConfigurationError):
            scene.validate_q(value)
    scene.validate_q(np.r_[q[:-1], scene.q_max[-1] + 0.1], check_limits=False)


@pytest.mark.parametrize("name", ["arm4_crafted", "ur5_dual_cabinet", "se2_line_cluttered"])
def test_validate_q_fast_path_agrees_with_the_full_validation(scene_by_name, name):
    """The compiled check of float arrays (``validate_q``'s fast path) accepts, returns and rejects
    exactly what the full validation (``_validate_slow``) does, with its message, rows and batches
    (a periodic yaw too: the SE(2) map)."""
    scene = scene_by_name(name)
    rng = rng_for(scene, "validate")
    lo, span = scene.q_min, scene.q_span
    cases = [lo + rng.random(scene.dof) * span, lo + rng.random((5, scene.dof)) * span, scene.q_min.copy(),
             scene.q_max + 0.5e-9, np.zeros((0, scene.dof))]
    for k in range(30):  # one bad entry (outside by a little or a lot, NaN, inf) in a random place
        batch = lo + rng.random((3, scene.dof)) * span
        i, j = rng.integers(3), rng.integers(scene.dof)
        batch[i, j] = [scene.q_max[j] + 1e-6, scene.q_min[j] - 2.0, np.nan, -np.inf][k % 4]
        cases += [batch, batch[i].copy()]
    if scene.periodic:  # a yaw given a turn or two outside the box wraps into it
        j = scene.periodic[0]
        for turns in (-2, 1):
            wrapped = lo + rng.random((2, scene.dof)) * span
            wrapped[:, j] += turns * 2 * np.pi
            cases.append(wrapped)
    for value in cases:
        for limits in (True, False):
            try:
                want = scene._validate_slow(value, "q", limits)
            except ConfigurationError as e:
                with pytest.raises(ConfigurationError, match=re.escape(str(e))):
                    scene.validate_q(value, name="q", check_limits=limits)
                continue
            got = scene.validate_q(value, name="q", check_limits=limits)
            assert got.shape == want.shape and np.array_equal(got, want)
            assert got is not value  # a copy: the caller's array is never the one returned


def test_hash_is_stable_and_distinct(scene_by_name):
    hashes = {name: scene_by_name(name).hash for name in
              ("arm4_crafted", "arm6_crafted", "ur5_dual_cabinet", "ur5_single_cabinet")}
    assert len(set(hashes.values())) == 4
    assert all(len(h) == 16 for h in hashes.values())
    assert Scene.load("arm4_crafted").hash == hashes["arm4_crafted"]


@pytest.mark.parametrize(
    "name",
    [
        "arm4_crafted",
        "arm6_crafted",
        "ur5_dual_cabinet",
        "ur5_single_cabinet",
    ],
)
def test_robot_visual_meshes_are_drawable_by_meshcat(scene_by_name, name):
    """Drake 1.51's Meshcat draws .obj, .gltf and .dae meshes; anything else (.glb, .stl) is sent but ignored."""
    from pydrake.geometry import Mesh, Role

    scene = scene_by_name(name)
    plant = scene.plant
    inspector = scene.diagram.scene_graph().model_inspector()
    undrawable = []
    for index in plant.GetBodyIndices(scene.robot_instance):
        frame = plant.GetBodyFrameIdOrThrow(index)
        for gid in inspector.GetGeometries(frame, Role.kIllustration):
            shape = inspector.GetShape(gid)
            if isinstance(shape, Mesh) and shape.extension() not in (".obj", ".gltf", ".dae"):
                undrawable.append(f"{plant.get_body(index).name()}: {shape.extension()}")
    assert not undrawable, undrawable


def test_narrow_phase_failures_count_as_collisions(arm4, monkeypatch):
    """Drake's FCL narrow phase can throw on near-touching shapes (seen in an RRT* run:
    "The origin is outside of the polytope by 7.97e-15 ..."). That exact configuration cannot
    be reproduced on demand, so the checker is wrapped to throw for one configuration."""
    import numpy as np

    real = arm4.checker
    bad = arm4.sample_free(3, np.random.default_rng(0))
    monkeypatch.setattr(arm4, "certificates", False)  # Drake's own answers (certified ones skip Drake)

    class Throwing:
        def __getattr__(self, name):
            return getattr(real, name)

        def CheckConfigCollisionFree(self, q):
            if np.allclose(q, bad[1]):
                raise RuntimeError("validateNearestFeatureOfPolytopeBeingEdge(): The origin is outside")
            return real.CheckConfigCollisionFree(q)

        def CheckConfigsCollisionFree(self, qs, parallelize=True):
            if any(np.allclose(q, bad[1]) for q in qs):
                raise RuntimeError("validateNearestFeatureOfPolytopeBeingEdge(): The origin is outside")
            return real.CheckConfigsCollisionFree(qs, parallelize=parallelize)

        def CalcRobotClearance(self, q, influence):
            if np.allclose(q, bad[1]):
                raise RuntimeError("validateNearestFeatureOfPolytopeBeingEdge(): The origin is outside")
            return real.CalcRobotClearance(q, influence)

    monkeypatch.setattr(arm4, "checker", Throwing())
    before = arm4.narrow_phase_failures
    assert list(arm4.is_free(bad)) == [True, False, True]
    assert arm4.is_free(bad[1]) is False
    clear = arm4.clearance(bad, workers=1)
    assert clear.environment[1] == 0.0 and clear.environment[0] > 0.0
    assert arm4.narrow_phase_failures == before + 3
