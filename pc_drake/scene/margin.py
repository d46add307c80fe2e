"""What the exact path check guarantees between its samples.

``Scene.check_path`` checks configurations spaced at most ``path_resolution`` apart (L2 in joint
units) and accepts a path only if every sample is free: no self-contact, and at least ``d_min``
from the environment (the checker's padding). Between two samples the robot is not checked, but
it cannot move far: a robot point moves at most ``R_j`` metres per unit of joint ``j`` (a revolute
joint: the largest distance of any point downstream from the joint's axis; a prismatic joint: 1),
so along a straight joint-space step of length ``t`` it moves at most ``|R|_2 * t``. (Prismatic
joints that come first in the chain translate everything below them along fixed world axes:
together they move a point by ``|A dq|``, ``A`` their world axes, so they count as one entry
``sigma_max(A)`` instead of one per joint; 1 for orthogonal axes.) Every
configuration of an accepted path lies within ``path_resolution / 2`` of a sample, so anywhere on
it the clearance to the environment is at least

    d_min - |R|_2 * path_resolution / 2,

and the path touches no obstacle anywhere when that is positive. (Self-contact is checked at the
samples only, with no padding.)

``R`` here is a bound that holds in every configuration: the sum of the fixed offsets along the
kinematic chain from the joint to each body (prismatic travel at its box limits included) plus
the radius of the body's collision geometry about its origin (meshes: their convex hull, which is
what Drake's distance queries use).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from pc_drake.errors import SceneError

if TYPE_CHECKING:
    from pc_drake.scene.scene import Scene

__all__ = ["MarginGuarantee", "margin_guarantee", "lever_arms", "body_lever_arms", "body_radii"]


@dataclass(frozen=True)
class MarginGuarantee:
    """The check's margin between samples for one scene (lengths in metres)."""

    lever_arms: np.ndarray
    """``(dof,)``: the most any robot point moves per unit of each joint (m/rad or m/m)."""
    path_resolution: float
    d_min: float
    base_axes_gain: float = 0.0
    """``sigma_max`` of the world axes of the prismatic joints that come first in the chain (0: none);
    those joints count as this one entry, not as their ``lever_arms``."""
    base_axes: tuple[int, ...] = ()
    """Coordinates of those prismatic joints."""

    @property
    def point_speed(self) -> float:
        """Metres of robot-point motion per unit of joint-space (L2) motion."""
        rest = np.delete(self.lever_arms, list(self.base_axes))
        return float(np.sqrt(self.base_axes_gain ** 2 + np.sum(rest ** 2)))

    @property
    def between_samples(self) -> float:
        """The most any robot point can be from where it was at the nearer check sample."""
        return 0.5 * self.path_resolution * self.point_speed

    @property
    def clearance(self) -> float:
        """Guaranteed clearance to the environment anywhere on an accepted path (negative: none)."""
        return self.d_min - self.between_samples

    @property
    def contact_free(self) -> bool:
        """Whether an accepted path touches no obstacle anywhere, not only at its samples."""
        return self.clearance > 0.0

    def to_dict(self) -> dict:
        return {"lever_arms_m": [float(v) for v in self.lever_arms], "point_speed_m": self.point_speed,
                "path_resolution": self.path_resolution, "d_min_m": self.d_min,
                "between_samples_m": self.between_samples, "guaranteed_clearance_m": self.clearance,
                "contact_free": self.contact_free}


def margin_guarantee(scene: Scene, *, extra_radii: dict[str, float] | None = None) -> MarginGuarantee:
    """The ``MarginGuarantee`` of ``scene``'s exact check at its ``path_resolution``; ``extra_radii``
    (body name -> radius) widens a body's radius to cover points beyond its geometry too."""
    coords, gain = _base_axes(scene)
    return MarginGuarantee(lever_arms(scene, extra_radii=extra_radii), float(scene.path_resolution),
                           float(scene.d_min), gain, coords)


def _base_axes(scene: Scene) -> tuple[tuple[int, ...], float]:
    """The coordinates of the prismatic joints whose chain to the world holds only prismatic and
    welded joints (their axes are fixed in the world), and ``sigma_max`` of those axes."""
    plant = scene.plant
    context = plant.CreateDefaultContext()
    world = plant.world_body().index()
    coords, axes = [], []
    for j in plant.GetJointIndices(scene.robot_instance):
        joint = plant.get_joint(j)
        if joint.type_name() != "prismatic":
            continue
        body, fixed = joint.parent_body(), True
        while body.index() != world:
            upstream = next((plant.get_joint(k) for k in plant.GetJointIndices()
                             if plant.get_joint(k).child_body().index() == body.index()), None)
            if upstream is None or upstream.type_name() not in ("prismatic", "weld"):
                fixed = False
                break
            body = upstream.parent_body()
        if fixed:
            rotation = joint.frame_on_parent().CalcPoseInWorld(context).rotation().matrix()
            coords.append(joint.position_start())
            axes.append(rotation @ np.asarray(joint.translation_axis(), dtype=float))
    if not coords:
        return (), 0.0
    return tuple(coords), float(np.linalg.norm(np.stack(axes, axis=1), ord=2))


