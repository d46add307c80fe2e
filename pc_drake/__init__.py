"""pc_drake: PC-Planner neural motion planning on Drake.

Pipeline (one folder per stage):
    scene (Drake plant, checker, exact clearance)  -> pc_drake.scene
    ground-truth speed data                        -> pc_drake.data
    networks (time field)                          -> pc_drake.model
    training (speed loss + physics constraints)    -> pc_drake.training
    planning (bidirectional descent, adaptive)     -> pc_drake.planning
"""

from pc_drake.errors import CheckpointError, ConfigurationError, PcDrakeError, SceneError
from pc_drake.scene import Scene, list_scenes

__all__ = ["Scene", "list_scenes", "PcDrakeError", "SceneError", "ConfigurationError", "CheckpointError"]
__version__ = "0.1.0"
