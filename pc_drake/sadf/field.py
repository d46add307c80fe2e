"""The articulated SADF: the robot's distance to the environment is the minimum over its
links of each link's rigid SADF at the link's pose from the batched torch forward kinematics.
One environment network serves every link (the shape is an input); each link's shape feature
is computed once, when the field is built."""

from __future__ import annotations

import numpy as np
import torch

from pc_drake.errors import ConfigurationError

__all__ = ["ArticulatedSADF"]


class ArticulatedSADF:
    """Batched learned clearance of a scene's robot.

    Args:
        scene: the ``Scene``.
        net: a trained ``SADFNet`` for the scene's environment.
        shapes: the ``LinkShape`` list (``shapes.link_shapes(scene)``).
    """

    def __init__(self, scene, net, shapes, *, device="cpu"):
        self.scene, self.device = scene, torch.device(device)
        self.net = net.to(self.device).eval()
        self.kin = scene.torch_kinematics(device=self.device, dtype=torch.float32)
        names = self.kin.body_names
        unknown = [s.name for s in shapes if s.name not in names]
        if unknown:
            raise ConfigurationError(f"unknown link(s) {', '.join(unknown)} for scene {scene.name!r}")
        self.shapes = list(shapes)
        self.link_names = [s.name for s in shapes]
        self.link_index = torch.as_tensor([names.index(n) for n in self.link_names], device=self.device)
        self.sparse = torch.as_tensor(np.stack([s.sparse for s in shapes]), dtype=torch.float32, device=self.device)
        dense = torch.as_tensor(np.stack([s.dense for s in shapes]), dtype=torch.float32, device=self.device)
        with torch.no_grad():
            self.features = self.net.encoder(dense, self.sparse)  # (L, P, F): once per shape
            self.bias = self.net.shape_bias(self.features)  # (L, P, 32)

    def world_points(self, q: torch.Tensor) -> torch.Tensor:
        """``q (B, dof)`` rad -> sparse points of every link in the world ``(B, L, P, 3)``."""
        poses = self.kin(q)[:, self.link_index]  # (B, L, 4, 4)
        R, t = poses[..., :3, :3], poses[..., :3, 3]
        return torch.einsum("blij,lpj->blpi", R, self.sparse) + t.unsqueeze(2)

    def link_distances(self, q) -> torch.Tensor:
        """Per-link learned distances ``(B, L)`` (m) for configurations ``q (B, dof)`` (rad)."""
        q = torch.as_tensor(np.asarray(q) if not isinstance(q, torch.Tensor) else q, dtype=torch.float32,
                            device=self.device)
        if q.ndim != 2 or q.shape[1] != self.scene.dof:
            raise ConfigurationError(f"q must be (B, {self.scene.dof}), got {tuple(q.shape)}")
        with torch.no_grad():
            dist, _ = self.net(self.world_points(q), bias=self.bias.unsqueeze(0))
        return dist

    def distance(self, q) -> np.ndarray:
        """Robot-environment distance ``(B,)`` (m): the minimum over the links."""
        return self.link_distances(q).min(dim=1).values.cpu().numpy()

    def is_free(self, q, margin: float | None = None) -> np.ndarray:
        """Learned collision check at the scene's ``d_min`` margin (environment only)."""
        m = self.scene.d_min if margin is None else margin
        return self.distance(q) >= m