def _shape_radius(shape) -> float:
    """Radius of a geometry about its own frame's origin."""
    from pydrake.geometry import Box, Capsule, Convex, Cylinder, Ellipsoid, Mesh, Sphere

    if isinstance(shape, Sphere):
        return shape.radius()
    if isinstance(shape, Box):
        return 0.5 * float(np.linalg.norm([shape.width(), shape.depth(), shape.height()]))
    if isinstance(shape, Cylinder):
        return float(np.hypot(shape.radius(), 0.5 * shape.length()))
    if isinstance(shape, Capsule):
        return shape.radius() + 0.5 * shape.length()
    if isinstance(shape, Ellipsoid):
        return max(shape.a(), shape.b(), shape.c())
    if isinstance(shape, (Mesh, Convex)):
        hull = shape.GetConvexHull()  # scaled; what the distance queries see
        return max(float(np.linalg.norm(hull.vertex(i))) for i in range(hull.num_vertices()))
    raise SceneError(f"no radius bound for a robot geometry of type {type(shape).__name__}")


def body_radii(scene: Scene) -> dict[str, float]:
    """Robot body name -> radius of its collision geometry about the body origin (0: none)."""
    return {scene.plant.get_body(b).name(): r for b, r in _radii_by_index(scene).items()}


def _radii_by_index(scene: Scene) -> dict:
    """Body index -> radius of its collision geometry about the body origin (0: none)."""
    from pydrake.geometry import Role

    plant = scene.plant
    inspector = scene.diagram.scene_graph().model_inspector()
    out = {}
    for b in plant.GetBodyIndices(scene.robot_instance):
        frame = plant.GetBodyFrameIdIfExists(b)
        radius = 0.0
        if frame is not None:
            for gid in inspector.GetGeometries(frame, Role.kProximity):
                offset = float(np.linalg.norm(inspector.GetPoseInFrame(gid).translation()))
                radius = max(radius, offset + _shape_radius(inspector.GetShape(gid)))
        out[b] = radius
    return out


def lever_arms(scene: Scene, *, extra_radii: dict[str, float] | None = None) -> np.ndarray:
    """``(dof,)``: for each joint coordinate, the most a robot point moves per unit of it, in every
    configuration (see the module docstring); ``extra_radii`` as in ``margin_guarantee``."""
    table = body_lever_arms(scene, extra_radii=extra_radii)
    return np.max(np.stack(list(table.values())), axis=0) if table else np.zeros(scene.dof)


def body_lever_arms(scene: Scene, *, extra_radii: dict[str, float] | None = None) -> dict[str, np.ndarray]:
    """Robot body name -> ``(dof,)``: the most a point of that body moves per unit of each joint
    coordinate (0 for the joints it is not downstream of), in every configuration."""
    plant = scene.plant
    radii = {int(b): r for b, r in _radii_by_index(scene).items()}
    for name, r in (extra_radii or {}).items():
        b = int(plant.GetBodyByName(name, scene.robot_instance).index())
        radii[b] = max(radii.get(b, 0.0), float(r))
    inboard = {}  # child body index -> its inboard joint
    for j in plant.GetJointIndices(scene.robot_instance):
        joint = plant.get_joint(j)
        inboard[int(joint.child_body().index())] = joint
    travel = np.maximum(np.abs(scene.q_min), np.abs(scene.q_max))

    def reach(joint, body: int) -> float:
        """Bound on the distance from ``joint``'s frame origin to any point of ``body``."""
        total, current = radii.get(body, 0.0), body
        while True:
            k = inboard.get(current)
            if k is None:
                raise SceneError(f"body {plant.get_body(current).name()} is not downstream of joint {joint.name()}")
            total += float(np.linalg.norm(k.frame_on_child().GetFixedPoseInBodyFrame().translation()))
            if k.index() == joint.index():
                return total
            if k.type_name() == "prismatic":
                total += float(travel[k.position_start()])
            elif k.num_positions() and k.type_name() != "revolute":
                raise SceneError(f"no margin bound for a {k.type_name()} joint ({k.name()})")
            total += float(np.linalg.norm(k.frame_on_parent().GetFixedPoseInBodyFrame().translation()))
            current = int(k.parent_body().index())

    table = {plant.get_body(b).name(): np.zeros(scene.dof) for b in plant.GetBodyIndices(scene.robot_instance)}
    for j in plant.GetJointIndices(scene.robot_instance):
        joint = plant.get_joint(j)
        if joint.num_positions() == 0:
            continue
        if joint.type_name() not in ("prismatic", "revolute"):
            raise SceneError(f"no margin bound for a {joint.type_name()} joint ({joint.name()})")
        for b in plant.GetBodiesKinematicallyAffectedBy([j]):
            arm = 1.0 if joint.type_name() == "prismatic" else reach(joint, int(b))
            table[plant.get_body(b).name()][joint.position_start()] = arm
    return table
