"""Clearance certificates against Drake: a certified configuration is free by Drake's own check, on
random configurations, on densified paths and on configurations grazing the padding; and each part
of the proof is tested apart (the spheres contain the shapes, the environment's distances are
Drake's or below them, the lever arms bound the motion, the kinematics are Drake's)."""

from __future__ import annotations

import numpy as np
import pytest

from pc_drake.errors import ConfigurationError
from pc_drake.planning import PlannerConfig, TimeFieldPlanner, make_test_pairs
from pc_drake.scene import Scene
from pc_drake.scene.cells import generate_cell
from pc_drake.scene.certify import Certifier
from pc_drake.scene.spheres import ENV_POLYTOPE, SphereCover, convex_slab_spheres
from tests.conftest import grazing_configurations

SCENES = ["arm4_crafted", "arm6_crafted", "ur5_single_cabinet", "ur5_dual_cabinet", "panda_cabinet", "se2_house_piano",
          "se3_apartment_bird"]


@pytest.fixture(scope="module")
def cell_scene(tmp_path_factory):
    """A random UR5 cell: boxes and cylinders."""
    return Scene.load(generate_cell(3, tmp_path_factory.mktemp("cell")).scene_file)


def _certifier(scene) -> Certifier:
    c = Certifier.for_scene(scene)
    assert c is not None
    return c


def _assert_sound(scene, cert: Certifier, q: np.ndarray) -> np.ndarray:
    proved = cert.certified(q)
    drake = scene.is_free(q, exact=True)
    assert not np.any(proved & ~drake), f"{int(np.sum(proved & ~drake))} configurations certified but in collision"
    return proved, drake


@pytest.mark.parametrize("name", SCENES)
def test_certified_configurations_are_free_by_drake(scene_by_name, name):
    scene = scene_by_name(name)
    cert = _certifier(scene)
    rng = np.random.default_rng(0)
    proved, drake = _assert_sound(scene, cert, scene.sample_uniform(3000, rng))
    # and the certificates are not vacuous (the rigid bodies in their houses are boxes in narrow rooms)
    assert proved[drake].mean() > (0.2 if name.startswith("se") else 0.6)
    grazing = grazing_configurations(scene, rng, 300)
    _assert_sound(scene, cert, grazing)


@pytest.mark.integration  # thousands of path samples per scene: the full suite's, not the fast subset's
@pytest.mark.parametrize("name", SCENES)
def test_certified_path_samples_are_free_by_drake_and_is_free_keeps_drakes_verdicts(scene_by_name, name):
    """Paths densified at the scene's resolution, certified walking along them (one certificate
    reaching the next samples), include segments that graze obstacles; ``is_free`` with
    certificates gives Drake's verdict on every sample."""
    scene = scene_by_name(name)
    cert = _certifier(scene)
    rng = np.random.default_rng(1)
    qs, qg = scene.sample_pairs(120, rng)
    near = grazing_configurations(scene, rng, 60)
    steps = rng.normal(size=near.shape)
    ends = near + steps * (30 * scene.path_resolution / np.linalg.norm(steps, axis=1, keepdims=True))
    paths = [scene.densify(np.stack([a, b]))[0] for a, b in zip(np.r_[qs, near], np.r_[qg, ends])]
    samples = 0
    for p in paths:
        p = np.clip(p, scene.q_min, scene.q_max)
        _assert_sound(scene, cert, p)
        samples += len(p)
    assert samples > 5000
    flat = np.concatenate(paths[:40])
    was = scene.certificates
    try:
        assert scene.enable_certificates()
        np.testing.assert_array_equal(scene.is_free(flat), scene.is_free(flat, exact=True))
    finally:
        scene.enable_certificates(was)


@pytest.mark.integration  # generates a cell (inverse kinematics for its task queries)
def test_a_cell_with_cylinders_is_certified_soundly(cell_scene):
    cert = _certifier(cell_scene)
    rng = np.random.default_rng(2)
    proved, drake = _assert_sound(cell_scene, cert, cell_scene.sample_uniform(3000, rng))
    assert proved[drake].mean() > 0.5
    _assert_sound(cell_scene, cert, grazing_configurations(cell_scene, rng, 300))


