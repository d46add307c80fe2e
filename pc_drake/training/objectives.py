"""Training methods as objectives: what each method minimizes at a step.

The trainer draws the batches, steps the optimizer, schedules and checkpoints; an objective says
which terms make the loss (``terms``) and what is backpropagated (``backward_loss``):

* ``ntfields``: the isotropic speed loss.
* ``pntfields``: speed loss with P-NTFields' viscosity term (Laplacian of tau), the progressive speed
  target, and the loss scaled by the previous block's loss.
* ``pc``: the speed loss plus the monotonic and optimal constraints on waypoints planned by the
  network itself (collision-free waypoints only) after the warm-up, and the roadmap's value and
  direction anchors and the Bellman consistency over its edges when their weights are set.

``OBJECTIVES`` maps a ``TrainConfig.method`` to its objective.
"""

from __future__ import annotations

import numpy as np
import torch

from pc_drake.model.velocity import descent_velocities
from pc_drake.training.losses import (
    anchor_loss, bellman_loss, direction_loss, eikonal_speeds, laplacian, monotonic_loss, optimal_loss, speed_loss,
    tau_and_gradients, viscous_speed,
)

__all__ = ["bellman_targets", "Objective", "NTFieldsObjective", "PNTFieldsObjective", "PCObjective", "OBJECTIVES", "TERMS"]

TERMS = ("speed", "monotonic", "optimal", "anchor", "direction", "bellman")
"""The loss terms every step logs (0 where a method has no such term)."""


class Objective:
    """The isotropic speed loss (NTFields); subclasses add terms or change the speed term."""

    name = "ntfields"
    constrained = False
    """Whether the method has the constraint phase (after ``constraint_start``), whose steps cost more."""

    @staticmethod
    def predicted_speeds(trainer, idx):
        """The field's speeds at both ends of pairs ``idx`` (Eikonal), with the gradients and inputs
        the double backward needs: ``(S_s, S_g, grad_s, grad_g, xs, xg)``."""
        tau, gs, gg, xs_, xg_ = tau_and_gradients(trainer.model, trainer.xs[idx], trainer.xg[idx], create_graph=True)
        S_s, S_g = eikonal_speeds(tau, gs, gg, xg_ - xs_)
        return S_s, S_g, gs, gg, xs_, xg_

    def speed_term(self, trainer, idx) -> torch.Tensor:
        S_s, S_g = self.predicted_speeds(trainer, idx)[:2]
        return speed_loss(S_s, S_g, trainer.ss[idx], trainer.sg[idx])

    def terms(self, trainer, idx) -> dict[str, tuple[float, torch.Tensor]]:
        """``{term: (weight, value)}`` of this step; the loss is their weighted sum."""
        return {"speed": (1.0, self.speed_term(trainer, idx))}

    def backward_loss(self, trainer, loss: torch.Tensor) -> torch.Tensor:
        """What the optimizer's step descends."""
        return loss


class NTFieldsObjective(Objective):
    """NTFields: the isotropic speed loss alone."""


class PNTFieldsObjective(Objective):
    """P-NTFields: the viscous speed (Laplacian of tau), the progressive target, block-scaled loss."""

    name = "pntfields"

    def speed_term(self, trainer, idx) -> torch.Tensor:
        c = trainer.config
        S_s, S_g, gs, gg, xs_, xg_ = self.predicted_speeds(trainer, idx)
        k = c.laplacian_probes
        S_s = viscous_speed(S_s, laplacian(gs, xs_, probes=k, generator=trainer.generator), c.viscosity_gamma)
        S_g = viscous_speed(S_g, laplacian(gg, xg_, probes=k, generator=trainer.generator), c.viscosity_gamma)
        a = c.progressive_start + (1 - c.progressive_start) * min(1.0, trainer.progress_fraction() / 0.8)
        true_s, true_g = a * trainer.ss[idx] + 1 - a, a * trainer.sg[idx] + 1 - a
        return speed_loss(S_s, S_g, true_s, true_g)

    def backward_loss(self, trainer, loss: torch.Tensor) -> torch.Tensor:
        return loss / trainer.prev_block_loss if trainer.prev_block_loss else loss


