"""The scene's geometry as the other stages read it: which proximity geometries are the
environment, and SceneGraph's query object at the default (static) configuration."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from pc_drake.scene.scene import Scene

__all__ = ["environment_geometry_ids", "default_query_object"]


def environment_geometry_ids(scene: Scene) -> list:
    """The proximity geometries that are not on a robot body (obstacles, floor, anything welded
    that is not the robot), sorted by id: the one definition of "the environment"."""
    from pydrake.geometry import Role

    plant = scene.plant
    inspector = scene.diagram.scene_graph().model_inspector()
    robot_frames = {plant.GetBodyFrameIdIfExists(i) for i in plant.GetBodyIndices(scene.robot_instance)}
    return sorted((g for g in inspector.GetAllGeometryIds(Role.kProximity) if inspector.GetFrameId(g) not in robot_frames),
                  key=lambda g: g.get_value())


def default_query_object(scene: Scene):
    """SceneGraph's query object at the scene's default context (the environment is static)."""
    diagram = scene.diagram
    sg = diagram.scene_graph()
    return sg.get_query_output_port().Eval(sg.GetMyContextFromRoot(diagram.CreateDefaultContext()))
