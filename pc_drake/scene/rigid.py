"""Configuration handling of rigid robots (SE(2): x, y, yaw; SE(3): x, y, z, yaw, pitch, roll).

A rigid planar robot is a Drake model with two prismatic joints and a revolute yaw joint
(``models/robots/generate_rigid.py``), so the plant, collision checker, torch kinematics,
trainer, planner and benchmark treat it like an arm with three joints.

Yaw is a *bounded* coordinate of the planning box, [-pi, pi], for every method alike (the
network input, the descent, the path interpolation, OMPL's real-vector space, the FMM grid):
no path crosses the seam at +-pi, so a motion from yaw 3.0 to -3.0 turns the long way
(6 rad instead of 0.28). What wraps is the *input*: a scene lists its angle joints under
``planning.periodic`` and every start, goal or configuration a user gives is mapped into
the box by ``wrap_into_box`` (yaw 4.0 is the same pose as 4.0 - 2 pi = -2.28), instead of
being rejected as outside the limits.

SE(3) orientations are intrinsic Z-Y-X Euler angles, R = Rz(yaw) Ry(pitch) Rx(roll), the joint
chain of ``generate_rigid.py``, with pitch and roll bounded to [-pi/2, pi/2] and yaw periodic as
above. Orientations are interpolated linearly in these angles (by the path check, the planners
and the timing alike); away from pitch = +-pi/2 that is a smooth curve in SO(3) whose rotation per
step is at most the sum of the steps of the three angles (``rotation_angle`` measures it; tests check it).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["wrap_angle", "wrap_into_box", "se2_pose", "rpy_rotation", "se3_pose", "rotation_angle"]

TWO_PI = 2.0 * math.pi


def wrap_angle(angle, lower: float = -math.pi):
    """Angles mapped into ``[lower, lower + 2 pi)`` (elementwise)."""
    a = np.asarray(angle, dtype=float)
    return lower + np.mod(a - lower, TWO_PI)


def wrap_into_box(q: np.ndarray, periodic: list[int], q_min: np.ndarray, q_max: np.ndarray) -> np.ndarray:
    """A copy of ``q`` (``(dof,)`` or ``(B, dof)``) whose ``periodic`` coordinates are wrapped into
    ``[q_min, q_min + 2 pi)`` and then clipped to ``q_max`` (a box of a periodic joint spans 2 pi up
    to rounding of its limits, e.g. +-3.14159: the clip moves a value by at most that rounding)."""
    out = np.array(q, dtype=float, copy=True)
    for j in periodic:
        out[..., j] = np.minimum(wrap_angle(out[..., j], float(q_min[j])), float(q_max[j]))
    return out


def se2_pose(x: float, y: float, yaw: float, z: float = 0.0) -> np.ndarray:
    """The 4x4 pose of a planar robot's body at (x, y, yaw), at height ``z``."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0, x], [s, c, 0.0, y], [0.0, 0.0, 1.0, z], [0.0, 0.0, 0.0, 1.0]])


def _rot(axis: int, a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    i, j = [k for k in range(3) if k != axis]
    R = np.eye(3)
    R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
    if axis == 1:  # about y the sign convention flips
        R[i, j], R[j, i] = s, -s
    return R


def rpy_rotation(yaw: float, pitch: float, roll: float) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll) (intrinsic Z-Y-X)."""
    return _rot(2, yaw) @ _rot(1, pitch) @ _rot(0, roll)


def se3_pose(x: float, y: float, z: float, yaw: float, pitch: float, roll: float) -> np.ndarray:
    """The 4x4 pose of an SE(3) robot's body at configuration (x, y, z, yaw, pitch, roll)."""
    X = np.eye(4)
    X[:3, :3] = rpy_rotation(yaw, pitch, roll)
    X[:3, 3] = (x, y, z)
    return X


def rotation_angle(R_a: np.ndarray, R_b: np.ndarray) -> float:
    """The angle (rad) of the rotation between two orientations."""
    c = (np.trace(R_a.T @ R_b) - 1.0) / 2.0
    return float(math.acos(min(1.0, max(-1.0, c))))
