"""SADF: clouds, network shapes, the min-over-links union, exact ground truth against direct
Drake queries, saving/loading, bad input. (Training to accuracy is in benchmarks/sadf_eval.py.)"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from pc_drake.errors import CheckpointError, ConfigurationError, PcDrakeError
from pc_drake.sadf import ArticulatedSADF, SADFConfig, SADFNet, farthest_points, link_shapes, load_sadf, sample_cloud
from pc_drake.sadf.shapes import random_primitive
from pc_drake.sadf.train import link_ground_truth, point_ground_truth, save_sadf


@pytest.fixture(scope="module")
def shapes(arm4):
    return link_shapes(arm4)


@pytest.fixture(scope="module", params=["grid", "mlp"])
def field(request, arm4, shapes):
    cfg = SADFConfig(point_encoding=request.param, bounds=[[-1.5, -1.5, -0.2], [1.5, 1.5, 1.8]])
    return ArticulatedSADF(arm4, SADFNet(cfg), shapes)


def test_link_clouds(arm4, shapes):
    assert [s.name for s in shapes] == ["link1", "link2", "link3", "link4"]
    for s in shapes:
        assert s.dense.shape == (1024, 3) and s.sparse.shape == (32, 3)
        # the sparse points are points of the dense cloud, spread out (farthest-point sampling)
        assert all(np.min(np.linalg.norm(s.dense - p, axis=1)) < 1e-12 for p in s.sparse)
        d = np.linalg.norm(s.sparse[:, None] - s.sparse[None], axis=-1) + np.eye(32)
        assert d.min() > 0.005


def test_shapes_of_forward_pass(field, arm4):
    q = arm4.sample_uniform(5, np.random.default_rng(0))
    pts = field.world_points(torch.as_tensor(q, dtype=torch.float32))
    assert pts.shape == (5, 4, 32, 3)
    per_link = field.link_distances(q)
    assert per_link.shape == (5, 4)
    np.testing.assert_allclose(field.distance(q), per_link.min(dim=1).values.numpy())  # the union
    assert field.features.shape == (4, 32, 16)
    dist, d = field.net(pts, field.features.unsqueeze(0))
    assert dist.shape == (5, 4) and d.shape == (5, 4, 32)


def test_world_points_follow_drake_poses(field, arm4):
    q = arm4.sample_uniform(1, np.random.default_rng(1))[0]
    pts = field.world_points(torch.as_tensor(q[None], dtype=torch.float32))[0].numpy()
    poses = arm4.body_poses(q)
    for k, name in enumerate(field.link_names):
        X = poses[name]
        expect = field.sparse[k].numpy() @ X[:3, :3].T + X[:3, 3]
        np.testing.assert_allclose(pts[k], expect, atol=1e-5)


def test_ground_truth_matches_direct_drake_queries(arm4, shapes):
    q = arm4.sample_uniform(20, np.random.default_rng(2))
    per_link = link_ground_truth(arm4, q, [s.name for s in shapes], influence=0.3)
    exact = np.minimum(arm4.clearance(q, influence=0.3).environment, 0.3)
    np.testing.assert_allclose(per_link.min(axis=1), exact, atol=1e-9)  # the union is the robot's distance
    # point distances against python-fcl (an independent library): a tiny sphere at each point
    import fcl

    from pc_drake.benchmark.fcl_geometry import FclScene

    env = FclScene(arm4).env
    pts = np.random.default_rng(3).uniform([-0.8, -0.8, 0.02], [0.8, 0.8, 1.2], (30, 3))
    ours = point_ground_truth(arm4, pts, influence=5.0)
    theirs = []
    for p in pts:
        ball = fcl.CollisionObject(fcl.Sphere(1e-9), fcl.Transform(np.eye(3), p))
        data = fcl.DistanceData()
        env.distance(ball, data, fcl.defaultDistanceCallback)
        theirs.append(data.result.min_distance)
    theirs = np.asarray(theirs)
    outside = (ours > 1e-4) & (theirs > 1e-4)
    assert outside.sum() >= 20
    np.testing.assert_allclose(ours[outside], theirs[outside], atol=1e-6)


def test_primitives_and_clouds():
    rng = np.random.default_rng(0)
    for _ in range(8):
        cloud = sample_cloud(random_primitive(rng), 256)
        assert cloud.shape == (256, 3) and np.isfinite(cloud).all()


def test_bad_input(arm4, shapes, field, tmp_path, ur5_single):
    import trimesh

    with pytest.raises(ConfigurationError, match="degenerate"):
        sample_cloud(trimesh.Trimesh(), 10)
    with pytest.raises(ConfigurationError):
        farthest_points(np.zeros((0, 3)), 4)
    with pytest.raises(ConfigurationError):
        farthest_points(np.zeros((3, 3)), 4)
    from pc_drake.sadf.shapes import LinkShape

    with pytest.raises(ConfigurationError, match="unknown link"):
        ArticulatedSADF(arm4, field.net, [LinkShape("no_such_link", shapes[0].dense, shapes[0].sparse)])
    with pytest.raises(ConfigurationError):
        field.link_distances(np.zeros((2, 3)))
    path = save_sadf(tmp_path / "sadf.pt", field.net, shapes, {"scene_hash": arm4.hash})
    assert isinstance(load_sadf(arm4, path), ArticulatedSADF)
    with pytest.raises(CheckpointError, match="another environment"):
        load_sadf(ur5_single, path)
    with pytest.raises(CheckpointError, match="no SADF model"):
        load_sadf(arm4, tmp_path / "missing.pt")
    (tmp_path / "bad.pt").write_text("nope")
    with pytest.raises(PcDrakeError, match="bad.pt"):
        load_sadf(arm4, tmp_path / "bad.pt")


@pytest.mark.slow
def test_small_trained_sadf_agrees_with_drake(arm4, tmp_path):
    from pc_drake.sadf import SADFTrainConfig, train_sadf

    _, manifest = train_sadf(arm4, SADFTrainConfig(configs=3000, point_configs=500, steps=800, encoder_steps=100),
                             out=tmp_path / "s.pt", progress=False)
    assert manifest["evaluation"]["mae_all_m"] < 0.03
    assert manifest["evaluation"]["collision_agreement_at_d_min"] > 0.85


def test_feature_grid_interpolates_in_the_right_axes():
    from pc_drake.sadf.model import GridFeatures

    grid = GridFeatures([-1.0, -0.5, 0.0], [1.0, 0.5, 2.0], cell=0.25, channels=3)
    n_z, n_y, n_x = grid.grid.shape[2:]
    xs = grid.lo[0] + 0.25 * torch.arange(n_x)
    ys = grid.lo[1] + 0.25 * torch.arange(n_y)
    zs = grid.lo[2] + 0.25 * torch.arange(n_z)
    Z, Y, X = torch.meshgrid(zs, ys, xs, indexing="ij")
    with torch.no_grad():  # channel c holds coordinate c: trilinear interpolation reproduces it
        grid.grid.copy_(torch.stack([X, Y, Z])[None])
    p = torch.tensor([[0.13, -0.21, 1.37], [-0.9, 0.4, 0.05]])
    np.testing.assert_allclose(grid(p).detach().numpy(), p.numpy(), atol=1e-5)


def test_uses_are_wired(arm4, field):
    from pc_drake.planning import PlannerConfig, TimeFieldPlanner
    from pc_drake.sadf.uses import SADFOracle, sadf_speed_source, sadf_waypoint_check

    q = arm4.sample_uniform(6, np.random.default_rng(4))
    speed = sadf_speed_source(field)(q)
    assert speed.shape == (6,) and np.all((speed >= arm4.d_min / arm4.d_max - 1e-9) & (speed <= 1 + 1e-9))
    free = sadf_waypoint_check(field)(arm4.to_normalized(q))
    assert free.dtype == bool and free.shape == (6,)
    oracle = SADFOracle(field)
    planner = TimeFieldPlanner.load(arm4, config=PlannerConfig(adaptive=True), oracle=oracle)
    qs, qg = arm4.sample_pairs(3, np.random.default_rng(5))
    for r in planner.plan_many(qs, qg):
        if r.success:  # whatever the (untrained) oracle said, a success passed the exact check
            assert arm4.check_path(r.path).free


def test_folded_inference_matches_the_training_forward(field, arm4):
    q = arm4.sample_uniform(7, np.random.default_rng(6))
    with torch.no_grad():
        pts = field.world_points(torch.as_tensor(q, dtype=torch.float32))
        slow, _ = field.net(pts, field.features.unsqueeze(0))
        fast = field.net.shape_distance(pts, field.bias.unsqueeze(0))
    np.testing.assert_allclose(fast.numpy(), slow.numpy(), atol=1e-5)


def test_chunks_and_cutoff_against_one_batch(field, arm4):
    q = arm4.sample_uniform(300, np.random.default_rng(7))
    chunk = field.chunk
    try:
        field.chunk = 10_000
        whole = field.link_distances(q).numpy()
        field.chunk = 7
        np.testing.assert_allclose(field.link_distances(q).numpy(), whole, atol=1e-6)
        cut = field.link_distances(q, cutoff=arm4.d_max).numpy()
    finally:
        field.chunk = chunk
    assert np.all(cut <= arm4.d_max + 1e-7)
    # a link is either evaluated (the clipped network value) or skipped as certainly beyond the cutoff
    evaluated = np.isclose(cut, np.minimum(whole, arm4.d_max), atol=1e-6)
    assert np.all(evaluated | np.isclose(cut, arm4.d_max))
    assert (~evaluated).any() and evaluated.any()  # the bound skips some links of random configurations
    free = field.is_free(q)
    np.testing.assert_array_equal(free[whole.min(axis=1) >= arm4.d_min], True)


def test_cull_bound_is_below_drake_clearance(field, arm4):
    """The skipped links' lower bound (bounding sphere against the exact box environment) never
    exceeds Drake's exact distance of that link."""
    q = arm4.sample_uniform(60, np.random.default_rng(8))
    with torch.no_grad():
        poses = field.kin(torch.as_tensor(q, dtype=torch.float32))[:, field.link_index]
        centres = torch.einsum("blij,lj->bli", poses[..., :3, :3], field.centres) + poses[..., :3, 3]
        bound = (field.env.distance(centres) - field.radii).numpy()  # (B, L)
    exact = link_ground_truth(arm4, q, field.link_names, influence=2.0)  # (B, L), Drake per link
    assert np.all(bound <= exact + 1e-6)
    assert np.mean(bound > 0.0) > 0.2  # and it is not vacuous
    with pytest.raises(ConfigurationError):
        ArticulatedSADF(arm4, field.net, field.shapes, chunk=0)


