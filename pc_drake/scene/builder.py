"""Building a scene's Drake diagram from its file: packages, model directives, joints held fixed."""

from __future__ import annotations

import numpy as np

from pc_drake.errors import SceneError, first_line
from pc_drake.scene.assets import configure_package_map, example_robot_data_dirs
from pc_drake.scene.config import SceneConfig, dump_directives
from pc_drake.scene.srdf import held_joints, read_srdf

__all__ = ["start_builder", "weld_joint", "add_missing_actuators"]


def weld_joint(plant, instance, name: str, position: float, where) -> None:
    """Replace the robot's revolute or prismatic joint ``name`` by a weld at ``position``."""
    from pydrake.common.eigen_geometry import AngleAxis
    from pydrake.math import RigidTransform

    if not plant.HasJointNamed(name, instance):
        raise SceneError(f"{where}: robot.fixed_joints: the robot has no joint {name!r}")
    joint = plant.GetJointByName(name, instance)
    kind = joint.type_name()
    if kind == "revolute":
        X_FM = RigidTransform(AngleAxis(position, np.asarray(joint.revolute_axis(), dtype=float)), np.zeros(3))
    elif kind == "prismatic":
        X_FM = RigidTransform(position * np.asarray(joint.translation_axis(), dtype=float))
    else:
        raise SceneError(f"{where}: robot.fixed_joints: {name!r} is a {kind} joint (only revolute and prismatic)")
    parent, child = joint.frame_on_parent(), joint.frame_on_child()
    plant.RemoveJoint(joint)
    plant.WeldFrames(parent, child, X_FM)


def start_builder(config: SceneConfig, time_step: float = 0.0):
    """A ``RobotDiagramBuilder`` with the scene's directives loaded (plant not finalized)."""
    from pydrake.multibody.parsing import LoadModelDirectivesFromString, ProcessModelDirectives
    from pydrake.planning import RobotDiagramBuilder

    builder = RobotDiagramBuilder(time_step=time_step)
    parser = builder.parser()
    uses_erd = "package://example-robot-data" in config.text  # convert its meshes only when needed
    configure_package_map(parser, example_robot_data=uses_erd, robot_dirs=example_robot_data_dirs(config.text),
                          package_paths=config.package_paths)
    try:
        directives = LoadModelDirectivesFromString(dump_directives(config.directives))
        ProcessModelDirectives(directives, builder.plant(), parser)
    except (Exception, SystemExit) as exc:  # RuntimeError, or SystemExit for a missing key
        raise SceneError(f"{config.path}: Drake could not load the directives: {first_line(exc)}") from None
    plant = builder.plant()
    held = dict(config.robot.fixed_joints or {})
    if config.robot.group and plant.HasModelInstanceNamed(config.robot.model_instance):
        held = _group_held_joints(config, parser, plant)
    if held and plant.HasModelInstanceNamed(config.robot.model_instance):
        instance = plant.GetModelInstanceByName(config.robot.model_instance)
        # a URDF's <mimic> tags become coupler constraints, which forbid removing joints; the
        # planner ignores constraints anyway (every position is planned for independently)
        for constraint in plant.GetConstraintIds():
            plant.RemoveConstraint(constraint)
        for joint_name, position in held.items():
            weld_joint(plant, instance, joint_name, float(position), config.path)
    if plant.HasModelInstanceNamed(config.robot.model_instance):
        add_missing_actuators(plant, plant.GetModelInstanceByName(config.robot.model_instance))
    return builder, parser


def _group_held_joints(config: SceneConfig, parser, plant) -> dict[str, float]:
    """The joints outside the scene's SRDF planning group, with the positions they are held at."""
    from pathlib import Path


    url = config.robot.srdf
    try:
        path = (parser.package_map().ResolveUrl(url) if url.startswith("package://")
                else url[len("file://"):] if url.startswith("file://") else url)
    except Exception as exc:  # noqa: BLE001 - an unknown package: one line
        raise SceneError(f"{config.path}: cannot resolve robot.srdf {url!r}: {first_line(exc)}") from None
    root = read_srdf(Path(path), config.path)
    instance = plant.GetModelInstanceByName(config.robot.model_instance)
    return held_joints(root, config.robot.group, config.robot.group_state, config.robot.fixed_joints, plant,
                       instance, config.path)


def add_missing_actuators(plant, instance) -> None:
    """An actuator for every revolute or prismatic joint of the robot that has none (a URDF without
    ``<transmission>`` tags, such as example-robot-data's Panda): the simulated execution drives the
    joints with an inverse-dynamics controller, which needs a fully actuated robot."""
    # all actuators: before Finalize the per-instance list is empty
    actuated = {int(plant.get_joint_actuator(a).joint().index()) for a in plant.GetJointActuatorIndices()}
    for index in plant.GetJointIndices(instance):
        joint = plant.get_joint(index)
        if joint.type_name() in ("revolute", "prismatic") and int(index) not in actuated:
            plant.AddJointActuator(f"{joint.name()}_actuator", joint)
