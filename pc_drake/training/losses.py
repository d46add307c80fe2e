"""Loss terms of the time field, as pure batched tensor functions.

Notation: ``tau (B,)``, ``grad_s``/``grad_g (B, dof)`` its gradients, ``D = g - s``.
The predicted speed at the start and goal (1 / |grad T| written through tau):

    S(s) = tau^2 / sqrt(tau^2 + 2 tau <grad_s tau, D> + |D|^2 |grad_s tau|^2)
    S(g) = tau^2 / sqrt(tau^2 - 2 tau <grad_g tau, D> + |D|^2 |grad_g tau|^2)
"""

from __future__ import annotations

import math

import torch

__all__ = [
    "tau_and_gradients", "eikonal_speeds", "speed_loss", "monotonic_loss", "optimal_loss",
    "laplacian", "viscous_speed", "anchor_loss", "direction_loss",
]

_EPS = 1e-8


def tau_and_gradients(field, xs: torch.Tensor, xg: torch.Tensor, *, create_graph: bool = True):
    """tau(s, g) and its gradients w.r.t. s and g (differentiable when ``create_graph``)."""
    if not xs.requires_grad:
        xs = xs.clone().requires_grad_(True)
    if not xg.requires_grad:
        xg = xg.clone().requires_grad_(True)
    tau = field.tau(xs, xg)
    grad_s, grad_g = torch.autograd.grad(tau.sum(), (xs, xg), create_graph=create_graph)
    return tau, grad_s, grad_g, xs, xg


def eikonal_speeds(tau, grad_s, grad_g, D):
    """Predicted speeds (S(s), S(g)), each ``(B,)``, from tau and its gradients."""
    tau2 = tau * tau
    d2 = (D * D).sum(-1)
    ds = (grad_s * D).sum(-1)
    dg = (grad_g * D).sum(-1)
    den_s = tau2 + 2 * tau * ds + d2 * (grad_s * grad_s).sum(-1)
    den_g = tau2 - 2 * tau * dg + d2 * (grad_g * grad_g).sum(-1)
    return tau2 / torch.sqrt(den_s.clamp_min(_EPS)), tau2 / torch.sqrt(den_g.clamp_min(_EPS))


def speed_loss(S_pred_s, S_pred_g, S_true_s, S_true_g, weights=None):
    """Isotropic speed loss: sum over {s, g} of |1 - sqrt(S*/S)| + |1 - sqrt(S/S*)|, batch mean."""
    def term(pred, true):
        ratio = true / pred.clamp_min(_EPS)
        return (1 - torch.sqrt(ratio)).abs() + (1 - torch.sqrt(1 / ratio.clamp_min(_EPS))).abs()

    per_pair = term(S_pred_s, S_true_s) + term(S_pred_g, S_true_g)
    if weights is None:
        return per_pair.mean()
    return (per_pair * weights).sum() / weights.sum().clamp_min(_EPS)


def monotonic_loss(T_sg, T_sw, T_wg):
    """Mean of relu(T(s,w) - T(s,g)) + relu(T(w,g) - T(s,g)) (paper, monotonic constraint)."""
    if T_sg.numel() == 0:
        return T_sg.sum()
    return (torch.relu(T_sw - T_sg) + torch.relu(T_wg - T_sg)).mean()


def optimal_loss(T_sg, T_sw, T_wg):
    """Mean of relu(T(s,g) - T(s,w) - T(w,g)) (paper, optimal constraint)."""
    if T_sg.numel() == 0:
        return T_sg.sum()
    return torch.relu(T_sg - T_sw - T_wg).mean()


def laplacian(grad: torch.Tensor, x: torch.Tensor, *, probes: int = 0, generator: torch.Generator | None = None) -> torch.Tensor:
    """Laplacian of a scalar field given its (graph-connected) gradient ``grad (B, dof)`` w.r.t. ``x``.

    ``probes=0``: exact, one backward pass per dimension. ``probes=k``: Hutchinson's unbiased
    estimate with ``k`` Rademacher vectors v, mean of v^T H v (one backward pass each), which
    is what makes P-NTFields affordable on CPUs (see TrainConfig.laplacian_probes).
    """
    if probes <= 0:
        total = torch.zeros(grad.shape[0], dtype=grad.dtype, device=grad.device)
        for i in range(grad.shape[1]):
            second = torch.autograd.grad(grad[:, i].sum(), x, create_graph=True)[0]
            total = total + second[:, i]
        return total
    total = torch.zeros(grad.shape[0], dtype=grad.dtype, device=grad.device)
    for _ in range(probes):
        v = torch.randint(0, 2, grad.shape, generator=generator, device="cpu").to(grad.device, grad.dtype) * 2 - 1
        hv = torch.autograd.grad((grad * v).sum(), x, create_graph=True)[0]
        total = total + (hv * v).sum(-1)
    return total / probes


def viscous_speed(S, lap_tau, gamma: float):
    """P-NTFields' viscosity-regularized speed 1 / (1/S + gamma * Laplacian(tau))."""
    return 1.0 / (1.0 / S.clamp_min(_EPS) + gamma * lap_tau).clamp_min(_EPS)


def anchor_loss(T, upper, slack: float):
    """Mean of relu(log T - log U) + relu(log(U / (1 + slack)) - log T): T kept inside the band
    [U / (1 + slack), U] of a roadmap travel time ``U`` (``pc_drake.data.anchors``)."""
    if T.numel() == 0:
        return T.sum()
    log_t, log_u = torch.log(T.clamp_min(_EPS)), torch.log(upper.clamp_min(_EPS))
    return (torch.relu(log_t - log_u) + torch.relu(log_u - math.log1p(slack) - log_t)).mean()


def bellman_loss(T, target):
    """Mean smooth-L1 of log T - log target over the rows with a finite target: T at roadmap nodes
    fitted to its one-hop backup ``min_j c_ij + T(j, g)`` (``pc_drake.data.bellman``), in log so that
    near and far goals weigh alike."""
    ok = torch.isfinite(target) & (target > 0)
    if not bool(ok.any()):
        return T.sum() * 0.0
    r = torch.log(T[ok].clamp_min(_EPS)) - torch.log(target[ok])
    return torch.nn.functional.smooth_l1_loss(r, torch.zeros_like(r), beta=0.1)


def direction_loss(grad_s, direction):
    """Mean of 1 - cos(-grad_s T, d): the descent direction at the start kept along the unit
    direction ``d`` in which the roadmap's route leaves it (``pc_drake.data.anchors.roadmap_directions``)."""
    if grad_s.numel() == 0:
        return grad_s.sum()
    cos = -(grad_s * direction).sum(-1) / grad_s.norm(dim=-1).clamp_min(_EPS)
    return (1.0 - cos).mean()