@pytest.mark.parametrize("name", ["arm4_crafted", "ur5_single_cabinet", "panda_cabinet"])
def test_the_spheres_contain_every_collision_shape(scene_by_name, name):
    """Points sampled in each body's shapes (meshes: Drake's convex hull) lie in one of its spheres."""

    scene = scene_by_name(name)
    cert = _certifier(scene)
    names = cert.kinematics_body_names
    cover = SphereCover.from_scene(scene, names)
    from pydrake.geometry import Role

    from pc_drake.sadf.shapes import shape_mesh

    inspector = scene.diagram.scene_graph().model_inspector()
    rng = np.random.default_rng(3)
    checked = 0
    for b, body_name in enumerate(names):
        frame = scene.plant.GetBodyFrameIdIfExists(scene.plant.GetBodyByName(body_name, scene.robot_instance).index())
        for g in inspector.GetGeometries(frame, Role.kProximity) if frame is not None else []:
            mesh = shape_mesh(inspector.GetShape(g))  # meshes as Drake's convex hull: each shape is convex
            mesh.apply_transform(inspector.GetPoseInFrame(g).GetAsMatrix4())
            v = np.asarray(mesh.vertices)
            inner = rng.dirichlet(np.ones(len(v)) * 0.3, 2000) @ v  # points inside the convex shape
            pts = np.concatenate([v, mesh.sample(2000, seed=3) if hasattr(mesh, "sample") else v, inner])
            mine = cover.body == b
            d = np.linalg.norm(pts[:, None] - cover.center[mine][None], axis=2) - cover.radius[mine][None]
            assert d.min(axis=1).max() <= 1e-9, body_name
            checked += len(pts)
    assert checked > 5000


def test_convex_slab_spheres_contain_a_long_thin_hull():
    rng = np.random.default_rng(4)
    from scipy.spatial import ConvexHull

    pts = rng.normal(size=(200, 3)) * [0.5, 0.05, 0.03]
    hull = ConvexHull(pts)
    c, r = convex_slab_spheres(pts, hull.simplices)
    assert len(r) > 4  # cut across its long axis
    inside = pts[hull.vertices]
    w = rng.dirichlet(np.ones(len(inside)), 3000) @ inside  # points of the hull
    assert (np.linalg.norm(w[:, None] - c[None], axis=2) - r[None]).min(axis=1).max() <= 1e-12
    assert r.max() < 0.2  # far tighter than one sphere about the whole hull


@pytest.mark.integration  # uses the generated cell
@pytest.mark.parametrize("name", ["ur5_single_cabinet", "arm4_crafted"])
def test_environment_distances_are_drakes_or_below(scene_by_name, cell_scene, name):
    """World points against each environment shape: the certificate's distance equals Drake's signed
    distance for analytic shapes and never exceeds it for polytopes."""
    from pc_drake.scene.certify import _polytope_distance, _shape_distance
    from pc_drake.scene.geometry import default_query_object

    for scene in (scene_by_name(name), cell_scene):
        cert = _certifier(scene)
        env = cert.env
        query = default_query_object(scene)
        rng = np.random.default_rng(5)
        lo, hi = env.translation.min(0) - 0.3, env.translation.max(0) + 0.3
        for p in rng.uniform(lo, hi, (200, 3)):
            drake = {r.id_G.get_value(): r.distance for r in query.ComputeSignedDistanceToPoint(p, threshold=np.inf)}
            for k in range(len(env)):
                gid = _geometry_id(scene, env.names[k])
                if gid not in drake:
                    continue
                if env.kind[k] == ENV_POLYTOPE:
                    assert _polytope_distance(p, k, env.face_start, env.faces) <= drake[gid] + 1e-9
                else:
                    assert _shape_distance(p, k, env.kind, env.rotation, env.translation, env.params) == \
                        pytest.approx(drake[gid], abs=1e-6)


def _geometry_id(scene, name: str) -> int:
    from pydrake.geometry import Role

    inspector = scene.diagram.scene_graph().model_inspector()
    for g in inspector.GetAllGeometryIds(Role.kProximity):
        if inspector.GetName(g) == name:
            return g.get_value()
    raise KeyError(name)


