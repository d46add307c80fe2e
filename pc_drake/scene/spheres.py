"""Sphere covers of the robot's collision shapes, and the environment as primitives: the model
behind the clearance certificates (``pc_drake.scene.certify``).

Every sphere set here *contains* its shape (meshes: their convex hull, which is what Drake's
queries use), so a configuration whose spheres clear the environment by the checker's padding
and clear each other is free by Drake's verdict too:

- a sphere is itself; a capsule or cylinder of radius r is covered by spheres at spacing h along
  its axis (its ends included) of radius sqrt(r^2 + (h/2)^2): a point of the shape lies within r
  of the axis, at most h/2 along the axis from a centre;
- a box, mesh or convex shape is cut into slabs across its longest principal axis; each slab of
  a convex polytope is the convex hull of its own vertices and of the polytope's edges' crossings
  with the two cutting planes, so the sphere about those points contains the slab.

The environment's shapes are kept exactly (box, sphere, cylinder, capsule, half space) or, for
meshes and convex shapes, as their hull's face planes, whose largest signed distance never
exceeds the true distance to the hull: a lower bound, so the certificate stays conservative.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from pc_drake.scene.hulls import hull_planes, hull_triangles

if TYPE_CHECKING:
    from pc_drake.scene.scene import Scene

__all__ = ["SphereCover", "shape_spheres", "shape_primitive", "convex_slab_spheres", "EnvironmentPrimitives",
           "ENV_BOX", "ENV_SPHERE", "ENV_CYLINDER", "ENV_CAPSULE", "ENV_HALFSPACE", "ENV_POLYTOPE", "UnsupportedShape"]

ENV_BOX, ENV_SPHERE, ENV_CYLINDER, ENV_CAPSULE, ENV_HALFSPACE, ENV_POLYTOPE = range(6)


class UnsupportedShape(Exception):
    """A shape the cover has no conservative form for (the scene then goes without certificates)."""


def _axis_spheres(radius: float, length: float, spacing_ratio: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Spheres covering a capsule or cylinder of ``radius`` and ``length`` along z, centred at 0."""
    spacing = max(spacing_ratio * radius, 1e-6)
    n = max(1, int(np.ceil(length / spacing)))
    z = np.linspace(-length / 2, length / 2, n + 1)
    h = length / n
    r = np.sqrt(radius ** 2 + (h / 2) ** 2)
    return np.stack([np.zeros_like(z), np.zeros_like(z), z], 1), np.full(len(z), r)


def convex_slab_spheres(vertices: np.ndarray, triangles: np.ndarray, *, max_slabs: int = 12,
                        slab_ratio: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
    """Spheres containing the convex hull of ``vertices`` (its faces ``triangles``), slab by slab
    across the longest principal axis; a slab is about ``slab_ratio`` times the hull's width thick."""
    v = np.asarray(vertices, float)
    mean = v.mean(0)
    _, _, vt = np.linalg.svd(v - mean, full_matrices=False)
    axes = vt if len(vt) == 3 else np.eye(3)
    local = (v - mean) @ axes.T
    lo, hi = local.min(0), local.max(0)
    extent = hi - lo
    width = max(float(np.max(extent[1:])), 1e-6)
    n = int(np.clip(np.ceil(extent[0] / (slab_ratio * width)), 1, max_slabs))
    cuts = np.linspace(lo[0], hi[0], n + 1)
    edges = np.unique(np.sort(np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]]), 1),
                      axis=0)
    a, b = local[edges[:, 0]], local[edges[:, 1]]
    centers, radii = [], []
    for k in range(n):
        t0, t1 = cuts[k], cuts[k + 1]
        pts = [local[(local[:, 0] >= t0 - 1e-12) & (local[:, 0] <= t1 + 1e-12)]]
        for t in (t0, t1):  # the hull's edges crossing each cutting plane
            cross = (a[:, 0] - t) * (b[:, 0] - t) < 0
            if cross.any():
                s = (t - a[cross, 0]) / (b[cross, 0] - a[cross, 0])
                pts.append(a[cross] + s[:, None] * (b[cross] - a[cross]))
        p = np.concatenate(pts)
        c = 0.5 * (p.min(0) + p.max(0))
        centers.append(c @ axes + mean)
        radii.append(float(np.linalg.norm(p - c, axis=1).max()) * (1 + 1e-9) + 1e-12)
    return np.array(centers), np.array(radii)


def _box_hull(half: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float) * half
    from scipy.spatial import ConvexHull

    return corners, ConvexHull(corners).simplices


def shape_spheres(shape) -> tuple[np.ndarray, np.ndarray]:
    """Centres ``(S, 3)`` in the shape's frame and radii ``(S,)`` of spheres containing ``shape``."""
    from pydrake.geometry import Box, Capsule, Convex, Cylinder, Ellipsoid, Mesh, Sphere

    if isinstance(shape, Sphere):
        return np.zeros((1, 3)), np.array([shape.radius()])
    if isinstance(shape, (Capsule, Cylinder)):
        return _axis_spheres(shape.radius(), shape.length())
    if isinstance(shape, Box):
        return convex_slab_spheres(*_box_hull(0.5 * np.array([shape.width(), shape.depth(), shape.height()])))
    if isinstance(shape, Ellipsoid):
        return np.zeros((1, 3)), np.array([max(shape.a(), shape.b(), shape.c())])
    if isinstance(shape, (Mesh, Convex)):
        return convex_slab_spheres(*hull_triangles(shape))
    raise UnsupportedShape(type(shape).__name__)


