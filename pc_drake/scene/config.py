"""The scene file: Drake model directives plus the planning settings of one robotic system.

A scene file (``systems/<name>.yaml``) is YAML with these top-level keys::

    description: one line shown by ``pc-drake scenes``
    robot:
      model_instance: ur5          # the directives' model instance that is the robot
      srdf: package://...          # optional: its <disable_collisions> pairs are filtered
      end_effector: tool0          # optional: body drawn as a path in the viewer
      filtered_pairs: [[a, b]]     # optional: extra collision filters (see RobotConfig)
      fixed_joints: {finger: 0.02} # optional: joints welded at a position (not planned for)
      group: arm                   # optional: plan for this SRDF group only (the others held)
    planning:
      q_min: [...]                 # optional: the planning box (default: joint limits)
      q_max: [...]
      d_min: 0.01                  # m, speed-model clip and collision margin
      d_max: 0.1                   # m, speed-model saturation distance
      path_resolution: 0.005       # rad, spacing of the exact path check
      periodic: [yaw]              # optional: angle joints whose inputs wrap into the box
    training: {...}                # optional overrides of pc_drake's training defaults
    package_paths: {my_cell: ./models}   # optional: your own packages (paths relative to this file)
    directives: [...]              # Drake model directives (pydrake.multibody.parsing)

Unknown keys are errors, so a typo never goes unnoticed.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import yaml

from pc_drake.errors import SceneError

__all__ = ["RobotConfig", "PlanningConfig", "SceneConfig", "load_scene_config", "dump_directives"]


class _Tagged(dict):
    """A mapping that carries a YAML tag such as Drake's ``!Rpy`` through load and dump."""

    tag = ""


class _Loader(yaml.SafeLoader):
    pass


class _Dumper(yaml.SafeDumper):
    pass


def _construct_tagged(loader, tag_suffix, node):
    value = _Tagged(loader.construct_mapping(node, deep=True)) if isinstance(node, yaml.MappingNode) else _Tagged()
    value.tag = "!" + tag_suffix
    return value


_Loader.add_multi_constructor("!", _construct_tagged)
_Dumper.add_representer(_Tagged, lambda dumper, data: dumper.represent_mapping(data.tag, dict(data)))


def dump_directives(directives: list) -> str:
    """The directives as the YAML document Drake's ``LoadModelDirectivesFromString`` reads."""
    return yaml.dump({"directives": directives}, Dumper=_Dumper)


@dataclass
class RobotConfig:
    """Which part of the directives is the robot."""

    model_instance: str
    """Name of the robot's model instance (``add_model: {name: ...}``)."""
    srdf: str | None = None
    """Optional SRDF (package URL or path) whose ``disable_collisions`` pairs are filtered."""
    end_effector: str | None = None
    """Optional body name traced as the end-effector path in the viewer."""
    filtered_pairs: list | None = None
    """Extra collision filters ``[[body, body], ...]`` (robot link names or ``model::body``),
    for pairs whose distance is constant by construction (e.g. a link turning on the base
    at a fixed height above the floor), which would otherwise cap every clearance."""
    fixed_joints: dict | None = None
    """Robot joints held at a fixed position, ``{name: position}`` (rad or m): welded before the
    plant is finalized, so the planner plans for the other joints (e.g. a gripper's fingers). The
    plant's coupler constraints (a URDF's ``<mimic>`` tags) are dropped with them."""
    group: str | None = None
    """Optional SRDF planning group (needs ``srdf``): plan for its joints only; the robot's other
    joints are held at their ``fixed_joints`` position, else at the SRDF's ``group_state``, else
    at 0 clipped into their limits (``pc_drake.scene.srdf``)."""
    group_state: str | None = None
    """SRDF group state that holds the joints outside ``group`` (default: 'default' if present)."""


