"""The point-cloud distance of the paper's ablation: the robot's clearance taken as the minimum
of the environment's exact signed distance at a few surface points of each link (32 by default,
the SADF's sparse cloud), instead of the exact shape-to-shape distance.

The environment's point distance is evaluated in closed form, batched: every manipulator
environment is built from boxes (Drake's mesh queries would see convex hulls, so furniture is
made of boxes), and the signed distance of a point to a box is exact and cheap. ``BoxEnvironment``
is checked against Drake's ``ComputeSignedDistanceToPoint`` in the tests; an environment with
another shape is refused with a clear error rather than approximated.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import torch

from pc_drake.errors import SceneError
from pc_drake.sadf.shapes import link_shapes
from pc_drake.scene.geometry import default_query_object, environment_geometry_ids
from pc_drake.scene.scene import speed_from_distance

if TYPE_CHECKING:
    from pc_drake.scene.scene import Scene

__all__ = ["BoxEnvironment", "box_signed_distance", "point_cloud_clearance", "points_speed_source"]


def box_signed_distance(points: torch.Tensor, rotations: torch.Tensor, centers: torch.Tensor,
                        half: torch.Tensor) -> torch.Tensor:
    """Signed distance of points ``(N, 3)`` to boxes ``(K,)``, shape ``(N, K)``.

    Boxes are given by world rotations ``(K, 3, 3)``, centres ``(K, 3)`` and half extents ``(K, 3)``;
    the distance is negative inside (minus the depth to the nearest face).
    """
    local = torch.einsum("kji,nkj->nki", rotations, points[:, None, :] - centers[None])  # R^T (p - c)
    q = local.abs() - half[None]
    outside = q.clamp(min=0.0).norm(dim=-1)
    inside = q.max(dim=-1).values.clamp(max=0.0)
    return outside + inside


class BoxEnvironment:
    """A scene's environment (every proximity geometry not on the robot) as world boxes."""

    def __init__(self, rotations: np.ndarray, centers: np.ndarray, half: np.ndarray, *, dtype=torch.float64):
        self.rotations = torch.as_tensor(rotations, dtype=dtype)
        self.centers = torch.as_tensor(centers, dtype=dtype)
        self.half = torch.as_tensor(half, dtype=dtype)

    @classmethod
    def from_scene(cls, scene: Scene, *, dtype=torch.float64) -> "BoxEnvironment":
        from pydrake.geometry import Box

        query = default_query_object(scene)
        inspector = query.inspector()
        rot, cen, half = [], [], []
        for g in environment_geometry_ids(scene):
            shape = inspector.GetShape(g)
            if not isinstance(shape, Box):
                raise SceneError(f"scene {scene.name!r}: the point-cloud distance needs an environment of boxes; "
                                 f"geometry {inspector.GetName(g)!r} is a {type(shape).__name__}")
            pose = query.GetPoseInWorld(g)
            rot.append(pose.rotation().matrix())
            cen.append(pose.translation())
            half.append(0.5 * np.array([shape.width(), shape.depth(), shape.height()]))
        if not rot:
            raise SceneError(f"scene {scene.name!r} has no environment geometry")
        return cls(np.array(rot), np.array(cen), np.array(half), dtype=dtype)

    def __len__(self) -> int:
        return len(self.centers)

    def to(self, device) -> "BoxEnvironment":
        """This environment with its tensors on ``device``."""
        return BoxEnvironment(self.rotations.to(device), self.centers.to(device), self.half.to(device),
                              dtype=self.centers.dtype)

    def distance(self, points) -> torch.Tensor:
        """Exact signed distance of the environment at world points ``(..., 3)``: shape ``(...)``."""
        p = torch.as_tensor(points, dtype=self.centers.dtype)
        flat = p.reshape(-1, 3)
        d = box_signed_distance(flat, self.rotations, self.centers, self.half).min(dim=1).values
        return d.reshape(p.shape[:-1])


def point_cloud_clearance(scene: Scene, *, points: int = 32, chunk: int = 2048):
    """``q (B, dof) -> (B,)``: min over the links' ``points`` surface points (the SADF's sparse
    farthest-point clouds) of the environment's exact distance at those points."""

    shapes = link_shapes(scene, sparse=points)
    env = BoxEnvironment.from_scene(scene)
    kin = scene.torch_kinematics(dtype=torch.float64)
    idx = torch.as_tensor([kin.body_names.index(s.name) for s in shapes])
    cloud = torch.as_tensor(np.stack([s.sparse for s in shapes]), dtype=torch.float64)  # (L, P, 3)

    def clearance(q: np.ndarray) -> np.ndarray:
        q = np.atleast_2d(np.asarray(q, dtype=float))
        out = []
        with torch.no_grad():
            for part in np.array_split(q, max(1, int(np.ceil(len(q) / chunk)))):
                poses = kin(torch.as_tensor(part))[:, idx]  # (B, L, 4, 4)
                world = torch.einsum("blij,lpj->blpi", poses[..., :3, :3], cloud) + poses[..., None, :3, 3]
                out.append(env.distance(world).flatten(1).min(dim=1).values.numpy())
        return np.concatenate(out) if out else np.zeros(0)

    return clearance


def points_speed_source(scene: Scene, *, points: int = 32):
    """Training-data speed source ``q -> S*`` from ``point_cloud_clearance`` (environment only:
    self-contact is not seen, as with the SADF source)."""
    clearance = point_cloud_clearance(scene, points=points)
    return lambda q: speed_from_distance(clearance(q), scene.d_min, scene.d_max)