@pytest.mark.parametrize("name", ["arm4_crafted", "ur5_single_cabinet", "panda_cabinet"])
def test_kinematics_and_motion_bounds(scene_by_name, name):
    """Compiled and torch kinematics against Drake's body poses; sphere centres move at most their
    body's speed bound, and two bodies' centres approach at most their pair's."""
    import torch

    from pc_drake.scene.certify import _fk

    scene = scene_by_name(name)
    cert = _certifier(scene)
    names = cert.kinematics_body_names
    kin = scene.torch_kinematics(dtype=torch.float64)
    assert kin.body_names == names

    def fk(x):
        return kin(torch.as_tensor(np.asarray(x, float))).numpy()

    rng = np.random.default_rng(6)
    q = scene.sample_uniform(20, rng)
    poses = fk(q)
    one = np.empty(poses.shape[1:])
    for i in range(len(q)):
        drake = scene.body_poses(q[i])
        _fk(q[i], *cert.kinematics, one)
        np.testing.assert_allclose(one, poses[i], atol=1e-12)
        for b, n in enumerate(names):
            np.testing.assert_allclose(poses[i, b], drake[n], atol=1e-9)
    worst_env, worst_pair = 0.0, 0.0
    for _ in range(200):
        a = scene.sample_uniform(1, rng)[0]
        dq = rng.normal(size=scene.dof)
        dq *= rng.uniform(0.01, 0.2) / np.linalg.norm(dq)
        pa, pb = fk(np.stack([a, a + dq]))
        wa = np.einsum("sij,sj->si", pa[cert.sph_body, :3, :3], cert.sph_center) + pa[cert.sph_body, :3, 3]
        wb = np.einsum("sij,sj->si", pb[cert.sph_body, :3, :3], cert.sph_center) + pb[cert.sph_body, :3, 3]
        moved = np.linalg.norm(wb - wa, axis=1) / cert.env_speed[cert.sph_body]
        worst_env = max(worst_env, moved.max() / np.linalg.norm(dq))
        for j, (x, y) in enumerate(zip(cert.pair_a, cert.pair_b)):
            sx, sy = np.nonzero(cert.sph_body == x)[0], np.nonzero(cert.sph_body == y)[0]
            da = np.linalg.norm(wa[sx][:, None] - wa[sy][None], axis=2)
            db = np.linalg.norm(wb[sx][:, None] - wb[sy][None], axis=2)
            worst_pair = max(worst_pair, np.abs(db - da).max() / cert.pair_speed[j] / np.linalg.norm(dq))
    assert worst_env <= 1 + 1e-9 and worst_pair <= 1 + 1e-9
    assert worst_env > 0.2  # not vacuous


@pytest.mark.parametrize("name", ["arm6_crafted", "ur5_dual_cabinet", "panda_cabinet", "se3_apartment_bird"])
def test_a_certificates_lever_arms_bound_the_motion_to_any_configuration(scene_by_name, name):
    """At a certified configuration, each sphere centre moves at most sum_j |dq_j| arm[s, j] to any
    other configuration (near and far), and a tested pair's spheres approach each other by at most
    sum_j |dq_j| pair_arm[j] (torch kinematics, independent of the kernel's)."""
    import torch

    scene = scene_by_name(name)
    cert = _certifier(scene)
    kin = scene.torch_kinematics(dtype=torch.float64)

    def centres(x):
        poses = kin(torch.as_tensor(np.atleast_2d(x))).numpy()[0]
        return np.einsum("sij,sj->si", poses[cert.sph_body, :3, :3], cert.sph_center) + poses[cert.sph_body, :3, 3]

    rng = np.random.default_rng(8)
    worst, tested = 0.0, 0
    for a in scene.sample_uniform(150, rng):
        cover = cert.anchor(a)
        if cover is None:
            continue
        tested += 1
        wa = centres(a)
        for size in (0.02, 0.2, 1.5):
            dq = rng.normal(size=scene.dof)
            dq *= size / np.linalg.norm(dq)
            wb = centres(a + dq)
            bound = cover["arm"] @ np.abs(dq)
            moved = np.linalg.norm(wb - wa, axis=1)
            assert np.all(moved <= bound + 1e-9)
            worst = max(worst, float((moved / np.maximum(bound, 1e-12)).max()))
            for j, (x, y) in enumerate(zip(cert.pair_a, cert.pair_b)):
                sx, sy = np.nonzero(cert.sph_body == x)[0], np.nonzero(cert.sph_body == y)[0]
                da = np.linalg.norm(wa[sx][:, None] - wa[sy][None], axis=2)
                db = np.linalg.norm(wb[sx][:, None] - wb[sy][None], axis=2)
                assert (da - db).max() <= cover["pair_arm"][j] @ np.abs(dq) + 1e-9
            # the body aggregates bound their spheres'
            assert np.all(cover["body_arm"][cert.sph_body] >= cover["arm"] - 1e-15)
            assert np.all(cover["body_margin"][cert.sph_body] <= cover["margin"])
    assert tested >= 8 and worst > 0.5  # not vacuous: some sphere moves more than half its bound


