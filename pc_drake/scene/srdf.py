"""SRDF planning groups: which of the robot's joints are planned for, and where the others are held.

A scene's ``robot.group`` names an SRDF group (``<joint>``, ``<link>``, ``<chain>`` and nested
``<group>`` entries, as MoveIt writes them). The robot's other revolute and prismatic joints are
welded: at their ``robot.fixed_joints`` position when one is given, else at the SRDF group state
``robot.group_state`` (default: the state named ``default``, when the SRDF has one), else at 0
clipped into the joint's limits.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from pc_drake.errors import SceneError, first_line

__all__ = ["read_srdf", "group_joint_names", "group_state_positions", "held_joints"]

_MOVABLE = ("revolute", "prismatic")


def read_srdf(path: str | Path, where) -> ET.Element:
    try:
        return ET.parse(path).getroot()
    except Exception as exc:  # noqa: BLE001 - missing file or bad XML: one line
        raise SceneError(f"{where}: cannot read robot.srdf {str(path)!r}: {first_line(exc)}") from None


def _robot_joints(plant, instance) -> dict[str, object]:
    return {plant.get_joint(i).name(): plant.get_joint(i) for i in plant.GetJointIndices(instance)}


def group_joint_names(root: ET.Element, group: str, plant, instance, where, _seen: tuple = ()) -> list[str]:
    """The movable joints of SRDF group ``group``, resolved through nested groups, links and chains."""
    groups = {g.get("name"): g for g in root.iter("group") if g.get("name") and len(g)}
    if group not in groups:
        raise SceneError(f"{where}: robot.group {group!r} is not a group of the SRDF (groups: "
                         f"{', '.join(sorted(groups)) or 'none'})")
    if group in _seen:
        raise SceneError(f"{where}: SRDF group {group!r} contains itself")
    joints = _robot_joints(plant, instance)
    by_child = {j.child_body().name(): j for j in joints.values()}
    names: list[str] = []
    for item in groups[group]:
        if item.tag == "joint":
            names.append(item.get("name"))
        elif item.tag == "link":
            joint = by_child.get(item.get("name"))
            if joint is not None:
                names.append(joint.name())
        elif item.tag == "chain":
            base, tip = item.get("base_link"), item.get("tip_link")
            chain, body = [], tip
            while body != base:
                joint = by_child.get(body)
                if joint is None:
                    raise SceneError(f"{where}: SRDF group {group!r}: no chain from {base!r} to {tip!r}")
                chain.append(joint.name())
                body = joint.parent_body().name()
            names.extend(reversed(chain))
        elif item.tag == "group":
            names.extend(group_joint_names(root, item.get("name"), plant, instance, where, _seen + (group,)))
    not_robot = {j.get("name") for tag in ("virtual_joint", "passive_joint") for j in root.iter(tag)}
    names = [n for n in names if n not in not_robot]  # the SRDF's own joints (a base's virtual joint)
    unknown = [n for n in names if n not in joints]
    if unknown:
        raise SceneError(f"{where}: SRDF group {group!r} names joints the robot does not have: {', '.join(unknown)}")
    ordered = list(dict.fromkeys(n for n in names if joints[n].type_name() in _MOVABLE))
    if not ordered:
        raise SceneError(f"{where}: SRDF group {group!r} has no revolute or prismatic joint")
    return ordered


def group_state_positions(root: ET.Element, state: str | None, where) -> dict[str, float]:
    """Joint positions of the SRDF ``group_state`` named ``state`` (None: 'default' if there is one)."""
    states: dict[str, list[ET.Element]] = {}
    for item in root.iter("group_state"):  # one name may hold a state for each of several groups
        states.setdefault(item.get("name"), []).append(item)
    if state is None:
        if "default" not in states:
            return {}
        state = "default"
    if state not in states:
        raise SceneError(f"{where}: robot.group_state {state!r} is not a group state of the SRDF (states: "
                         f"{', '.join(sorted(k for k in states if k)) or 'none'})")
    out = {}
    for joint in (j for item in states[state] for j in item.iter("joint")):
        try:
            out[joint.get("name")] = float(joint.get("value"))
        except (TypeError, ValueError):
            raise SceneError(f"{where}: SRDF group state {state!r}: joint {joint.get('name')!r} has no numeric value") \
                from None
    return out


def held_joints(root: ET.Element, group: str, state: str | None, given: dict | None, plant, instance,
                where) -> dict[str, float]:
    """``{joint: position}`` for every movable robot joint outside ``group``: ``given`` first
    (``robot.fixed_joints``), then the group state, then 0 clipped into the joint's limits."""
    planned = set(group_joint_names(root, group, plant, instance, where))
    given = dict(given or {})
    clash = sorted(planned & set(given))
    if clash:
        raise SceneError(f"{where}: robot.fixed_joints holds joints of the planning group {group!r}: {', '.join(clash)}")
    joints = _robot_joints(plant, instance)
    wrong = sorted(n for n in given if n not in joints or joints[n].type_name() not in _MOVABLE)
    if wrong:
        raise SceneError(f"{where}: robot.fixed_joints: the robot has no revolute or prismatic joint "
                         f"{', '.join(map(repr, wrong))}")
    stored = group_state_positions(root, state, where)
    held = {}
    for name, joint in _robot_joints(plant, instance).items():
        if joint.type_name() not in _MOVABLE or name in planned:
            continue
        if name in given:
            held[name] = float(given[name])
        elif name in stored:
            held[name] = stored[name]
        else:
            low, high = float(joint.position_lower_limits()[0]), float(joint.position_upper_limits()[0])
            held[name] = min(max(0.0, low), high)
    return held