@dataclass
class PlanningConfig:
    """Planning box and speed model."""

    q_min: list[float] | None = None
    """Lower corner of the planning box (rad); default: the joint lower limits."""
    q_max: list[float] | None = None
    """Upper corner of the planning box (rad); default: the joint upper limits."""
    d_min: float = 0.01
    """Speed-model lower clip (m); also the robot-environment collision margin."""
    d_max: float = 0.1
    """Speed-model saturation distance (m): S* = clip(d, d_min, d_max) / d_max."""
    path_resolution: float = 0.005
    """Spacing (rad, L2 over joints) at which paths are checked exactly."""
    periodic: list[str] | None = None
    """Angle joints (names) whose given values wrap into the box, e.g. ``[yaw]`` of an SE(2)
    robot: a start or goal of yaw 4.0 means 4.0 - 2 pi (see ``pc_drake.scene.rigid``). The
    joint's box must span 2 pi."""
    speed_model: Literal["clearance", "manifold"] = "clearance"
    """``clearance``: S* = clip(d, d_min, d_max) / d_max from the distance to the obstacles;
    ``manifold``: the constraint-manifold model S* = exp(-min(D, d_max)^2 / (beta d_max^2)), D the
    distance from the robot's end-effector body origin to ``manifold_mesh`` (see
    ``pc_drake.scene.manifold``)."""
    manifold_mesh: str | None = None
    """The surface (OBJ; package URL or path relative to the scene file) of ``speed_model: manifold``."""
    manifold_beta: float = 0.3
    """beta of the manifold speed model."""
    self_clearance: bool = False
    """``clearance`` model: d = min(distance to the obstacles, distance between the robot's own links)
    instead of the distance to the obstacles alone (self-contact then slows the robot gradually, not
    at once: for a free-standing arm whose obstacles are mostly its own links)."""


@dataclass
class SceneConfig:
    """A parsed scene file."""

    name: str
    path: Path
    description: str
    robot: RobotConfig
    planning: PlanningConfig
    directives: list[dict[str, Any]]
    training: dict[str, Any] = field(default_factory=dict)
    text: str = ""
    """The file's raw text (hashed to identify the scene)."""
    package_paths: dict[str, str] = field(default_factory=dict)
    """Package name -> absolute folder, registered with Drake's package map before the directives
    load (``package://name/...`` then resolves into the user's own folder)."""


def _typed(cls, data: Any, where: str):
    if not isinstance(data, dict):
        raise SceneError(f"{where}: expected a mapping, got {type(data).__name__}")
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise SceneError(f"{where}: unknown key(s) {unknown}; allowed: {sorted(names)}")
    try:
        return cls(**data)
    except TypeError as exc:
        raise SceneError(f"{where}: {exc}") from None


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _resolve_files(directives: list, base: Path) -> None:
    """``file:`` entries without a URL scheme are paths relative to the scene file."""
    for item in directives:
        add_model = item.get("add_model") if isinstance(item, dict) else None
        if isinstance(add_model, dict) and isinstance(add_model.get("file"), str) and "://" not in add_model["file"]:
            add_model["file"] = "file://" + str((base / add_model["file"]).resolve())


def _check_vector(value, where: str) -> None:
    if value is None:
        return
    if not isinstance(value, list) or not all(_is_number(v) and math.isfinite(v) for v in value):
        raise SceneError(f"{where}: expected a list of finite numbers")