@pytest.mark.integration  # planner runs: the full suite's
def test_planner_with_certificates_plans_what_it_plans_without(scene_by_name):
    scene = scene_by_name("arm4_crafted")
    pairs = make_test_pairs(scene, 12, seed=777)
    out = {}
    for on in (True, False):
        planner = TimeFieldPlanner.load(scene, config=PlannerConfig(certificates=on, straight_joins=False))
        out[on] = planner.plan_many(pairs.q_start, pairs.q_goal)
    for a, b in zip(out[True], out[False]):
        assert (a.success, a.stage) == (b.success, b.stage)
        np.testing.assert_allclose(a.path, b.path)
        if a.success:
            assert scene.check_path(a.path, exact=True).free
    assert sum(r.success for r in out[True]) >= 6


@pytest.mark.integration  # planner runs: the full suite's
@pytest.mark.parametrize("name", ["arm4_crafted", "ur5_single_cabinet"])
def test_straight_joins_stop_descents_early_and_lose_nothing(scene_by_name, name):
    """Joining the branches once the certificates prove the segment between them free: the same
    queries solved or more, every success free by Drake, fewer descent steps in all."""
    scene = scene_by_name(name)
    pairs = make_test_pairs(scene, 40, seed=778)
    out = {}
    for joins in (True, False):
        planner = TimeFieldPlanner.load(scene, config=PlannerConfig(straight_joins=joins, adaptive=False))
        out[joins] = [planner.plan(a, b) for a, b in zip(pairs.q_start, pairs.q_goal)]
    for r in out[True]:
        if r.success:
            assert scene.check_path(r.path, exact=True).free
    solved = {j: sum(r.success for r in out[j]) for j in out}
    assert solved[True] >= solved[False] >= 20
    steps = {j: sum(r.iterations for r in out[j] if r.stage == "descent") for j in out}
    assert 0 < steps[True] < steps[False]


def test_the_replanning_legs_try_the_straight_join_before_their_first_step(scene_by_name):
    scene = scene_by_name("arm4_crafted")
    planner = TimeFieldPlanner.load(scene, config=PlannerConfig())
    pairs = make_test_pairs(scene, 30, seed=779)
    free = scene.paths_free([np.stack([a, b]) for a, b in zip(pairs.q_start, pairs.q_goal)])
    assert free.any() and (~free).any()
    xs, xg = scene.to_normalized(pairs.q_start), scene.to_normalized(pairs.q_goal)
    paths, iters, conv, proven = planner._descend_legs(xs, xg)
    for k in np.nonzero(free)[0]:  # free straight legs: joined at once, the segment proved
        assert iters[k] == 0 and conv[k] and proven[k] == 0 and len(paths[k]) == 2
    _, iters_main, _, _ = planner._descend(xs, xg)  # the query's own descent: its straight segment was checked
    assert (iters_main[free] > 0).all()
    assert np.array_equal(iters[~free] > 0, iters_main[~free] > 0)


def test_a_proved_join_is_not_checked_again_and_the_verdict_stands(scene_by_name):
    """The descent's certified joins: each is free by Drake at every sample, and the final check that
    skips them gives the verdict of the check that does not."""
    scene = scene_by_name("ur5_single_cabinet")
    planner = TimeFieldPlanner.load(scene, config=PlannerConfig(adaptive=False))
    pairs = make_test_pairs(scene, 40, seed=779)
    xs, xg = scene.to_normalized(pairs.q_start), scene.to_normalized(pairs.q_goal)
    paths, _, _, proven = planner._descend(xs[pairs.challenging], xg[pairs.challenging])
    paths_q = [scene.from_normalized(p) for p in paths]
    assert sum(k >= 0 for k in proven) >= 5
    for p, k in zip(paths_q, proven):
        if k >= 0:
            assert scene.check_path(p[k:k + 2], exact=True).free
    np.testing.assert_array_equal(scene.paths_free(paths_q, proven_segments=proven), scene.paths_free(paths_q))
    with pytest.raises(ConfigurationError, match="proven_segments"):
        scene.paths_free(paths_q, proven_segments=proven[:-1])
    np.testing.assert_array_equal(scene.paths_free(paths_q), [scene.check_path(p, exact=True).free for p in paths_q])


