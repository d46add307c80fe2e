"""The feature-grid encoding: interpolation against a loop, gradients against finite differences,
the hash against the dense index, and the backends that can and cannot run it."""

import numpy as np
import pytest
import torch

from pc_drake.model import TimeField, TimeFieldConfig
from pc_drake.model.grid_encoding import MultiResolutionGrid, grid_resolutions
from pc_drake.planning.fast_field import NumpyTimeField


def _grid(dof=3, table_size=2 ** 17, levels=3):
    g = MultiResolutionGrid(dof, levels=levels, base_resolution=3, growth=2.0, features=2, table_size=table_size,
                            generator=torch.Generator().manual_seed(0)).double()
    for t in g.tables:
        t.data.normal_(0.0, 1.0)
    return g


def _loop_interpolation(grid, x):
    """The same multilinear interpolation, vertex by vertex, with the dense index written out."""
    out = []
    for r, table in zip(grid.resolutions, grid.tables):
        row = []
        for p in x:
            pos = (np.clip(p + 0.5, 0, 1)) * r
            base = np.minimum(np.floor(pos), r - 1).astype(int)
            frac = pos - base
            acc = np.zeros(grid.features)
            for corner in range(2 ** len(p)):
                bits = [(corner >> d) & 1 for d in range(len(p))]
                w = np.prod([f if b else 1 - f for f, b in zip(frac, bits)])
                flat = sum((base[d] + bits[d]) * (r + 1) ** d for d in range(len(p)))
                acc += w * table.detach().numpy()[flat]
            row.append(acc)
        out.append(np.array(row))
    return np.concatenate(out, axis=1)


def test_resolutions_grow_strictly():
    assert grid_resolutions(4, 4, 1.6) == [4, 6, 10, 16]
    assert grid_resolutions(3, 2, 1.1) == [2, 3, 4]


def test_interpolation_matches_a_vertex_loop_and_hits_the_vertices():
    grid = _grid()
    x = np.random.default_rng(0).uniform(-0.5, 0.5, (20, 3))
    x[0] = [-0.5, -0.5, -0.5]
    x[1] = [0.5, 0.5, 0.5]  # the far corner: clamped into the last cell, weight 1 on its last vertex
    got = grid(torch.as_tensor(x)).detach().numpy()
    np.testing.assert_allclose(got, _loop_interpolation(grid, x), atol=1e-12)
    # at a vertex the feature is the table entry itself
    r0 = grid.resolutions[0]
    np.testing.assert_allclose(got[0, :2], grid.tables[0].detach().numpy()[0], atol=1e-12)
    np.testing.assert_allclose(got[1, :2], grid.tables[0].detach().numpy()[(r0 + 1) ** 3 - 1], atol=1e-12)


def test_hashed_levels_stay_within_their_table_and_are_continuous():
    grid = _grid(dof=4, table_size=97, levels=2)
    assert all(grid.hashed) and all(t.shape[0] == 97 for t in grid.tables)
    x = torch.as_tensor(np.random.default_rng(1).uniform(-0.5, 0.5, (50, 4)))
    a, b = grid(x), grid(x + 1e-7)
    assert torch.isfinite(a).all() and (a - b).abs().max() < 1e-4


def test_time_field_gradient_with_grids_matches_finite_differences_and_trains_the_tables():
    torch.manual_seed(0)
    model = TimeField(TimeFieldConfig(dof=3, grid_levels=4)).double()
    for t in model.grid.tables:
        t.data.normal_(0.0, 0.3)
    xs = (torch.rand(6, 3, dtype=torch.double) - 0.5).requires_grad_()
    xg = torch.rand(6, 3, dtype=torch.double) - 0.5
    (grad,) = torch.autograd.grad(model(xs, xg).sum(), xs, create_graph=True)
    eps = 1e-6
    for d in range(3):
        e = torch.zeros(3, dtype=torch.double)
        e[d] = eps
        fd = (model(xs + e, xg) - model(xs - e, xg)) / (2 * eps)
        torch.testing.assert_close(grad[:, d], fd.detach(), atol=1e-7, rtol=1e-6)
    grad.norm(dim=1).sum().backward()  # the Eikonal loss's double backward reaches the tables
    assert all(t.grad is not None and t.grad.abs().sum() > 0 for t in model.grid.tables)
    assert model.config.grid_levels == 4 and model.grid.out_features == 8


def test_paper_network_is_unchanged_without_grids():
    a, b = TimeField(TimeFieldConfig(dof=3)), TimeField(TimeFieldConfig(dof=3, grid_levels=0))
    assert a.grid is None and a.num_parameters() == b.num_parameters() == 116_033


@pytest.mark.parametrize("dof, table_size", [(3, 2 ** 17), (4, 61)])
def test_numpy_field_with_grids_matches_torch_autograd(dof, table_size):
    torch.manual_seed(1)
    model = TimeField(TimeFieldConfig(dof=dof, grid_levels=3, grid_table_size=table_size)).double()
    for t in model.grid.tables:
        t.data.normal_(0.0, 0.3)
    rng = np.random.default_rng(2)
    xs, xg = rng.uniform(-0.5, 0.5, (7, dof)), rng.uniform(-0.5, 0.5, (7, dof))
    xs[0, 0] = 0.5  # on the box's face
    fast = NumpyTimeField(model)
    T, gs, gg = fast.value_and_grad(xs, xg)
    ts, tg = torch.tensor(xs, requires_grad=True), torch.tensor(xg, requires_grad=True)
    ref = model(ts, tg)
    ref_s, ref_g = torch.autograd.grad(ref.sum(), (ts, tg))
    np.testing.assert_allclose(T, ref.detach().numpy(), rtol=1e-10)
    np.testing.assert_allclose(gs, ref_s.numpy(), atol=1e-9)
    np.testing.assert_allclose(gg, ref_g.numpy(), atol=1e-9)


def test_backends_with_grids_pick_the_compiled_kernel_where_numba_is():
    from pc_drake.planning.backends import FieldBackends
    from pc_drake.planning.compiled_field import available
    from pc_drake.planning.planner import PlannerConfig

    model = TimeField(TimeFieldConfig(dof=3, grid_levels=2))
    assert FieldBackends(model, PlannerConfig()).pick(2).name == ("compiled" if available() else "numpy")
    assert FieldBackends(model, PlannerConfig(backend="numpy")).pick(2).name == "numpy"
