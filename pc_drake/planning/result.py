"""What a planning query returns: ``PlanResult``, the ``Failure`` causes and the ``STAGES`` that
produce a success."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from enum import Enum
from typing import Literal, get_args

import numpy as np

__all__ = ["PlanResult", "Failure", "STAGES", "Stage"]

Stage = Literal["straight", "descent", "adaptive", "global", "roadmap", "pocket"]
STAGES: tuple[str, ...] = get_args(Stage)
"""What produced a successful path: the straight segment (``straight_first``), the plain descent,
the paper's adaptive rounds, the global round, or the roadmap route (``PlanResult.stage``)."""


class Failure(str, Enum):
    """Why a query failed, first cause (``PlanResult.failure``; ``reason`` adds what replanning tried)."""

    NONE = ""
    START_IN_COLLISION = "start is in collision"
    GOAL_IN_COLLISION = "goal is in collision"
    STALLED = "descent stalled before the branches met"
    COLLIDES = "path collides"
    DISCONNECTED = "start and goal reach different roadmap components"


@dataclass(kw_only=True)
class PlanResult:
    """One planning query's outcome."""

    success: bool
    path: np.ndarray
    """Waypoints ``(N, dof)`` in radians (empty if the query was rejected)."""
    length: float
    """Path length in configuration space (rad, L2)."""
    length_normalized: float
    time_s: float
    """Planning time, including the exact path check (amortized in ``plan_many``)."""
    iterations: int
    replanned: bool
    """Whether adaptive replanning was used."""
    reason: str = ""
    """Why it failed ('' on success)."""
    descent_time_s: float = 0.0
    """The batched gradient descent alone (amortized; in ``plan_many`` thread time summed over its
    workers, so with several workers the parts can exceed ``time_s``)."""
    check_time_s: float = 0.0
    """The exact checks of the straight segment and of the descent's path (amortized, thread time)."""
    replan_time_s: float = 0.0
    """Adaptive replanning, its own checks included, and the fast fail's verdict (this query's, not
    amortized; a verdict given during the descent, ``PlannerConfig.verdict_after``, counts here even
    where the descent then succeeded; on a worker thread it includes the waits for the GIL and for
    Drake's checks; of the checks that queries replanned side by side share, its share by samples,
    ``PlannerConfig.replan_batch``)."""
    stage: Stage | Literal[""] = ""
    """What produced the path on success (one of ``STAGES``; '' on failure): 'descent' is the
    field's own quality, the others are what replanning rescued."""
    failure: Failure = Failure.NONE
    """The first cause of a failure (``Failure.NONE`` on success)."""

    def to_dict(self) -> dict:
        out = asdict(self)
        out["path"] = np.asarray(self.path).tolist()
        out["failure"] = self.failure.value
        return out