@pytest.mark.integration  # planner runs: the full suite's
@pytest.mark.parametrize("stride", [1, 3, 16])
def test_paths_free_with_certificates_is_the_full_exact_check(scene_by_name, stride):
    scene = scene_by_name("ur5_dual_cabinet")
    rng = np.random.default_rng(9)
    q = scene.sample_free(40, rng)
    paths = [np.stack([q[i], q[(i + 1) % 40]]) for i in range(40)] + [np.stack([q[i], q[i + 1], q[i + 7]])
                                                                      for i in range(10)]
    expect = np.array([scene.check_path(p, exact=True).free for p in paths])
    was = scene.certificates
    try:
        assert scene.enable_certificates()
        np.testing.assert_array_equal(scene.paths_free(paths, first_stride=stride), expect)
    finally:
        scene.enable_certificates(was)
    assert expect.any() and (~expect).any()


def test_the_walk_of_many_paths_stops_each_at_its_own_first_unproved_sample(scene_by_name):
    scene = scene_by_name("ur5_dual_cabinet")
    cert = Certifier(scene)
    rng = np.random.default_rng(11)
    q = scene.sample_uniform(12, rng)
    paths = [scene.densify(np.stack([q[i], q[i + 1]]))[0] for i in range(11)] + [scene.sample_free(1, rng), q[:1]]
    reach = cert.walk(paths)
    for x, r in zip(paths, reach):  # against each path alone, every sample certified in turn
        alone = cert.certified(x)
        first = int(np.argmin(alone)) if not alone.all() else len(x)
        assert r == first
    assert (reach < [len(x) for x in paths]).any() and (reach == [len(x) for x in paths]).any()
    assert cert.walk([]).shape == (0,)
    plain = Certifier(scene, ahead=False)  # certificates only where the walk stands: free by Drake too
    flat = np.concatenate(paths)
    for c in (cert, plain):
        proved = c.certified(flat)
        assert proved.any() and scene.is_free(flat[proved], exact=True).all()


@pytest.mark.parametrize("name", ["arm6_crafted", "ur5_dual_cabinet", "se2_house_piano"])
def test_the_walk_along_straight_pieces_proves_what_the_walk_sample_by_sample_proves(scene_by_name, name):
    """A certificate covers a convex set of configurations, so the walk finds the end of its run along
    a straight piece by doubling and bisection (``lines``): the same samples proved as testing each in
    turn, on straight segments, polylines, segments that graze obstacles and paths with a segment left
    out, at the scene's resolution and eight times finer; and every proved sample is free by Drake."""
    scene = scene_by_name(name)
    cert = _certifier(scene)
    rng = np.random.default_rng(12)
    q = scene.sample_free(40, rng)
    near = grazing_configurations(scene, rng, 40)
    steps = rng.normal(size=near.shape)
    ends = np.clip(near + steps * (40 * scene.path_resolution / np.linalg.norm(steps, axis=1, keepdims=True)),
                   scene.q_min, scene.q_max)
    waypoints = ([np.stack([q[i], q[(i + 1) % 40]]) for i in range(40)] + [np.stack([a, b]) for a, b in zip(near, ends)]
                 + [np.stack([q[i], q[i + 1], q[i + 5], q[i + 9]]) for i in range(20)])
    proved_samples, runs = [], 0
    for fine in (1, 8):
        dense = [scene.densify(w, scene.path_resolution / fine) for w in waypoints]
        samples, lines = [x for x, _ in dense], [seg for _, seg in dense]
        cut = [(x[seg != 1], seg[seg != 1]) for x, seg in dense[-20:]]  # a proved segment left out
        samples, lines = samples + [x for x, _ in cut], lines + [seg for _, seg in cut]
        by_runs, one_by_one = cert.walk(samples, lines), cert.walk(samples)
        np.testing.assert_array_equal(by_runs, one_by_one)
        runs += int((by_runs > 10).sum())
        proved_samples += [x[:r] for x, r in zip(samples, by_runs)]
        assert (by_runs < [len(x) for x in samples]).any()
    assert runs > 40
    flat = np.concatenate(proved_samples)
    assert scene.is_free(flat[rng.permutation(len(flat))[:4000]], exact=True).all()
    # one segment's samples as one straight piece
    x = scene.densify(waypoints[0])[0]
    assert cert.proves_free(x, collinear=True) == cert.proves_free(x)
    with pytest.raises(ValueError, match="one id per sample"):
        cert.walk([x], [np.zeros(len(x) - 1, dtype=np.int64)])