def shape_primitive(shape, R: np.ndarray, t: np.ndarray) -> tuple[int, np.ndarray, np.ndarray | None]:
    """A shape at pose (R, t) as a primitive: its kind (``ENV_*``), its parameters (box: half extents;
    sphere: radius; cylinder and capsule: radius, half length; half space: none) and, for a mesh or
    convex shape, its hull's face planes at that pose (else None). ``UnsupportedShape`` otherwise."""
    from pydrake.geometry import Box, Capsule, Convex, Cylinder, HalfSpace, Mesh, Sphere

    p = np.zeros(3)
    if isinstance(shape, Box):
        return ENV_BOX, 0.5 * np.array([shape.width(), shape.depth(), shape.height()]), None
    if isinstance(shape, Sphere):
        p[0] = shape.radius()
        return ENV_SPHERE, p, None
    if isinstance(shape, (Cylinder, Capsule)):
        p[:2] = shape.radius(), shape.length() / 2
        return (ENV_CYLINDER if isinstance(shape, Cylinder) else ENV_CAPSULE), p, None
    if isinstance(shape, HalfSpace):
        return ENV_HALFSPACE, p, None
    if isinstance(shape, (Mesh, Convex)):
        verts, tris = hull_triangles(shape)
        return ENV_POLYTOPE, p, hull_planes(verts @ R.T + t, tris)
    raise UnsupportedShape(type(shape).__name__)


@dataclass(kw_only=True)
class SphereCover:
    """The robot's spheres: body (position in the kinematics' ``body_names``) of each, centre in that
    body's frame, radius."""

    body: np.ndarray
    center: np.ndarray
    radius: np.ndarray
    body_names: list[str]

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Per body of ``body_names``: a bounding sphere of its spheres (centre in the body frame,
        radius; radius -1 for a body without spheres)."""
        n = len(self.body_names)
        centers, radii = np.zeros((n, 3)), np.full(n, -1.0)
        for b in range(n):
            mine = self.body == b
            if mine.any():
                c = 0.5 * (self.center[mine].min(0) + self.center[mine].max(0))
                centers[b] = c
                radii[b] = float((np.linalg.norm(self.center[mine] - c, axis=1) + self.radius[mine]).max())
        return centers, radii

    @classmethod
    def from_scene(cls, scene: Scene, body_names: list[str]) -> "SphereCover":
        from pydrake.geometry import Role

        plant = scene.plant
        inspector = scene.diagram.scene_graph().model_inspector()
        body_idx, centers, radii = [], [], []
        for b, name in enumerate(body_names):
            body = plant.GetBodyByName(name, scene.robot_instance)
            frame = plant.GetBodyFrameIdIfExists(body.index())
            if frame is None:
                continue
            for g in inspector.GetGeometries(frame, Role.kProximity):
                c, r = shape_spheres(inspector.GetShape(g))
                X = inspector.GetPoseInFrame(g).GetAsMatrix4()
                centers.append(c @ X[:3, :3].T + X[:3, 3])
                radii.append(r)
                body_idx.append(np.full(len(r), b))
        if not centers:
            return cls(body=np.zeros(0, int), center=np.zeros((0, 3)), radius=np.zeros(0), body_names=body_names)
        return cls(body=np.concatenate(body_idx), center=np.concatenate(centers), radius=np.concatenate(radii),
                   body_names=body_names)


@dataclass(kw_only=True)
class EnvironmentPrimitives:
    """The environment's proximity geometries in the world: kind (``ENV_*``), pose, parameters
    (box: half extents; sphere: radius; cylinder and capsule: radius, half length; half space:
    nothing, its normal is the pose's z), the polytopes' face planes (unit normal n, offset d:
    inside where n.p <= d), and the plant body each belongs to."""

    kind: np.ndarray
    rotation: np.ndarray
    translation: np.ndarray
    params: np.ndarray
    face_start: np.ndarray
    faces: np.ndarray
    body: list
    names: list[str]

    def __len__(self) -> int:
        return len(self.kind)

    @classmethod
    def from_scene(cls, scene: Scene) -> "EnvironmentPrimitives":
        from pc_drake.scene.geometry import default_query_object, environment_geometry_ids

        query = default_query_object(scene)
        inspector = query.inspector()
        plant = scene.plant
        kind, rot, trans, params, starts, faces, bodies, names = [], [], [], [], [0], [], [], []
        for g in environment_geometry_ids(scene):
            shape = inspector.GetShape(g)
            pose = query.GetPoseInWorld(g)
            R, t = pose.rotation().matrix(), pose.translation()
            k, p, planes = shape_primitive(shape, R, t)
            if planes is not None:
                faces.append(planes)
            kind.append(k)
            rot.append(R)
            trans.append(t)
            params.append(p)
            starts.append(starts[-1] + (len(faces[-1]) if k == ENV_POLYTOPE else 0))
            bodies.append(plant.GetBodyFromFrameId(inspector.GetFrameId(g)))
            names.append(inspector.GetName(g))
        return cls(kind=np.array(kind, dtype=np.int64), rotation=np.array(rot).reshape(-1, 3, 3),
                   translation=np.array(trans).reshape(-1, 3), params=np.array(params).reshape(-1, 3),
                   face_start=np.array(starts, dtype=np.int64),
                   faces=np.concatenate(faces) if faces else np.zeros((0, 4)), body=bodies, names=names)
