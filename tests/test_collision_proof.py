"""Collision proofs against Drake: a configuration proved not free is in collision (or closer than
the padding) by Drake's own check on random configurations, and on configurations grazing the
boundary except where Drake's own distance is off on the boundary itself (the proof is then the
stricter verdict); the witness points lie in the robot's shapes; path checks that use the proofs give
the dense exact check's verdict on every path."""

from __future__ import annotations

import numpy as np
import pytest

from pc_drake.scene.certify import Certifier
from pc_drake.scene.collision_proof import CollisionProver, witness_points
from tests.conftest import grazing_configurations

SCENES = ["arm4_crafted", "arm6_crafted", "ur5_single_cabinet", "ur5_dual_cabinet", "panda_cabinet", "se2_house_piano",
          "se2_line_cluttered", "se3_apartment_bird"]


def _prover(scene) -> CollisionProver:
    cert = Certifier.for_scene(scene)
    assert cert is not None
    return CollisionProver(scene, cert)


@pytest.mark.parametrize("name", SCENES)
def test_proved_configurations_are_not_free_by_drake(scene_by_name, name):
    scene = scene_by_name(name)
    prover = _prover(scene)
    rng = np.random.default_rng(0)
    # grazing to 1e-9 of a draw's distance: well inside the proofs' 1e-5 m tolerance at every link
    q = np.concatenate([scene.sample_uniform(2000, rng), grazing_configurations(scene, rng, 300, steps=32)])
    proved = prover.proves_collision(q)
    drake = np.asarray(scene.is_free(q, exact=True))
    # a proof may be stricter than Drake only on the boundary itself, where Drake's own distance is off
    # by more than the proofs' tolerance (its box distances are not exact): Drake's clearance beyond the
    # padding there is below a tenth of a millimetre (seen: 7e-11 m, one configuration of arm4)
    for i in np.nonzero(proved & drake)[0]:
        assert float(np.min(scene.checker.CalcRobotClearance(q[i], 0.05).distances())) < 1e-4
    assert (proved & drake).sum() <= 2
    assert not np.any(proved[:2000] & drake[:2000])  # never on the uniform draws
    # and the proofs are not vacuous: most colliding configurations need no Drake check
    assert proved[~drake].mean() > 0.5


@pytest.mark.parametrize("name", ["arm4_crafted", "ur5_single_cabinet", "panda_cabinet", "se2_house_piano"])
def test_witness_points_lie_in_the_shapes(scene_by_name, name):
    """Each shape's witness points are in its solid (meshes: on Drake's convex hull)."""
    from pydrake.geometry import Role

    from pc_drake.sadf.shapes import shape_mesh

    scene = scene_by_name(name)
    inspector = scene.diagram.scene_graph().model_inspector()
    checked = 0
    for body in scene.plant.GetBodyIndices(scene.robot_instance):
        frame = scene.plant.GetBodyFrameIdIfExists(body)
        for g in inspector.GetGeometries(frame, Role.kProximity) if frame is not None else []:
            shape = inspector.GetShape(g)
            pts = witness_points(shape)
            mesh = shape_mesh(shape)  # a convex shape (meshes as Drake's hull), in the shape's frame
            # inside every face plane of the convex shape (a primitive's mesh is finely tessellated:
            # its curved surface lies outside the flat faces by a little)
            normals, offsets = mesh.face_normals, np.einsum("fi,fi->f", mesh.face_normals, mesh.triangles[:, 0])
            slack = 1e-9 if not hasattr(shape, "radius") else 1e-2 * shape.radius()
            assert (pts @ normals.T - offsets).max() <= slack, type(shape).__name__
            checked += len(pts)
    assert checked > 20


@pytest.mark.parametrize("name", ["arm6_crafted", "ur5_dual_cabinet", "se2_house_piano"])
def test_path_checks_with_proofs_give_the_dense_verdict(scene_by_name, name):
    """Straight segments between random and grazing configurations: ``paths_free`` (certificates,
    proofs, Drake early stop) against every densified sample asked of Drake."""
    scene = scene_by_name(name)
    rng = np.random.default_rng(5)
    qs, qg = scene.sample_pairs(60, rng)
    near = grazing_configurations(scene, rng, 40)
    steps = rng.normal(size=near.shape)
    ends = np.clip(near + steps * (20 * scene.path_resolution / np.linalg.norm(steps, axis=1, keepdims=True)),
                   scene.q_min, scene.q_max)
    paths = [np.stack([a, b]) for a, b in zip(np.r_[qs, near], np.r_[qg, ends])]
    was = scene.certificates, scene.collision_proofs
    try:
        assert scene.enable_certificates()
        scene.collision_proofs = True  # as the planner sets it by default
        prover, hits = scene.prover, []
        original = prover.proves_collision
        prover.proves_collision = lambda q: (lambda out: (hits.append(int(out.sum())), out)[1])(original(q))
        fast = scene.paths_free(paths)
        middle = scene.paths_free(paths, middle_first=True)
        scene.middle_probes = 0  # the middle alone first
        middle_alone = scene.paths_free(paths, middle_first=True)
        scene.middle_probes = 16  # more probes than a short segment has samples
        many = scene.paths_free(paths, middle_first=True)
        del scene.middle_probes
        # a path whose one segment is proved already has no middle left to try
        assert scene.paths_free(paths[:1], proven_segments=[0], middle_first=True).tolist() == [True]
        one = np.array([scene.check_path(p).free for p in paths])
        del prover.proves_collision
    finally:
        scene.enable_certificates(was[0])
        scene.collision_proofs = was[1]
    dense = np.array([bool(np.all(scene.is_free(scene.densify(p)[0], exact=True))) for p in paths])
    np.testing.assert_array_equal(fast, dense)
    np.testing.assert_array_equal(middle, dense)
    np.testing.assert_array_equal(middle_alone, dense)
    np.testing.assert_array_equal(many, dense)
    np.testing.assert_array_equal(one, dense)
    assert 0 < dense.sum() < len(paths) and sum(hits) > 0  # the checks used the proofs


def test_robot_robot_proofs_prove_contacts_between_the_arms(scene_by_name):
    """On the dual arm, points of one arm inside the other's shapes prove configurations that no
    environment proof reaches (and Drake agrees with every one of them)."""
    scene = scene_by_name("ur5_dual_cabinet")
    prover = _prover(scene)
    rng = np.random.default_rng(6)
    q = scene.sample_uniform(3000, rng)
    both = prover.proves_collision(q)
    pairs = prover._pairs
    try:
        prover._pairs = tuple(x[:0] for x in pairs)  # the environment proofs alone
        env_only = prover.proves_collision(q)
    finally:
        prover._pairs = pairs
    drake = np.asarray(scene.is_free(q, exact=True))
    assert not np.any(both & drake)
    assert (both & ~env_only).sum() >= 20


def test_probe_indices_take_the_middle_and_the_middles_of_equal_stretches():
    """``probe_indices``: the middle first, then ``k`` more evenly spread, all within the path."""
    from pc_drake.scene.path_check import probe_indices

    assert probe_indices(0, 4).tolist() == []
    assert probe_indices(1, 4).tolist() == [0] * 5
    assert probe_indices(9, 0).tolist() == [4]
    assert probe_indices(80, 4).tolist() == [40, 10, 30, 50, 70]
    for n in range(1, 40):
        idx = probe_indices(n, 4)
        assert idx[0] == n // 2 and len(idx) == 5 and idx.min() >= 0 and idx.max() < n
