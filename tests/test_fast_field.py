"""The NumPy fast path of the time field against torch autograd (the slow, independent path)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from pc_drake.errors import ConfigurationError
from pc_drake.model.time_field import TimeField, TimeFieldConfig
from pc_drake.planning import PlannerConfig, TimeFieldPlanner
from pc_drake.planning.backends import NumpyBackend, TorchBackend
from pc_drake.planning.descent import bidirectional_descent
from pc_drake.planning.fast_field import NumpyTimeField


@pytest.mark.parametrize("activation,smooth,fourier", [("elu", False, 8), ("softplus", True, 8), ("elu", True, 0)])
def test_value_and_gradients_match_autograd(activation, smooth, fourier):
    cfg = TimeFieldConfig(dof=5, width=16, encoder_blocks=2, generator_blocks=1, fourier_features=fourier,
                          activation=activation, smooth_symmetric=smooth, seed=3)
    model = TimeField(cfg).double()
    fast = NumpyTimeField(model)
    rng = np.random.default_rng(0)
    xs, xg = rng.random((7, 5)) - 0.5, rng.random((7, 5)) - 0.5
    T, gs, gg = fast.value_and_grad(xs, xg)
    a = torch.tensor(xs, requires_grad=True)
    b = torch.tensor(xg, requires_grad=True)
    Tt = model.travel_time(a, b)
    ga, gb = torch.autograd.grad(Tt.sum(), (a, b))
    np.testing.assert_allclose(T, Tt.detach().numpy(), rtol=1e-10)
    np.testing.assert_allclose(gs, ga.numpy(), rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(gg, gb.numpy(), rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(fast.tau(xs, xg), model.tau(a, b).detach().numpy(), rtol=1e-10)


def test_descent_on_the_numpy_field_matches_the_descent_on_torch_autograd(arm4):
    planner = TimeFieldPlanner.load(arm4, config=PlannerConfig(adaptive=False))
    model = planner.model.double()
    fast = NumpyTimeField(model)
    rng = np.random.default_rng(1)
    xs, xg = rng.random((6, 4)) * 0.6 - 0.3, rng.random((6, 4)) * 0.6 - 0.3
    a = bidirectional_descent(NumpyBackend(fast), xs, xg, max_iters=25)
    b = bidirectional_descent(TorchBackend(model), torch.tensor(xs), torch.tensor(xg), max_iters=25)
    np.testing.assert_array_equal(a.iterations, b.iterations)
    np.testing.assert_allclose(a.start_branch, b.start_branch, atol=1e-9)  # 25 steps: no drift yet
    np.testing.assert_allclose(a.goal_branch, b.goal_branch, atol=1e-9)
    np.testing.assert_allclose(NumpyBackend(fast).travel_time(xs, xg), TorchBackend(model).travel_time(xs, xg),
                               rtol=1e-10)


def test_planner_backends_agree(arm4):
    from pc_drake.planning import make_test_pairs

    pairs = make_test_pairs(arm4, 12, seed=4)
    out = {}
    for backend in ("torch", "numpy"):
        planner = TimeFieldPlanner.load(arm4, config=PlannerConfig(adaptive=False, backend=backend))
        out[backend] = planner.plan_many(pairs.q_start, pairs.q_goal)
    agree = np.mean([a.success == b.success for a, b in zip(out["torch"], out["numpy"])])
    assert agree >= 0.9  # float32 torch vs float64 numpy: a borderline query may tip either way
    for r in out["numpy"]:
        if r.success:
            assert arm4.check_path(r.path).free
    with pytest.raises(ConfigurationError, match="backend"):
        TimeFieldPlanner.load(arm4, config=PlannerConfig(backend="cuda"))


def test_the_planner_picks_its_backend_by_rows_and_model(arm4):
    """``auto``: the compiled (or NumPy) backend for few rows on a CPU, torch for many; a field that
    is not a ``TimeField`` has only its torch form, and asking for another is a one-line error."""
    from pc_drake.planning.backends import BACKENDS
    from pc_drake.planning.compiled_field import available

    planner = TimeFieldPlanner.load(arm4, config=PlannerConfig(adaptive=False))
    few = planner.backends.pick(1)
    assert few.name == ("compiled" if available() else "numpy")
    assert planner.backends.pick(planner.config.numpy_max_batch + 1).name == "torch"
    assert set(BACKENDS) == {"torch", "numpy", "compiled"}

    class Straight(torch.nn.Module):
        def travel_time(self, xs, xg):
            return torch.linalg.norm(xg - xs, dim=-1)

    custom = TimeFieldPlanner(arm4, Straight(), PlannerConfig(adaptive=False))
    assert custom.backends.pick(1).name == "torch"
    with pytest.raises(ConfigurationError, match="needs a TimeField"):
        TimeFieldPlanner(arm4, Straight(), PlannerConfig(backend="numpy")).backends.pick(1)


def test_the_torch_velocities_follow_the_model_precision_and_device(arm4):
    """``bidirectional_descent`` on a bare torch model steps with the model's own dtype and device."""
    from pc_drake.model.velocity import TorchVelocities

    model = TimeFieldPlanner.load(arm4, config=PlannerConfig(adaptive=False)).model
    v = TorchVelocities(model.double())
    first = next(model.parameters())
    assert v.dtype == torch.float64 and v.device == first.device
    xs = np.random.default_rng(0).random((3, 4)) - 0.5
    vs, vg = v.velocities(xs, -xs)
    assert vs.dtype == np.float64 and vs.shape == (3, 4) and np.all(np.linalg.norm(vs, axis=1) <= 1 + 1e-9)