def load_scene_config(path: Path, name: str | None = None) -> SceneConfig:
    """Parse and validate a scene file.

    Args:
        path: the YAML file.
        name: the scene's name (default: the file stem).

    Raises:
        SceneError: the file is missing, not YAML, or malformed.
    """
    path = Path(path)
    if not path.is_file():
        raise SceneError(f"scene file not found: {path}")
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise SceneError(f"{path}: cannot read the scene file ({type(exc).__name__})") from None
    try:
        data = yaml.load(text, Loader=_Loader)
    except yaml.YAMLError as exc:
        first = str(exc).splitlines()[0] if str(exc) else "parse error"
        raise SceneError(f"{path}: not valid YAML ({first})") from None
    if not isinstance(data, dict):
        raise SceneError(f"{path}: expected a mapping at the top level")
    allowed = {"description", "robot", "planning", "training", "directives", "package_paths"}
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise SceneError(f"{path}: unknown top-level key(s) {unknown}; allowed: {sorted(allowed)}")
    for key in ("robot", "directives"):
        if key not in data:
            raise SceneError(f"{path}: missing required key '{key}'")
    robot = _typed(RobotConfig, data["robot"], f"{path}: robot")
    if robot.fixed_joints is not None and not (isinstance(robot.fixed_joints, dict) and all(
            isinstance(k, str) and _is_number(v) and math.isfinite(v) for k, v in robot.fixed_joints.items())):
        raise SceneError(f"{path}: robot.fixed_joints must map joint names to finite positions")
    for key in ("group", "group_state"):
        if getattr(robot, key) is not None and (not isinstance(getattr(robot, key), str) or not getattr(robot, key)):
            raise SceneError(f"{path}: robot.{key} must be the name of an SRDF {key.replace('_', ' ')}")
    if robot.group is not None and not robot.srdf:
        raise SceneError(f"{path}: robot.group needs robot.srdf (the SRDF that defines the group)")
    if not isinstance(robot.model_instance, str) or not robot.model_instance:
        raise SceneError(f"{path}: robot.model_instance must be a non-empty string")
    planning = _typed(PlanningConfig, data.get("planning") or {}, f"{path}: planning")
    _check_vector(planning.q_min, f"{path}: planning.q_min")
    _check_vector(planning.q_max, f"{path}: planning.q_max")
    for key in ("d_min", "d_max", "path_resolution"):
        value = getattr(planning, key)
        if not _is_number(value) or not math.isfinite(value) or value <= 0:
            raise SceneError(f"{path}: planning.{key} must be a positive number, got {value!r}")
    if planning.periodic is not None and (
            not isinstance(planning.periodic, list) or not all(isinstance(j, str) for j in planning.periodic)):
        raise SceneError(f"{path}: planning.periodic must be a list of joint names")
    if planning.speed_model not in ("clearance", "manifold"):
        raise SceneError(f"{path}: planning.speed_model must be 'clearance' or 'manifold', got {planning.speed_model!r}")
    if planning.speed_model == "manifold":
        if not isinstance(planning.manifold_mesh, str) or not planning.manifold_mesh:
            raise SceneError(f"{path}: planning.speed_model 'manifold' needs planning.manifold_mesh (an OBJ file)")
        if not _is_number(planning.manifold_beta) or not planning.manifold_beta > 0:
            raise SceneError(f"{path}: planning.manifold_beta must be a positive number")
        if "://" not in planning.manifold_mesh:
            planning.manifold_mesh = str((path.resolve().parent / planning.manifold_mesh).resolve())
    if not isinstance(planning.self_clearance, bool):
        raise SceneError(f"{path}: planning.self_clearance must be true or false")
    if planning.d_min >= planning.d_max:
        raise SceneError(f"{path}: planning.d_min ({planning.d_min}) must be below d_max ({planning.d_max})")
    directives = data["directives"]
    if not isinstance(directives, list) or not directives or not all(isinstance(d, dict) for d in directives):
        raise SceneError(f"{path}: 'directives' must be a non-empty list of Drake model directives")
    _resolve_files(directives, path.resolve().parent)
    if robot.srdf and "://" not in robot.srdf:
        robot.srdf = str((path.resolve().parent / robot.srdf).resolve())
    training = data.get("training") or {}
    if not isinstance(training, dict):
        raise SceneError(f"{path}: 'training' must be a mapping")
    packages = data.get("package_paths") or {}
    if not isinstance(packages, dict) or not all(isinstance(k, str) and k and isinstance(v, str) and v
                                                 for k, v in packages.items()):
        raise SceneError(f"{path}: 'package_paths' must map package names to folders")
    package_paths = {}
    for name_, folder in packages.items():
        resolved = (path.resolve().parent / folder).resolve()
        if not resolved.is_dir():
            raise SceneError(f"{path}: package_paths.{name_}: no folder {resolved}")
        package_paths[name_] = str(resolved)
    return SceneConfig(
        name=name or path.stem,
        path=path.resolve(),
        description=str(data.get("description", "")).strip(),
        robot=robot,
        planning=planning,
        directives=directives,
        training=training,
        text=text,
        package_paths=package_paths,
    )