def test_speed_source_skipping_far_links_keeps_the_speeds(field, arm4):
    from pc_drake.sadf.uses import sadf_speed_source

    q = arm4.sample_uniform(200, np.random.default_rng(9))
    full, fast = sadf_speed_source(field)(q), sadf_speed_source(field, skip_far=True)(q)
    # skipping only replaces a network value below d_max, on a link the exact bound puts beyond d_max, by
    # d_max: the speed is the same or higher, never lower
    same = np.isclose(full, fast, atol=1e-6)
    assert same.mean() > 0.5 and np.all(fast[~same] > full[~same])


def test_sadf_oracle_paths_free_equals_checking_every_sample(arm4, field):
    from pc_drake.sadf.uses import SADFOracle

    oracle = SADFOracle(field)
    rng = np.random.default_rng(10)
    paths = [arm4.to_normalized(arm4.sample_uniform(3, rng)) for _ in range(8)]
    every = []
    for p in paths:
        pts, _ = arm4.densify(arm4.from_normalized(p))
        every.append(bool(oracle.check(arm4.to_normalized(pts)).all()))
    np.testing.assert_array_equal(oracle.paths_free(paths), every)


def test_fingerprint_keys_the_training_data_cache_to_the_field(arm4, shapes):
    """Training data generated with one SADF must not be reused for another (a retrained SADF)."""
    from pc_drake.data.pairs import PairDataConfig

    cfg = SADFConfig(bounds=[[-1.5, -1.5, -0.2], [1.5, 1.5, 1.8]])
    a, b = ArticulatedSADF(arm4, SADFNet(cfg), shapes), ArticulatedSADF(arm4, SADFNet(cfg), shapes)
    assert a.fingerprint() == b.fingerprint()  # same seed, same weights
    with torch.no_grad():
        next(b.net.parameters()).add_(1e-3)
    assert a.fingerprint() != b.fingerprint()
    keys = {PairDataConfig(source=f"sadf:{f.fingerprint()}").key(arm4.hash) for f in (a, b)}
    assert len(keys) == 2
