"""The descent velocity of a time field: v = -grad T / |grad T|^2, whose norm is the field's speed.

Training (the monotonic and optimal constraints walk waypoints along it) and planning (the
bidirectional descent) both step along it, so it lives with the model.
"""

from __future__ import annotations

import numpy as np
import torch

__all__ = ["descent_velocities", "TorchVelocities"]

_EPS = 1e-12


def descent_velocities(field, xs: torch.Tensor, xg: torch.Tensor):
    """T(s, g) ``(B,)`` and the per-row descent velocities for the start and the goal ``(B, dof)``.

    The velocity's norm is the predicted speed S = 1 / |grad T|, capped at 1.
    """
    with torch.enable_grad():
        xs = xs.detach().requires_grad_(True)
        xg = xg.detach().requires_grad_(True)
        T = field.travel_time(xs, xg)
        gs, gg = torch.autograd.grad(T.sum(), (xs, xg))

    def velocity(grad):
        norm2 = (grad * grad).sum(-1, keepdim=True).clamp_min(_EPS)
        v = -grad / norm2
        # |v| = 1/|grad T| = S; cap at 1 (v_max) where the field is nearly flat
        return v / v.norm(dim=-1, keepdim=True).clamp_min(1.0)

    return T.detach(), velocity(gs), velocity(gg)


class TorchVelocities:
    """A torch time field's T and descent velocities on NumPy rows (float64 out), by autograd, in
    the model's precision and on its device: the form the descent loop steps with."""

    def __init__(self, model, device=None):
        self.model = model
        first = next(iter(model.parameters()), None) if hasattr(model, "parameters") else None
        self.dtype = first.dtype if first is not None else torch.float32
        # the model's device unless told (a parameterless field: the CPU)
        self.device = torch.device(device) if device is not None else (first.device if first is not None
                                                                          else torch.device("cpu"))

    def _tensor(self, x) -> torch.Tensor:
        if isinstance(x, torch.Tensor):
            return x.detach().to(self.device, self.dtype)
        return torch.as_tensor(np.asarray(x), dtype=self.dtype, device=self.device)

    def travel_time(self, xs, xg) -> np.ndarray:
        with torch.no_grad():
            return self.model.travel_time(self._tensor(xs), self._tensor(xg)).cpu().numpy().astype(float)

    def velocities(self, xs, xg) -> tuple[np.ndarray, np.ndarray]:
        _, vs, vg = descent_velocities(self.model, self._tensor(xs), self._tensor(xg))
        return vs.cpu().numpy().astype(float), vg.cpu().numpy().astype(float)
