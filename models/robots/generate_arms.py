"""Writes the custom-built arm's SDFormat files (4-DoF and 6-DoF variants).

Links are capsules (and a box gripper) with solid-cylinder inertias; every revolute
joint has position, velocity and effort limits, so Drake adds an actuator for it and the
arm can be simulated. Run ``python models/robots/generate_arms.py`` after editing.
"""

from __future__ import annotations

import math
from pathlib import Path

HERE = Path(__file__).resolve().parent
DENSITY = 1200.0  # kg/m^3, a light aluminium/plastic arm


def capsule_inertial(radius: float, length: float, center_x: float, along_x: bool) -> str:
    volume = math.pi * radius**2 * (length + 4.0 / 3.0 * radius)
    m = DENSITY * volume
    axial = 0.5 * m * radius**2
    transverse = m * (3 * radius**2 + (length + 2 * radius) ** 2) / 12.0
    ixx, iyy, izz = (axial, transverse, transverse) if along_x else (transverse, transverse, axial)
    cx, cz = (center_x, 0.0) if along_x else (0.0, center_x)
    return (f"      <inertial><pose>{cx:.4f} 0 {cz:.4f} 0 0 0</pose><mass>{m:.4f}</mass>"
            f"<inertia><ixx>{ixx:.6g}</ixx><iyy>{iyy:.6g}</iyy><izz>{izz:.6g}</izz>"
            "<ixy>0</ixy><ixz>0</ixz><iyz>0</iyz></inertia></inertial>\n")


def capsule(name: str, radius: float, length: float, center: float, along_x: bool, color: str) -> str:
    pose = f"<pose>{center:.4f} 0 0 0 1.5708 0</pose>" if along_x else f"<pose>0 0 {center:.4f} 0 0 0</pose>"
    geometry = f"<geometry><capsule><radius>{radius}</radius><length>{length}</length></capsule></geometry>"
    return (f"      <collision name=\"{name}\">{pose}{geometry}</collision>\n"
            f"      <visual name=\"{name}_visual\">{pose}{geometry}<material><diffuse>{color}</diffuse></material></visual>\n")


def box(name: str, size, center, color: str) -> str:
    pose = f"<pose>{center[0]:.4f} {center[1]:.4f} {center[2]:.4f} 0 0 0</pose>"
    geometry = f"<geometry><box><size>{size[0]} {size[1]} {size[2]}</size></box></geometry>"
    return (f"      <collision name=\"{name}\">{pose}{geometry}</collision>\n"
            f"      <visual name=\"{name}_visual\">{pose}{geometry}<material><diffuse>{color}</diffuse></material></visual>\n")


def link(name: str, pose_in_model: str, body: str, inertial: str) -> str:
    return f"    <link name=\"{name}\">\n      <pose>{pose_in_model}</pose>\n{inertial}{body}    </link>\n"


def joint(name: str, parent: str, child: str, axis: str, lower: float, upper: float, effort: float) -> str:
    return (f"    <joint name=\"{name}\" type=\"revolute\">\n      <parent>{parent}</parent><child>{child}</child>\n"
            f"      <axis><xyz>{axis}</xyz><limit><lower>{lower:.5f}</lower><upper>{upper:.5f}</upper>"
            f"<effort>{effort}</effort><velocity>2.0</velocity></limit>"
            "<dynamics><damping>0.1</damping></dynamics></axis>\n    </joint>\n")


BLUE, ORANGE, DARK = "0.20 0.40 0.75 1", "0.95 0.55 0.15 1", "0.2 0.2 0.2 1"
PI = math.pi
PITCH = 2.6  # pitch joint limit (rad)