@pytest.mark.parametrize("name", ["ur5_dual_cabinet", "panda_cabinet", "se3_apartment_bird"])
def test_configurations_at_the_edge_of_a_certificates_reach_are_free_by_drake(scene_by_name, name):
    """From certified configurations (those whose shapes' bounds were needed among them), bisect along
    random directions (all joints, or one or two) to the farthest configuration the certificate still
    covers (``_covered``); Drake finds each free."""
    from pc_drake.scene.certify import _covered

    scene = scene_by_name(name)
    cert = _certifier(scene)
    rng = np.random.default_rng(12)
    edges, with_shapes = [], 0
    for a in grazing_configurations(scene, rng, 40, steps=6):
        cover = cert.anchor(a)
        if cover is None:
            continue
        with_shapes += bool((cover["hull_margin"] < 1e299).any() or cover["pair_hull"].any())
        args = (cover["margin"], cover["arm"], cover["pair_margin"], cover["pair_arm"], cover["body_margin"],
                cover["body_arm"], cert.body_first, cert.body_count, cover["hull_margin"], cover["hull_arm"],
                np.empty(scene.dof))
        for joints in (scene.dof, 1, 2):
            d = np.zeros(scene.dof)
            pick = rng.choice(scene.dof, joints, replace=False)
            d[pick] = rng.normal(size=joints)
            d /= np.linalg.norm(d)
            lo, hi = 0.0, 2.0
            if _covered(a + hi * d, a, *args):
                continue
            for _ in range(30):
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if _covered(a + mid * d, a, *args) else (lo, mid)
            edges.append(a + lo * d)
    assert len(edges) >= 30 and with_shapes >= 3
    assert scene.is_free(np.array(edges), exact=True).all()


def test_check_settings_hold_on_their_own_thread_alone(scene_by_name):
    """Two threads in ``check_settings`` blocks with different settings, at the same time: each sees its
    own, and the scene's own settings are untouched."""
    import threading

    scene = scene_by_name("arm4_crafted")
    was = scene.certificates, scene.collision_proofs
    scene.enable_certificates(False)
    scene.collision_proofs = False
    both = threading.Barrier(2)
    seen = {}

    def look(on):
        with scene.check_settings(on, on):
            both.wait()  # both blocks open at once
            seen[on] = (scene.certificates, scene.collision_proofs, scene.certifier is not None,
                        scene.prover is not None, bool(scene.paths_free([np.zeros((2, scene.dof))])[0]))
            both.wait()

    try:
        threads = [threading.Thread(target=look, args=(on,)) for on in (True, False)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        assert seen[True][:4] == (True, True, True, True) and seen[False][:4] == (False, False, False, False)
        assert seen[True][4] == seen[False][4]  # the same verdict either way
        assert (scene.certificates, scene.collision_proofs) == (False, False)
    finally:
        scene.enable_certificates(was[0])
        scene.collision_proofs = was[1]


@pytest.mark.integration  # planner runs: the full suite's
def test_a_planner_checks_with_its_own_settings_while_the_scene_changes(scene_by_name, monkeypatch):
    """A planner without certificates plans on two workers while the scene's own setting is switched on
    part way (as another planner of the scene would): its checks never use the certificates."""
    scene = scene_by_name("arm4_crafted")
    was = scene.certificates, scene.collision_proofs
    planner = TimeFieldPlanner.load(scene, config=PlannerConfig(certificates=False, workers=2, worker_chunk=8))
    pairs = make_test_pairs(scene, 48, seed=779)
    original, used = scene.paths_free, []

    def paths_free(paths, *args, **kwargs):
        used.append(scene.certifier is not None)
        scene.enable_certificates(True)  # the scene's own setting, from another planner
        return original(paths, *args, **kwargs)

    monkeypatch.setattr(scene, "paths_free", paths_free)
    try:
        scene.enable_certificates(False)
        results = planner.plan_many(pairs.q_start, pairs.q_goal)
    finally:
        monkeypatch.setattr(scene, "paths_free", original)
        scene.enable_certificates(was[0])
        scene.collision_proofs = was[1]
    assert len(used) > 5 and not any(used)
    assert scene.certifier is not None or not was[0]
    for r in results:
        if r.success:
            assert scene.check_path(r.path, exact=True).free
