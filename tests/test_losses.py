"""Loss terms against independent computations."""

import pytest
import torch

from pc_drake.model import TimeField, TimeFieldConfig
from pc_drake.training.losses import (
    eikonal_speeds, laplacian, monotonic_loss, optimal_loss, speed_loss, tau_and_gradients, viscous_speed,
)



@pytest.fixture(autouse=True)
def _double():
    old = torch.get_default_dtype()
    torch.set_default_dtype(torch.float64)
    yield
    torch.set_default_dtype(old)


class ConstantTau(torch.nn.Module):
    """tau = c: T = |s - g| / c solves the Eikonal equation with speed c everywhere."""

    def __init__(self, c):
        super().__init__()
        self.c = c

    def tau(self, xs, xg):
        return self.c + 0.0 * (xs.sum(-1) + xg.sum(-1))

    def travel_time(self, xs, xg):
        return torch.linalg.norm(xg - xs, dim=-1) / self.tau(xs, xg)


def _net(dof=3, seed=0):
    return TimeField(TimeFieldConfig(dof=dof, width=16, encoder_blocks=1, generator_blocks=1, fourier_features=4,
                                     seed=seed)).double()


def test_speed_loss_is_zero_for_an_exact_solution():
    field = ConstantTau(0.7)
    xs, xg = torch.rand(50, 3) - 0.5, torch.rand(50, 3) - 0.5
    tau, gs, gg, a, b = tau_and_gradients(field, xs, xg)
    S_s, S_g = eikonal_speeds(tau, gs, gg, b - a)
    assert torch.allclose(S_s, torch.full_like(S_s, 0.7)) and torch.allclose(S_g, torch.full_like(S_g, 0.7))
    true = torch.full((50,), 0.7)
    assert float(speed_loss(S_s, S_g, true, true).detach()) < 1e-12
    # and positive when the target speed is wrong
    assert float(speed_loss(S_s, S_g, true * 0.5, true).detach()) > 0.1


def test_eikonal_speed_equals_one_over_grad_T_by_autograd():
    net = _net()
    xs = (torch.rand(20, 3) - 0.5).requires_grad_(True)
    xg = (torch.rand(20, 3) - 0.5).requires_grad_(True)
    tau, gs, gg, a, b = tau_and_gradients(net, xs, xg)
    S_s, S_g = eikonal_speeds(tau, gs, gg, b - a)
    T = net.travel_time(xs, xg)
    dTs, dTg = torch.autograd.grad(T.sum(), (xs, xg))
    assert torch.allclose(S_s, 1 / dTs.norm(dim=-1), rtol=1e-8)
    assert torch.allclose(S_g, 1 / dTg.norm(dim=-1), rtol=1e-8)


def test_tau_gradient_matches_finite_differences():
    net = _net()
    xs, xg = torch.rand(5, 3) - 0.5, torch.rand(5, 3) - 0.5
    _, gs, _, _, _ = tau_and_gradients(net, xs, xg, create_graph=False)
    h = 1e-6
    for i in range(3):
        e = torch.zeros(3)
        e[i] = h
        fd = (net.tau(xs + e, xg) - net.tau(xs - e, xg)) / (2 * h)
        assert torch.allclose(gs[:, i], fd, atol=1e-7)


def test_laplacian_matches_finite_differences():
    net = _net()
    gen = torch.Generator().manual_seed(1)
    # float64 inputs: a second difference with h = 1e-4 needs them (float32 rounds h itself)
    xs = torch.rand(4, 3, generator=gen, dtype=torch.float64) - 0.5
    xg = torch.rand(4, 3, generator=gen, dtype=torch.float64) - 0.5
    tau, gs, gg, a, b = tau_and_gradients(net, xs, xg)
    lap = laplacian(gs, a)
    h = 1e-4
    fd = torch.zeros(4)
    with torch.no_grad():
        base = net.tau(xs, xg)
        for i in range(3):
            e = torch.zeros(3)
            e[i] = h
            fd += (net.tau(xs + e, xg) - 2 * base + net.tau(xs - e, xg)) / h**2
    assert torch.allclose(lap, fd, atol=1e-4)
    S = torch.full((4,), 0.5)
    assert torch.allclose(viscous_speed(S, torch.zeros(4), 0.001), S)


def test_hutchinson_laplacian_is_unbiased():
    net = _net()
    gen = torch.Generator().manual_seed(2)
    xs = torch.rand(4, 3, generator=gen, dtype=torch.float64) - 0.5
    xg = torch.rand(4, 3, generator=gen, dtype=torch.float64) - 0.5
    tau, gs, gg, a, b = tau_and_gradients(net, xs, xg)
    exact = laplacian(gs, a)
    gen = torch.Generator().manual_seed(0)
    estimate = laplacian(gs, a, probes=4000, generator=gen)
    assert torch.allclose(estimate, exact, atol=0.05 * exact.abs().max().item() + 1e-6)
    one = laplacian(gs, a, probes=1, generator=gen)
    assert one.shape == exact.shape and torch.isfinite(one).all()


def test_symmetry():
    net = _net()
    xs, xg = torch.rand(10, 3) - 0.5, torch.rand(10, 3) - 0.5
    assert torch.allclose(net.travel_time(xs, xg), net.travel_time(xg, xs))
    smooth = TimeField(TimeFieldConfig(dof=3, width=8, encoder_blocks=1, generator_blocks=1, smooth_symmetric=True))
    assert torch.allclose(smooth.travel_time(xs, xg), smooth.travel_time(xg, xs))


def test_constraint_terms():
    T_sg = torch.tensor([1.0, 1.0, 1.0])
    T_sw = torch.tensor([0.5, 1.5, 0.2])
    T_wg = torch.tensor([0.6, 0.4, 0.3])
    # monotonic: only the second pair violates (T_sw > T_sg by 0.5)
    assert torch.isclose(monotonic_loss(T_sg, T_sw, T_wg), torch.tensor(0.5 / 3))
    # optimal: the third pair shortcuts (1.0 > 0.2 + 0.3 by 0.5)
    assert torch.isclose(optimal_loss(T_sg, T_sw, T_wg), torch.tensor(0.5 / 3))
    ok = torch.tensor([0.5]), torch.tensor([0.5]), torch.tensor([0.5])
    assert float(monotonic_loss(*ok)) == 0.0 and float(optimal_loss(torch.tensor([1.0]), *ok[:2])) == 0.0
    empty = torch.zeros(0)
    assert float(monotonic_loss(empty, empty, empty)) == 0.0


def test_every_training_method_has_its_objective():
    from pc_drake.training.config import METHODS
    from pc_drake.training.objectives import OBJECTIVES, PCObjective, PNTFieldsObjective

    assert set(OBJECTIVES) == set(METHODS)
    assert [name for name, o in OBJECTIVES.items() if o.constrained] == ["pc"]
    assert isinstance(OBJECTIVES["pc"], PCObjective) and isinstance(OBJECTIVES["pntfields"], PNTFieldsObjective)
