"""The articulated SADF: the robot's distance to the environment is the minimum over its
links of each link's rigid SADF at the link's pose from the batched torch forward kinematics.
One environment network serves every link (the shape is an input); each link's shape feature
is computed once, when the field is built.

Fast path. Configurations are evaluated in chunks (``chunk``: the per-point tensors then stay in
cache, about 1.5x faster on a CPU than one large batch). A query that only needs the distance up
to a ``cutoff`` (the speed model saturates at d_max, the collision check only asks about d_min)
skips the links that certainly lie beyond it: where the environment is made of boxes, the exact
distance from the centre of a link's bounding sphere minus its radius is a lower bound of the
link's true distance, and links whose bound reaches the cutoff report the cutoff without running
the network."""

from __future__ import annotations

import hashlib
from typing import TYPE_CHECKING

import numpy as np
import torch

from pc_drake.errors import ConfigurationError, SceneError
from pc_drake.sadf.points import BoxEnvironment

if TYPE_CHECKING:
    from pc_drake.scene.scene import Scene

__all__ = ["ArticulatedSADF"]


class ArticulatedSADF:
    """Batched learned clearance of a scene's robot.

    Args:
        scene: the ``Scene``.
        net: a trained ``SADFNet`` for the scene's environment.
        shapes: the ``LinkShape`` list (``shapes.link_shapes(scene)``).
    """

    def __init__(self, scene: Scene, net, shapes, *, device="cpu", chunk: int = 256):
        if chunk < 1:
            raise ConfigurationError(f"chunk must be at least 1, got {chunk}")
        self.scene, self.device, self.chunk = scene, torch.device(device), int(chunk)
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
        # bounding spheres of the links (body frame) over the dense surface cloud, with a margin for
        # the surface between samples
        lo, hi = dense.min(dim=1).values, dense.max(dim=1).values
        self.centres = 0.5 * (lo + hi)  # (L, 3)
        self.radii = 1.02 * (dense - self.centres[:, None]).norm(dim=-1).max(dim=1).values + 0.005  # (L,)
        self.env = self._box_environment(scene)

    def fingerprint(self) -> str:
        """16 hex digits identifying the learned field (network weights and link point clouds):
        part of the cache key of training data generated with it."""
        digest = hashlib.sha256()
        for name, tensor in sorted(self.net.state_dict().items()):
            digest.update(name.encode())
            digest.update(tensor.detach().cpu().contiguous().numpy().tobytes())
        for shape in self.shapes:
            digest.update(shape.name.encode())
            digest.update(np.ascontiguousarray(shape.sparse, dtype=np.float64).tobytes())
        return digest.hexdigest()[:16]

    def _box_environment(self, scene: Scene):
        """The exact box environment for the cull bound, or ``None`` (other shapes: no culling)."""

        try:
            return BoxEnvironment.from_scene(scene, dtype=torch.float32).to(self.device)
        except SceneError:
            return None

    def _link_frames(self, q: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``q (B, dof)`` -> the links' world rotations ``(B, L, 3, 3)`` and origins ``(B, L, 3)``."""
        poses = self.kin(q)[:, self.link_index]  # (B, L, 4, 4)
        return poses[..., :3, :3], poses[..., :3, 3]

    def world_points(self, q: torch.Tensor) -> torch.Tensor:
        """``q (B, dof)`` rad -> sparse points of every link in the world ``(B, L, P, 3)``."""
        R, t = self._link_frames(q)
        return torch.einsum("blij,lpj->blpi", R, self.sparse) + t.unsqueeze(2)

    def link_distances(self, q, *, cutoff: float | None = None) -> torch.Tensor:
        """Per-link learned distances ``(B, L)`` (m) for configurations ``q (B, dof)`` (rad).

        With ``cutoff`` (m) the distances are clipped to it and links certainly beyond it are not
        evaluated (see the module docs)."""
        q = torch.as_tensor(np.asarray(q) if not isinstance(q, torch.Tensor) else q, dtype=torch.float32,
                            device=self.device)
        if q.ndim != 2 or q.shape[1] != self.scene.dof:
            raise ConfigurationError(f"q must be (B, {self.scene.dof}), got {tuple(q.shape)}")
        out = torch.empty(len(q), len(self.link_names), device=self.device)
        with torch.no_grad():
            for start in range(0, len(q), self.chunk):
                out[start:start + self.chunk] = self._chunk_distances(q[start:start + self.chunk], cutoff)
        return out

    def _chunk_distances(self, q: torch.Tensor, cutoff: float | None) -> torch.Tensor:
        if cutoff is None or self.env is None:
            dist = self.net.shape_distance(self.world_points(q), self.bias.unsqueeze(0))
            return dist if cutoff is None else dist.clamp(max=cutoff)
        R, t = self._link_frames(q)
        centres = torch.einsum("blij,lj->bli", R, self.centres) + t
        near = self.env.distance(centres) - self.radii < cutoff  # (B, L)
        dist = torch.full(near.shape, float(cutoff), device=self.device)
        for link in range(len(self.link_names)):
            rows = near[:, link].nonzero().squeeze(1)
            if len(rows):
                points = torch.einsum("nij,pj->npi", R[rows, link], self.sparse[link]) + t[rows, link].unsqueeze(1)
                dist[rows, link] = self.net.shape_distance(points, self.bias[link]).clamp(max=cutoff)
        return dist

    def distance(self, q, *, cutoff: float | None = None) -> np.ndarray:
        """Robot-environment distance ``(B,)`` (m): the minimum over the links (clipped to ``cutoff``)."""
        return self.link_distances(q, cutoff=cutoff).min(dim=1).values.cpu().numpy()

    def is_free(self, q, margin: float | None = None) -> np.ndarray:
        """Learned collision check at the scene's ``d_min`` margin (environment only)."""
        m = self.scene.d_min if margin is None else margin
        return self.distance(q, cutoff=m) >= m
