"""Where the SADF plugs in (each switchable, so its effect can be measured):

(a) ``sadf_speed_source``: ground-truth speed S* for time-field training data
    (``generate_pairs(..., speed_source=...)``, data source name ``"sadf"``);
(b) ``sadf_waypoint_check``: the collision check of the constraint waypoints during training
    (``Trainer(..., collision_oracle=...)``);
(c) ``SADFOracle``: the collision oracle of adaptive replanning at test time
    (``TimeFieldPlanner(..., oracle=...)``).
The SADF covers robot-environment distance; self-collision is not learned, so (b) and (c)
also run the exact self-collision check, and the final verdict on a plan stays with the
scene's exact Drake path check.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from pc_drake.scene.path_check import coarse_to_fine_free
from pc_drake.scene.scene import speed_from_distance

if TYPE_CHECKING:
    from pc_drake.scene.scene import Scene

__all__ = ["sadf_speed_source", "sadf_waypoint_check", "SADFOracle"]


def _self_free(scene: Scene, q: np.ndarray) -> np.ndarray:
    """Exact self-collision check (no environment): the clearance query's self part."""
    return scene.clearance(q, influence=0.05, workers=1).self > 0.0


def sadf_speed_source(field, *, skip_far: bool = False):
    """(a) ``q (B, dof) -> S* (B,)`` from the learned distance (self-contact not modelled).

    ``skip_far``: links certainly beyond d_max (where S* saturates) report d_max without running
    the network (``ArticulatedSADF`` cutoff): faster, and never less accurate. Off by default, so
    that the ablation's SADF speeds are the network's alone."""
    scene = field.scene
    cutoff = scene.d_max if skip_far else None

    def speed(q: np.ndarray) -> np.ndarray:
        return speed_from_distance(field.distance(q, cutoff=cutoff).astype(float), scene.d_min, scene.d_max)

    return speed


def sadf_waypoint_check(field, *, exact_self: bool = True):
    """(b) ``x (B, dof) normalized -> free (B,)`` for the trainer's constraint waypoints."""
    scene = field.scene

    def free(x: np.ndarray) -> np.ndarray:
        q = scene.from_normalized(np.atleast_2d(x))
        ok = field.is_free(q)
        if exact_self and ok.any():
            ok[ok] = _self_free(scene, q[ok])
        return ok

    return free


class SADFOracle:
    """(c) The collision oracle of adaptive replanning, backed by the SADF."""

    def __init__(self, field, *, exact_self: bool = True):
        self.field, self.scene = field, field.scene
        self.check = sadf_waypoint_check(field, exact_self=exact_self)

    def configs_free(self, x: np.ndarray) -> np.ndarray:
        return self.check(x)

    def paths_free(self, paths: list[np.ndarray]) -> np.ndarray:
        samples = [self.scene.to_normalized(self.scene.densify(self.scene.from_normalized(p))[0]) for p in paths]
        return coarse_to_fine_free(samples, self.check)  # same verdict as checking every sample
