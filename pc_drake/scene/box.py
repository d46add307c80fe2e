"""The configuration box of a scene: joint limits narrowed by the scene file, periodic joints,
validation of configurations, normalization into the network's [-0.5, 0.5]^dof, units and sampling
(``ConfigurationBox``, a part of ``Scene``)."""

from __future__ import annotations

import numpy as np

from pc_drake.errors import ConfigurationError, SceneError
from pc_drake.scene.jit import njit
from pc_drake.scene.rigid import wrap_into_box
from pc_drake.settings import NON_NEGATIVE_INT, check

__all__ = ["ConfigurationBox"]

_BOX_TOL = 1e-9
"""How far outside the planning box a configuration may lie (rounding) and still be accepted."""


@njit
def _box_verdict(arr, low, high, check_limits):
    """0 where every entry of ``(B, dof)`` ``arr`` is finite and, with ``check_limits``, inside
    [low, high] per joint; 1 otherwise (``validate_q`` then says what is wrong)."""
    for i in range(arr.shape[0]):
        for j in range(arr.shape[1]):
            v = arr[i, j]
            if not np.isfinite(v):
                return 1
            if check_limits and (v < low[j] or v > high[j]):
                return 1
    return 0


class ConfigurationBox:
    """``Scene``'s box methods (they use its ``plant``, ``config``, ``dof``, ``joint_names``,
    ``robot_instance`` and ``is_free``)."""

    def _set_box(self) -> None:
        lower = np.asarray(self.plant.GetPositionLowerLimits(), dtype=float)
        upper = np.asarray(self.plant.GetPositionUpperLimits(), dtype=float)
        planning = self.config.planning
        q_min = np.asarray(planning.q_min, dtype=float) if planning.q_min is not None else lower
        q_max = np.asarray(planning.q_max, dtype=float) if planning.q_max is not None else upper
        where = self.config.path
        if q_min.shape != (self.dof,) or q_max.shape != (self.dof,):
            raise SceneError(f"{where}: planning.q_min/q_max must have {self.dof} entries (the robot's DoF)")
        if not (np.all(np.isfinite(q_min)) and np.all(np.isfinite(q_max))):
            raise SceneError(f"{where}: the planning box must be finite (set planning.q_min/q_max)")
        if np.any(q_min >= q_max):
            raise SceneError(f"{where}: planning.q_min must be below q_max in every joint")
        if np.any(q_min < lower - 1e-9) or np.any(q_max > upper + 1e-9):
            raise SceneError(f"{where}: the planning box must lie inside the joint limits")
        self.q_min, self.q_max = q_min, q_max
        self.periodic: list[int] = []
        """Indices of the joints whose inputs wrap into the box (``planning.periodic``)."""
        for joint in planning.periodic or []:
            if joint not in self.joint_names:
                raise SceneError(f"{where}: planning.periodic names {joint!r}, not one of the joints {self.joint_names}")
            j = self.joint_names.index(joint)
            if abs((q_max[j] - q_min[j]) - 2 * np.pi) > 1e-4:
                raise SceneError(f"{where}: periodic joint {joint!r} must span 2 pi in the planning box, "
                                 f"got [{q_min[j]:.5g}, {q_max[j]:.5g}]")
            self.periodic.append(j)
        self.q_center = 0.5 * (q_min + q_max)
        self.q_span = q_max - q_min
        self._q_low, self._q_high = q_min - _BOX_TOL, q_max + _BOX_TOL

    def validate_q(self, q, *, name: str = "configuration", check_limits: bool = True) -> np.ndarray:
        """Return ``q`` as a float array ``(dof,)`` or ``(B, dof)`` (a copy) or raise ``ConfigurationError``."""
        if type(q) is np.ndarray and q.dtype == np.float64 and 0 < q.ndim < 3 and q.shape[-1] == self.dof:
            # the planner's own arrays: one compiled pass for finiteness and the box (~1 us, not ~15)
            arr = q.copy()
            if check_limits and self.periodic:  # finite first, then wrapped (as below)
                if _box_verdict(arr.reshape(-1, self.dof), self._q_low, self._q_high, False):
                    return self._validate_slow(q, name, check_limits)
                arr = wrap_into_box(arr, self.periodic, self.q_min, self.q_max)
            if _box_verdict(arr.reshape(-1, self.dof), self._q_low, self._q_high, check_limits) == 0:
                return arr
            return self._validate_slow(q, name, check_limits)
        return self._validate_slow(q, name, check_limits)

    def _validate_slow(self, q, name: str, check_limits: bool) -> np.ndarray:
        """``validate_q`` for any input, with the message of what is wrong."""
        try:
            raw = np.asarray(q)
            if raw.dtype.kind not in "biuf":  # complex, strings, objects: no silent cast to float
                raise TypeError
            arr = raw.astype(float)
        except (TypeError, ValueError):
            raise ConfigurationError(f"{name} must be real numbers, got {str(q)[:80]!r}") from None
        if arr.ndim not in (1, 2) or arr.shape[-1] != self.dof:
            raise ConfigurationError(f"{name} must have {self.dof} values for scene {self.name!r}, got shape {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ConfigurationError(f"{name} contains NaN or infinity")
        if check_limits:
            if self.periodic:  # angles given outside the box are the same poses as inside it

                arr = wrap_into_box(arr, self.periodic, self.q_min, self.q_max)
            bad = (arr < self._q_low) | (arr > self._q_high)
            if np.any(bad):
                row = np.argwhere(bad)[0]
                j = int(row[-1])
                value = arr[tuple(row)]
                raise ConfigurationError(
                    f"{name}: joint {j} ({self.joint_names[j]}) = {value:.4g} is outside the planning box "
                    f"[{self.q_min[j]:.4g}, {self.q_max[j]:.4g}]"
                )
        return arr

    # ---------------------------------------------------------- normalization
    def to_normalized(self, q) -> np.ndarray:
        """Joint positions (rad) -> network box [-0.5, 0.5]^dof."""
        return (np.asarray(q, dtype=float) - self.q_center) / self.q_span

    def from_normalized(self, x) -> np.ndarray:
        """Network box [-0.5, 0.5]^dof -> joint positions (rad)."""
        return self.q_center + np.asarray(x, dtype=float) * self.q_span

    @property
    def joint_units(self) -> str:
        """Units of joint-space lengths: ``rad`` for an arm of revolute joints, ``m/rad`` when
        some coordinates are positions (rigid robots: lengths are L2 over metres and radians)."""
        return "m/rad" if "m" in self.coordinate_units else "rad"

    @property
    def coordinate_units(self) -> list[str]:
        """Unit of each coordinate: ``m`` for a prismatic joint's, ``rad`` otherwise."""
        from pydrake.multibody.tree import PrismaticJoint

        if not hasattr(self, "_coordinate_units"):
            units = ["rad"] * self.dof
            for index in self.plant.GetJointIndices(self.robot_instance):
                joint = self.plant.get_joint(index)
                if isinstance(joint, PrismaticJoint):
                    start = joint.position_start()
                    units[start:start + joint.num_positions()] = ["m"] * joint.num_positions()
            self._coordinate_units = units
        return list(self._coordinate_units)

    def sample_uniform(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``n`` configurations uniform in the planning box, shape ``(n, dof)``."""
        check("number of configurations", n, NON_NEGATIVE_INT)
        return self.q_min + rng.random((n, self.dof)) * self.q_span

    def sample_free(self, n: int, rng: np.random.Generator, *, max_tries: int = 200) -> np.ndarray:
        """``n`` free configurations, uniform over the free part of the planning box."""
        check("number of configurations", n, NON_NEGATIVE_INT)
        if n == 0:
            return np.zeros((0, self.dof))
        out: list[np.ndarray] = []
        have = 0
        for _ in range(max_tries):
            batch = self.sample_uniform(max(64, 2 * (n - have)), rng)
            free = batch[self.is_free(batch)]
            out.append(free)
            have += len(free)
            if have >= n:
                return np.concatenate(out)[:n]
        raise SceneError(f"scene {self.name!r}: could not sample {n} free configurations (the box is almost all obstacle)")

    def sample_pairs(self, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """``n`` random (start, goal) pairs of free configurations, each ``(n, dof)``."""
        check("number of pairs", n, NON_NEGATIVE_INT)
        both = self.sample_free(2 * n, rng)
        return both[:n], both[n:]
