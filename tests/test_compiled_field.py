"""The numba-compiled descent against the NumPy fast path it compiles (itself tested against torch
autograd in ``test_fast_field.py``): the same values, gradients and descent paths."""

from __future__ import annotations

import numpy as np
import pytest

from pc_drake.model.time_field import TimeField, TimeFieldConfig
from pc_drake.planning import PlannerConfig, TimeFieldPlanner
from pc_drake.planning.compiled_field import CompiledTimeField, available
from pc_drake.planning.backends import NumpyBackend
from pc_drake.planning.descent import bidirectional_descent
from pc_drake.planning.fast_field import NumpyTimeField

pytestmark = pytest.mark.skipif(not available(), reason="numba is not installed")


@pytest.mark.parametrize("activation,smooth,fourier,blocks", [("elu", False, 8, 2), ("softplus", True, 8, 1),
                                                               ("elu", True, 0, 0)])
def test_values_and_gradients_match_the_numpy_field(activation, smooth, fourier, blocks):
    cfg = TimeFieldConfig(dof=5, width=16, encoder_blocks=blocks, generator_blocks=blocks, fourier_features=fourier,
                          activation=activation, smooth_symmetric=smooth, seed=3)
    numpy_field = NumpyTimeField(TimeField(cfg).double())
    compiled = CompiledTimeField(numpy_field)
    rng = np.random.default_rng(0)
    for rows in (1, 7):
        xs, xg = rng.random((rows, 5)) - 0.5, rng.random((rows, 5)) - 0.5
        for ours, theirs in zip(compiled.value_and_grad(xs, xg), numpy_field.value_and_grad(xs, xg)):
            np.testing.assert_allclose(ours, theirs, rtol=1e-10, atol=1e-12)


def test_expm1_without_a_library_call_is_as_accurate_as_numpy():
    """The ELU's expm1 (``_expm1_neg``, written out so that its loop vectorizes) against NumPy's, from
    -1e-300 to -700, and the activation in float32 within one unit in the last place of NumPy's."""
    from pc_drake.planning.compiled_field import _act, _expm1_neg

    v = -np.logspace(-300, np.log10(700.0), 20001)
    ours = np.array([_expm1_neg(x) for x in v])
    theirs = np.expm1(np.maximum(v, -104.0))
    assert np.max(np.abs(ours - theirs) / np.abs(theirs)) < 2e-15
    assert _expm1_neg(0.0) == 0.0
    x = np.random.default_rng(0).normal(0.0, 3.0, (64, 48)).astype(np.float32)
    y, d = _act(x, 0)
    ref = np.where(x > 0, x, np.expm1(np.minimum(x, 0.0)))
    assert y.dtype == np.float32 and np.all(np.abs(y - ref) <= np.spacing(np.abs(ref)))
    np.testing.assert_array_equal(d, np.where(x > 0, np.float32(1.0), y + np.float32(1.0)))


@pytest.mark.parametrize("dof,table_size,fourier,hashed", [(3, 2 ** 17, 8, "none"), (3, 64, 0, "all"),
                                                           (6, 2 ** 17, 8, "some")])
def test_feature_grids_match_the_numpy_field(dof, table_size, fourier, hashed):
    """Feature grids (dense levels, and levels hashed into a table smaller than the grid): values and
    gradients as the NumPy field's, for rows inside the box and beyond its faces."""
    import torch

    cfg = TimeFieldConfig(dof=dof, width=16, encoder_blocks=1, generator_blocks=1, fourier_features=fourier,
                          grid_levels=4, grid_table_size=table_size, seed=3)
    model = TimeField(cfg).double()
    assert hashed == {0: "none", len(model.grid.hashed): "all"}.get(sum(model.grid.hashed), "some")
    with torch.no_grad():  # features of the size a trained field has, not the initial 1e-4
        for table in model.grid.tables:
            table.normal_(generator=torch.Generator().manual_seed(4))
    numpy_field = NumpyTimeField(model)
    compiled = CompiledTimeField(numpy_field)
    rng = np.random.default_rng(0)
    for rows in (1, 7):
        xs, xg = rng.random((rows, dof)) - 0.5, rng.random((rows, dof)) - 0.5
        xs[0, 0], xg[-1, -1] = 0.7, -0.5  # beyond a face; on one
        ours, theirs = compiled.value_and_grad(xs, xg), numpy_field.value_and_grad(xs, xg)
        assert np.abs(theirs[1]).max() > 0.1  # the grids move the gradient
        for a, b in zip(ours, theirs):
            np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("name", ["arm4_crafted", "ur5_single_cabinet", "se2_triangle_cluttered",
                                  "se2_line_cluttered"])
