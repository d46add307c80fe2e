"""Scene layer: Drake plant, collision checker, exact clearance, torch kinematics, viewer."""

from pc_drake.scene.config import PlanningConfig, RobotConfig, SceneConfig, load_scene_config
from pc_drake.scene.scene import Clearance, PathCheck, Scene, list_scenes, speed_from_distance

__all__ = [
    "Scene", "Clearance", "PathCheck", "list_scenes", "speed_from_distance",
    "SceneConfig", "RobotConfig", "PlanningConfig", "load_scene_config",
]
