"""The interface every benchmarked planner implements (the registry is ``methods.py``).

A method answers ``plan(q_start, q_goal) -> MethodOutput``; its claim alone never makes a success:
the harness verifies every claimed path with the scene's exact Drake path check.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pc_drake.errors import PcDrakeError

__all__ = ["MethodOutput", "MethodUnavailable"]


class MethodUnavailable(PcDrakeError):
    """The method cannot run on this scene (no trained model, grid too large, ...)."""


@dataclass(kw_only=True)
class MethodOutput:
    path: np.ndarray
    """Waypoints ``(N, dof)`` in radians (empty when the method found nothing)."""
    claimed: bool
    """What the method itself reported (before the exact check)."""
    time_s: float
    """Wall time of this query."""
    info: dict = field(default_factory=dict)
