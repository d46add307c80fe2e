"""Where the training speeds S*(q) come from: a registry of speed sources, each with a fingerprint.

The paper's SADF ablation trains on three distances: Drake's exact clearance (``exact``, the
default), the environment's exact distance at 32 surface points per link (``points``,
``pc_drake.sadf.points``) and the learned shape-aware distance field (``sadf``). A source is a
callable ``q (B, dof) radians -> S* (B,)``; its ``fingerprint`` goes into the training data's cache
key, so data of one source (or of one trained SADF) is never served for another.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable

import numpy as np

from pc_drake.data.pairs import exact_speed_source
from pc_drake.errors import ConfigurationError

if TYPE_CHECKING:
    from pc_drake.scene.scene import Scene

__all__ = ["SpeedSource", "SPEED_SOURCES", "make_speed_source"]


@dataclass(frozen=True)
class SpeedSource:
    """A named speed function and the fingerprint of what it computes."""

    name: str
    fingerprint: str
    speed: Callable[[np.ndarray], np.ndarray]

    def __call__(self, q: np.ndarray) -> np.ndarray:
        return self.speed(q)


def _exact(scene: Scene, sadf) -> SpeedSource:
    return SpeedSource("exact", "exact", exact_speed_source(scene))


def _points(scene: Scene, sadf) -> SpeedSource:
    from pc_drake.sadf.points import points_speed_source  # the sadf stage (torch) loads only when used

    return SpeedSource("points", "points", points_speed_source(scene))


def _sadf(scene: Scene, sadf) -> SpeedSource:
    if sadf is None:
        raise ConfigurationError("the 'sadf' speed source needs a trained SADF (pc-drake train-sadf SCENE)")
    from pc_drake.sadf.uses import sadf_speed_source

    return SpeedSource("sadf", f"sadf:{sadf.fingerprint()}", sadf_speed_source(sadf))


SPEED_SOURCES: dict[str, Callable] = {"exact": _exact, "points": _points, "sadf": _sadf}
"""Source name -> ``(scene, sadf) -> SpeedSource``."""


def make_speed_source(name: str, scene, sadf=None) -> SpeedSource:
    """The speed source ``name`` for ``scene`` (``sadf``: the trained field, for ``sadf``)."""
    if name not in SPEED_SOURCES:
        raise ConfigurationError(f"unknown speed source {name!r}; choose one of {', '.join(SPEED_SOURCES)}")
    return SPEED_SOURCES[name](scene, sadf)