def arm(dof: int) -> str:
    """The arm, all link frames at their joints, base at the model origin, x forward."""
    parts = []
    z1 = 0.10   # yaw joint height
    z2 = 0.25   # shoulder height above the yaw joint
    l2, l3 = 0.30, 0.25
    parts.append(link("base", "0 0 0 0 0 0",
                      "      <collision name=\"base\"><pose>0 0 0.05 0 0 0</pose><geometry><cylinder><radius>0.07</radius><length>0.1</length></cylinder></geometry></collision>\n"
                      "      <visual name=\"base_visual\"><pose>0 0 0.05 0 0 0</pose><geometry><cylinder><radius>0.07</radius><length>0.1</length></cylinder></geometry><material><diffuse>0.2 0.2 0.2 1</diffuse></material></visual>\n",
                      capsule_inertial(0.07, 0.1, 0.05, False)))
    parts.append(link("link1", f"0 0 {z1} 0 0 0", capsule("link1", 0.045, 0.17, 0.11, False, BLUE),
                      capsule_inertial(0.045, 0.17, 0.11, False)))
    parts.append(joint("joint1", "base", "link1", "0 0 1", -PI, PI, 40))
    parts.append(link("link2", f"0 0 {z1 + z2} 0 0 0", capsule("link2", 0.04, l2, l2 / 2, True, ORANGE),
                      capsule_inertial(0.04, l2, l2 / 2, True)))
    parts.append(joint("joint2", "link1", "link2", "0 1 0", -PITCH, PITCH, 40))
    parts.append(link("link3", f"{l2} 0 {z1 + z2} 0 0 0", capsule("link3", 0.035, l3, l3 / 2, True, BLUE),
                      capsule_inertial(0.035, l3, l3 / 2, True)))
    parts.append(joint("joint3", "link2", "link3", "0 1 0", -PITCH, PITCH, 20))
    x4 = l2 + l3
    if dof == 4:
        parts.append(link("link4", f"{x4} 0 {z1 + z2} 0 0 0",
                          capsule("link4", 0.03, 0.08, 0.07, True, ORANGE)
                          + box("gripper", (0.03, 0.10, 0.03), (0.14, 0, 0), DARK),
                          capsule_inertial(0.03, 0.08, 0.07, True)))
        parts.append(joint("joint4", "link3", "link4", "0 1 0", -PITCH, PITCH, 10))
        tool_x = x4 + 0.16
    else:
        parts.append(link("link4", f"{x4} 0 {z1 + z2} 0 0 0", capsule("link4", 0.032, 0.04, 0.04, True, ORANGE),
                          capsule_inertial(0.032, 0.04, 0.04, True)))
        parts.append(joint("joint4", "link3", "link4", "1 0 0", -PI, PI, 10))
        x5 = x4 + 0.08
        parts.append(link("link5", f"{x5} 0 {z1 + z2} 0 0 0", capsule("link5", 0.03, 0.06, 0.045, True, BLUE),
                          capsule_inertial(0.03, 0.06, 0.045, True)))
        parts.append(joint("joint5", "link4", "link5", "0 1 0", -PITCH, PITCH, 10))
        x6 = x5 + 0.09
        parts.append(link("link6", f"{x6} 0 {z1 + z2} 0 0 0",
                          box("palm", (0.03, 0.10, 0.03), (0.015, 0, 0), DARK)
                          + box("finger_left", (0.07, 0.015, 0.025), (0.05, 0.04, 0), DARK)
                          + box("finger_right", (0.07, 0.015, 0.025), (0.05, -0.04, 0), DARK),
                          capsule_inertial(0.03, 0.05, 0.03, True)))
        parts.append(joint("joint6", "link5", "link6", "1 0 0", -PI, PI, 5))
        tool_x = x6 + 0.08
    ee = "link4" if dof == 4 else "link6"
    parts.append(f"    <frame name=\"tool\" attached_to=\"{ee}\">"
                 f"<pose relative_to=\"__model__\">{tool_x:.3f} 0 {z1 + z2} 0 0 0</pose></frame>\n")
    return ("<?xml version=\"1.0\"?>\n<!-- Generated by generate_arms.py: edit that file, not this one. -->\n"
            f"<sdf version=\"1.9\">\n  <model name=\"arm{dof}\">\n{''.join(parts)}  </model>\n</sdf>\n")


def main() -> None:
    for dof in (4, 6):
        path = HERE / f"arm{dof}.sdf"
        path.write_text(arm(dof))
        print("wrote", path)


if __name__ == "__main__":
    main()