def test_descent_matches_the_numpy_descent(name, scene_by_name):
    scene = scene_by_name(name)
    planner = TimeFieldPlanner.load(scene, config=PlannerConfig(adaptive=False))
    numpy_field = NumpyTimeField(planner.model)
    compiled = CompiledTimeField(numpy_field)
    rng = np.random.default_rng(1)
    xs, xg = rng.random((5, scene.dof)) - 0.5, rng.random((5, scene.dof)) - 0.5
    # step for step: each compiled step against the NumPy loop's step from the same state (a whole
    # descent that wanders in a local minimum amplifies round-off, 1e-15 apart as BLAS and loops add
    # in other orders, to 1e-9 within 30 steps, so whole runs are compared more loosely)
    b = compiled.descend(xs, xg, alpha=0.02, tol=0.04, max_iters=60, patience=40)
    for k in range(int(b.iterations.max())):
        rows = np.nonzero(b.iterations > k)[0]
        a = bidirectional_descent(NumpyBackend(numpy_field), b.start_branch[k, rows], b.goal_branch[k, rows],
                                  max_iters=1)
        np.testing.assert_allclose(a.start_branch[1], b.start_branch[k + 1, rows], rtol=0, atol=1e-12)
        np.testing.assert_allclose(a.goal_branch[1], b.goal_branch[k + 1, rows], rtol=0, atol=1e-12)
    # whole runs: the same stopping decisions, the same paths up to the amplified round-off
    a = bidirectional_descent(NumpyBackend(numpy_field), xs, xg, max_iters=30)
    b = compiled.descend(xs, xg, alpha=0.02, tol=0.04, max_iters=30, patience=40)
    np.testing.assert_array_equal(a.iterations, b.iterations)
    np.testing.assert_array_equal(a.converged, b.converged)
    for k in range(len(xs)):
        np.testing.assert_allclose(a.path(k), b.path(k), rtol=0, atol=1e-6)


@pytest.mark.parametrize("name", ["arm4_crafted", "ur5_single_cabinet"])
def test_float32_arithmetic_agrees_with_float64(name, scene_by_name):
    """compiled_precision 'float32': T and its gradients within float32's round-off of the float64
    field, one descent step alike, and a planner whose successes pass the dense exact check."""
    scene = scene_by_name(name)
    planner = TimeFieldPlanner.load(scene, config=PlannerConfig(adaptive=False, compiled_precision="float32"))
    numpy_field = NumpyTimeField(planner.model)
    single = CompiledTimeField(numpy_field, np.float32)
    assert single.params[0].dtype == np.float32
    rng = np.random.default_rng(2)
    xs, xg = rng.random((9, scene.dof)) - 0.5, rng.random((9, scene.dof)) - 0.5
    (t32, s32, g32), (t64, s64, g64) = single.value_and_grad(xs, xg), numpy_field.value_and_grad(xs, xg)
    assert t32.dtype == np.float32
    np.testing.assert_allclose(t32, t64, rtol=1e-5)
    for ours, theirs in ((s32, s64), (g32, g64)):
        np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-4 * np.abs(theirs).max())
    a = single.descend(xs, xg, alpha=0.02, tol=0.04, max_iters=1, patience=40)
    b = bidirectional_descent(NumpyBackend(numpy_field), xs, xg, max_iters=1)
    assert a.start_branch.dtype == np.float64  # the states stay float64
    np.testing.assert_allclose(a.start_branch[1], b.start_branch[1], rtol=0, atol=1e-5)
    pairs = [scene.sample_free(2, np.random.default_rng(s)) for s in range(6)]
    for q in pairs:
        r = planner.plan(q[0], q[1])
        assert not r.success or scene.check_path(r.path, exact=True).free  # Drake on every sample
    with pytest.raises(Exception, match="compiled_precision"):
        PlannerConfig(compiled_precision="float16")
