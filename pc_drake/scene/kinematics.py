"""Batched forward kinematics in PyTorch, read from a Drake MultibodyPlant.

The joint tree (parent/child bodies, the fixed frames on both sides of every joint and
the joint axes) is read from the plant, never hand-copied, so it agrees with Drake by
construction; ``tests/test_kinematics.py`` checks it against ``EvalBodyPoseInWorld``.

``forward_kinematics`` is a pure function of tensors (``q: (B, dof)`` -> ``(B, n_bodies, 4, 4)``);
``TorchKinematics`` holds the tensors and moves them with ``.to(device, dtype)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import torch

if TYPE_CHECKING:
    from pc_drake.scene.scene import Scene

__all__ = ["TorchKinematics", "forward_kinematics"]

_REVOLUTE, _PRISMATIC, _FIXED = 0, 1, 2


def _rotation_about(axis: torch.Tensor, angle: torch.Tensor) -> torch.Tensor:
    """Rodrigues: unit ``axis (3,)``, ``angle (B,)`` -> ``(B, 3, 3)``."""
    x, y, z = axis
    c, s = torch.cos(angle), torch.sin(angle)
    C = 1.0 - c
    row0 = torch.stack([c + x * x * C, x * y * C - z * s, x * z * C + y * s], -1)
    row1 = torch.stack([y * x * C + z * s, c + y * y * C, y * z * C - x * s], -1)
    row2 = torch.stack([z * x * C - y * s, z * y * C + x * s, c + z * z * C], -1)
    return torch.stack([row0, row1, row2], -2)


def forward_kinematics(
    q: torch.Tensor,
    kinds: list[int],
    parents: list[int],
    q_index: list[int],
    X_PF: torch.Tensor,
    X_MC: torch.Tensor,
    axes: torch.Tensor,
    X_root: torch.Tensor,
) -> torch.Tensor:
    """World poses of every body of the tree.

    Args:
        q: ``(B, dof)`` joint positions.
        kinds, parents, q_index: per body ``i`` (in topological order), its joint type,
            the index of its parent body (-1 for a body attached to the root pose) and the
            position index of its joint (-1 if fixed).
        X_PF: ``(N, 4, 4)`` joint frame F in the parent body; X_MC: ``(N, 4, 4)`` child body
            in the joint's frame M (fixed joints fold their X_FM in here); axes: ``(N, 3)``.
        X_root: ``(4, 4)`` world pose of the root body.
    Returns:
        ``(B, N, 4, 4)`` world poses.
    """
    batch = q.shape[0]
    eye = torch.eye(4, dtype=q.dtype, device=q.device)
    poses: list[torch.Tensor] = []
    for i, kind in enumerate(kinds):
        parent = X_root.expand(batch, 4, 4) if parents[i] < 0 else poses[parents[i]]
        X_WF = parent @ X_PF[i]
        if kind == _FIXED:
            X_FM = eye.expand(batch, 4, 4)
        else:
            angle = q[:, q_index[i]]
            X_FM = eye.repeat(batch, 1, 1)
            if kind == _REVOLUTE:
                X_FM[:, :3, :3] = _rotation_about(axes[i], angle)
            else:
                X_FM[:, :3, 3] = axes[i] * angle[:, None]
        poses.append(X_WF @ X_FM @ X_MC[i])
    return torch.stack(poses, 1)


@dataclass
class TorchKinematics:
    """Forward kinematics of a scene's robot bodies (names in ``body_names``)."""

    body_names: list[str]
    kinds: list[int]
    parents: list[int]
    q_index: list[int]
    X_PF: torch.Tensor
    X_MC: torch.Tensor
    axes: torch.Tensor
    X_root: torch.Tensor

    @classmethod
    def from_scene(cls, scene: Scene, *, device="cpu", dtype=None) -> "TorchKinematics":
        """Read the robot's joint tree from ``scene.plant``."""
        from pydrake.multibody.tree import BodyIndex, PrismaticJoint, RevoluteJoint, WeldJoint

        plant = scene.plant
        dtype = dtype or torch.get_default_dtype()
        robot = {int(plant.get_body(i).index()) for i in plant.GetBodyIndices(scene.robot_instance)}
        joint_of_child = {}
        for index in plant.GetJointIndices():
            joint = plant.get_joint(index)
            joint_of_child[int(joint.child_body().index())] = joint
        # The root: the robot body whose parent is outside the robot (welded to the world).
        order: list[int] = []
        pending = sorted(robot)
        while pending:
            progressed = False
            for b in list(pending):
                joint = joint_of_child.get(b)
                parent = int(joint.parent_body().index()) if joint is not None else -1
                if parent not in robot or parent in order:
                    order.append(b)
                    pending.remove(b)
                    progressed = True
            if not progressed:  # pragma: no cover - a loop would be a malformed tree
                raise RuntimeError("cannot order the robot's joint tree")
        context = plant.CreateDefaultContext()
        names, kinds, parents, q_index, X_PF, X_MC, axes = [], [], [], [], [], [], []
        X_root = np.eye(4)
        for b in order:
            body = plant.get_body(BodyIndex(b))
            joint = joint_of_child[b]
            parent = int(joint.parent_body().index())
            X_pf = joint.frame_on_parent().GetFixedPoseInBodyFrame().GetAsMatrix4()
            X_cm = joint.frame_on_child().GetFixedPoseInBodyFrame()
            X_mc = X_cm.inverse().GetAsMatrix4()
            axis = np.zeros(3)
            if isinstance(joint, RevoluteJoint):
                kind, qi, axis = _REVOLUTE, joint.position_start(), np.asarray(joint.revolute_axis())
            elif isinstance(joint, PrismaticJoint):
                kind, qi, axis = _PRISMATIC, joint.position_start(), np.asarray(joint.translation_axis())
            elif isinstance(joint, WeldJoint) or joint.num_positions() == 0:
                kind, qi = _FIXED, -1
                X_fm = joint.X_FM().GetAsMatrix4() if isinstance(joint, WeldJoint) else np.eye(4)
                X_mc = X_fm @ X_mc
            else:
                raise NotImplementedError(f"torch kinematics: joint type {joint.type_name()} is not supported")
            if parent not in robot:
                # The parent is fixed in the world: fold its pose into the root.
                X_WP = plant.EvalBodyPoseInWorld(context, joint.parent_body()).GetAsMatrix4()
                X_pf = X_WP @ X_pf
                parent_pos = -1
            else:
                parent_pos = order.index(parent)
            names.append(body.name())
            kinds.append(kind)
            parents.append(parent_pos)
            q_index.append(qi)
            X_PF.append(X_pf)
            X_MC.append(X_mc)
            axes.append(axis)
        as_t = lambda a: torch.as_tensor(np.asarray(a), dtype=dtype, device=device)  # noqa: E731
        return cls(names, kinds, parents, q_index, as_t(X_PF), as_t(X_MC), as_t(axes), as_t(X_root))

    def to(self, device=None, dtype=None) -> "TorchKinematics":
        """A copy with every tensor moved to ``device``/``dtype``."""
        move = lambda t: t.to(device=device, dtype=dtype)  # noqa: E731
        return TorchKinematics(self.body_names, self.kinds, self.parents, self.q_index,
                               move(self.X_PF), move(self.X_MC), move(self.axes), move(self.X_root))

    def __call__(self, q: torch.Tensor) -> torch.Tensor:
        """``q: (B, dof)`` -> world poses ``(B, n_bodies, 4, 4)`` in ``body_names`` order."""
        q = torch.as_tensor(q, dtype=self.X_PF.dtype, device=self.X_PF.device)
        return forward_kinematics(q, self.kinds, self.parents, self.q_index, self.X_PF, self.X_MC, self.axes, self.X_root)