class PCObjective(Objective):
    """PC-Planner: the speed loss, the monotonic and optimal constraints, the roadmap anchors."""

    name = "pc"
    constrained = True

    def terms(self, trainer, idx) -> dict[str, tuple[float, torch.Tensor]]:
        c = trainer.config
        out = super().terms(trainer, idx)
        if trainer.anchor_time is not None:
            out["anchor"] = (c.anchor_weight, self.anchor_term(trainer))
        if trainer.direction_data is not None:
            out["direction"] = (c.direction_weight, self.direction_term(trainer))
        if trainer.bellman is not None:
            out["bellman"] = (c.bellman_weight, self.bellman_term(trainer))
        if trainer.constraints_on():
            l_m, l_o = self.constraint_terms(trainer)
            out["monotonic"], out["optimal"] = (c.lambda_m, l_m), (c.lambda_o, l_o)
        return out

    @staticmethod
    def constraint_terms(trainer) -> tuple[torch.Tensor, torch.Tensor]:
        """Monotonic and optimal losses on waypoints planned by the current network."""
        c, gen, dev = trainer.config, trainer.generator, trainer.device
        idx = trainer._batch(c.constraint_batch, trainer.constraint_weights)
        s, g = trainer.xs[idx], trainer.xg[idx]
        k = int(torch.randint(1, c.waypoint_max_steps + 1, (1,), generator=gen))
        ws, wg = s.clone(), g.clone()
        for _ in range(k):
            _, vs, vg = descent_velocities(trainer.model, ws, wg)
            ws = (ws + c.waypoint_alpha * vs).clamp(-0.5, 0.5)
            wg = (wg + c.waypoint_alpha * vg).clamp(-0.5, 0.5)
        coin = torch.rand(len(idx), generator=gen).to(dev) < 0.5
        w = torch.where(coin[:, None], ws, wg).detach()
        free = torch.as_tensor(np.asarray(trainer.oracle(w.cpu().numpy()), dtype=bool), device=dev)
        trainer.constraint_stats["waypoints"] += len(w)
        trainer.constraint_stats["kept"] += int(free.sum())
        s, g, w = s[free], g[free], w[free]
        n = len(s)  # one batched forward for T(s,g), T(s,w), T(w,g)
        T = trainer.model.travel_time(torch.cat([s, s, w]), torch.cat([g, w, g]))
        T_sg, T_sw, T_wg = T[:n], T[n:2 * n], T[2 * n:]
        return monotonic_loss(T_sg, T_sw, T_wg), optimal_loss(T_sg, T_sw, T_wg)

    @staticmethod
    def anchor_term(trainer) -> torch.Tensor:
        """The anchors' band loss on a random batch of anchor pairs (the roadmap's or the grid's)."""
        c = trainer.config
        idx = torch.randint(0, len(trainer.anchor_time), (c.anchor_batch,), generator=trainer.generator).to(trainer.device)
        T = trainer.model.travel_time(trainer.anchor_xs[idx], trainer.anchor_xg[idx])
        return anchor_loss(T, trainer.anchor_time[idx], trainer.anchor_slack)

    @staticmethod
    def direction_term(trainer) -> torch.Tensor:
        """The direction anchors' loss on a random batch: the descent direction at each start against
        the roadmap route's."""
        xs, xg, d = trainer.direction_data
        idx = torch.randint(0, len(d), (trainer.config.direction_batch,), generator=trainer.generator).to(trainer.device)
        x = xs[idx].clone().requires_grad_(True)
        T = trainer.model.travel_time(x, xg[idx])
        grad_s = torch.autograd.grad(T.sum(), x, create_graph=True)[0]
        return direction_loss(grad_s, d[idx])


    @staticmethod
    def bellman_term(trainer) -> torch.Tensor:
        """T at a batch of roadmap nodes against the one-hop backup over their edges, the field's own
        T(j, g) at the neighbours as the target (no gradient through it)."""
        g, c, gen, dev = trainer.bellman, trainer.config, trainer.generator, trainer.device
        n = c.bellman_batch
        i = g["states"][torch.randint(0, len(g["states"]), (n,), generator=gen)]
        near = g["near"][i, torch.randint(0, g["near"].shape[1], (n,), generator=gen)]
        anywhere = torch.randint(0, len(g["x"]), (n,), generator=gen)
        anywhere = torch.where(g["component"][anywhere] == g["component"][i], anywhere, near)
        goal = torch.where(torch.rand(n, generator=gen) < c.bellman.near_share, near, anywhere)
        keep = goal != i
        i, goal = i[keep], goal[keep]
        target = bellman_targets(trainer.model, g, i, goal)
        T = trainer.model.travel_time(g["x"][i].to(dev), g["x"][goal].to(dev))
        return bellman_loss(T, target)


def bellman_targets(model, graph: dict, nodes: torch.Tensor, goals: torch.Tensor) -> torch.Tensor:
    """The one-hop backups ``min_j c_ij + T(j, g)`` ``(B,)`` for roadmap ``nodes`` and ``goals``
    (node indices), over each node's edge table (``BellmanGraph`` as tensors), with the ``model``'s T
    at the neighbours (exactly 0 at the goal itself), without gradient."""
    nbr, x = graph["neighbors"][nodes], graph["x"]
    dev = next(model.parameters()).device
    with torch.no_grad():
        k = nbr.shape[1]
        t_next = model.travel_time(x[nbr.reshape(-1)].to(dev), x[goals].repeat_interleave(k, 0).to(dev)).reshape(-1, k)
        t_next = torch.where((nbr == goals[:, None]).to(dev), torch.zeros_like(t_next), t_next)
        return (graph["cost"][nodes].to(dev) + t_next).min(dim=1).values


OBJECTIVES: dict[str, Objective] = {o.name: o for o in (NTFieldsObjective(), PNTFieldsObjective(), PCObjective())}
