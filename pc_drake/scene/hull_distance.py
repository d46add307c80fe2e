"""Lower bounds on the distance between the robot's collision shapes and the environment's (or
another link's), for the clearance certificates where the sphere cover is too loose.

The sphere cover (``pc_drake.scene.spheres``) contains each shape with some room to spare: a
UR5 link's spheres reach centimetres beyond its convex hull, so a configuration a few
centimetres from a shelf may not be certified by them. Here each robot shape is a convex *core*
(a point set: a mesh's convex hull vertices, which is what Drake's distance queries use; a box's
corners; a capsule's or cylinder's axis ends; a sphere's centre) grown by a radius, and each
environment shape is given by its support function (box, sphere, cylinder, capsule, polytope
vertices; a half space directly). For any direction n, ``min over A of n.a - max over B of n.b``
is a lower bound on the distance between convex sets A and B; a few iterations of GJK (the
nearest point of the Minkowski difference to the origin, over a simplex of its support points)
find a direction near the best one. Any direction gives a valid bound, so the bound is
conservative however far the iteration gets.

On the robot, a cylinder is bounded by the regular prism around it and an ellipsoid by the sphere
of its largest radius: both contain the shape, so the bound stays a lower bound.

Its numba kernels release the GIL (``pc_drake.scene.jit``: the planner's workers run them side by side).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from pc_drake.scene.hulls import hull_triangles
from pc_drake.scene.jit import njit as _njit
from pc_drake.scene.spheres import ENV_BOX, ENV_CAPSULE, ENV_CYLINDER, ENV_HALFSPACE, ENV_POLYTOPE, ENV_SPHERE

if TYPE_CHECKING:
    from pc_drake.scene.scene import Scene
    from pc_drake.scene.spheres import EnvironmentPrimitives

__all__ = ["RobotCores", "environment_vertices", "HULL_TOLERANCE", "ITERATIONS"]

HULL_TOLERANCE = 1e-5
"""A bound must exceed the padding by this much (m) to certify: Drake's own distances between
convex shapes (GJK) are accurate to far less, so a certified pair is clear by Drake's verdict too."""
ITERATIONS = 24
"""GJK iterations per pair at most."""
PRISM_SIDES = 24
"""A robot cylinder's core is the regular prism with this many sides around it (0.9 % wider)."""


@dataclass(kw_only=True)
class RobotCores:
    """Each robot collision geometry as a convex core in its body's frame grown by a radius:
    ``body`` (position in the kinematics' body list), ``first``/``count`` into ``vertices``,
    ``radius``; ``body_first``/``body_count``: each body's geometries in one run; ``geometries``:
    each one's SceneGraph ``GeometryId``."""

    body: np.ndarray
    first: np.ndarray
    count: np.ndarray
    radius: np.ndarray
    vertices: np.ndarray
    body_first: np.ndarray
    body_count: np.ndarray
    geometries: list

    @classmethod
    def from_scene(cls, scene: Scene, body_names: list[str]) -> "RobotCores":
        from pydrake.geometry import Box, Capsule, Convex, Cylinder, Ellipsoid, Mesh, Role, Sphere

        plant = scene.plant
        inspector = scene.diagram.scene_graph().model_inspector()
        body, first, count, radius, verts, ids = [], [], [], [], [], []
        n = 0
        for b, name in enumerate(body_names):
            frame = plant.GetBodyFrameIdIfExists(plant.GetBodyByName(name, scene.robot_instance).index())
            if frame is None:
                continue
            for g in inspector.GetGeometries(frame, Role.kProximity):
                shape = inspector.GetShape(g)
                r = 0.0
                if isinstance(shape, (Mesh, Convex)):
                    v = hull_triangles(shape)[0]
                elif isinstance(shape, Box):
                    h = 0.5 * np.array([shape.width(), shape.depth(), shape.height()])
                    v = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float) * h
                elif isinstance(shape, Capsule):
                    v, r = np.array([[0.0, 0.0, -shape.length() / 2], [0.0, 0.0, shape.length() / 2]]), shape.radius()
                elif isinstance(shape, Cylinder):
                    v = _prism(shape.radius(), shape.length())
                elif isinstance(shape, Sphere):
                    v, r = np.zeros((1, 3)), shape.radius()
                elif isinstance(shape, Ellipsoid):
                    v, r = np.zeros((1, 3)), max(shape.a(), shape.b(), shape.c())
                else:  # a half space on the robot: the scene has no certificates at all (``Certifier``)
                    continue
                X = inspector.GetPoseInFrame(g).GetAsMatrix4()
                verts.append(v @ X[:3, :3].T + X[:3, 3])
                body.append(b)
                ids.append(g)
                first.append(n)
                count.append(len(v))
                radius.append(float(r))
                n += len(v)
        order = np.argsort(np.asarray(body, dtype=np.int64), kind="stable")
        body_arr = np.asarray(body, dtype=np.int64)[order]
        nb = len(body_names)
        body_count = np.bincount(body_arr, minlength=nb).astype(np.int64)
        return cls(body=body_arr, first=np.asarray(first, dtype=np.int64)[order],
                   count=np.asarray(count, dtype=np.int64)[order], radius=np.asarray(radius, float)[order],
                   vertices=np.concatenate(verts) if verts else np.zeros((0, 3)),
                   body_first=np.concatenate([[0], np.cumsum(body_count)[:-1]]).astype(np.int64), body_count=body_count,
                   geometries=[ids[i] for i in order])


    @classmethod
    def none(cls, bodies: int) -> "RobotCores":
        """No cores for any of ``bodies`` bodies (certificates by the spheres alone)."""
        return cls(body=np.zeros(0, np.int64), first=np.zeros(0, np.int64), count=np.zeros(0, np.int64), radius=np.zeros(0),
                   vertices=np.zeros((0, 3)), body_first=np.zeros(bodies, np.int64), body_count=np.zeros(bodies, np.int64),
                   geometries=[])


def _prism(radius: float, length: float, sides: int = PRISM_SIDES) -> np.ndarray:
    """Corners of the regular prism around a cylinder along z (its faces touch the cylinder)."""
    angle = 2 * np.pi * np.arange(sides) / sides
    ring = radius / np.cos(np.pi / sides) * np.stack([np.cos(angle), np.sin(angle)], 1)
    return np.concatenate([np.column_stack([ring, np.full(sides, z)]) for z in (-length / 2, length / 2)])


def environment_vertices(scene: Scene, env: EnvironmentPrimitives) -> tuple[np.ndarray, np.ndarray]:
    """The polytopes' hull vertices in the world (``vert_start (K + 1,)``, ``vertices (V, 3)``), in the
    order of ``env`` (the other shapes own none)."""
    from pc_drake.scene.geometry import default_query_object, environment_geometry_ids

    query = default_query_object(scene)
    inspector = query.inspector()
    starts, verts = [0], []
    for k, g in enumerate(environment_geometry_ids(scene)):
        if env.kind[k] == ENV_POLYTOPE:
            pose = query.GetPoseInWorld(g)
            v = hull_triangles(inspector.GetShape(g))[0]
            verts.append(v @ pose.rotation().matrix().T + pose.translation())
        starts.append(starts[-1] + (len(verts[-1]) if env.kind[k] == ENV_POLYTOPE else 0))
    return np.asarray(starts, dtype=np.int64), np.concatenate(verts) if verts else np.zeros((0, 3))


@_njit
def _vertex_support(vertices, first, count, pose, u, out):
    """The core's point (world) farthest along ``u``: its vertices at ``pose (4, 4)``."""
    ux = pose[0, 0] * u[0] + pose[1, 0] * u[1] + pose[2, 0] * u[2]  # u in the body frame
    uy = pose[0, 1] * u[0] + pose[1, 1] * u[1] + pose[2, 1] * u[2]
    uz = pose[0, 2] * u[0] + pose[1, 2] * u[1] + pose[2, 2] * u[2]
    best, arg = -1e300, first
    for v in range(first, first + count):
        d = ux * vertices[v, 0] + uy * vertices[v, 1] + uz * vertices[v, 2]
        if d > best:
            best, arg = d, v
    for r in range(3):
        out[r] = (pose[r, 0] * vertices[arg, 0] + pose[r, 1] * vertices[arg, 1] + pose[r, 2] * vertices[arg, 2]
                  + pose[r, 3])


@_njit
def _env_support(k, kind, rot, trans, params, vert_start, env_vertices, u, out):
    """The core of environment shape ``k`` (a sphere's or capsule's without its radius) farthest along ``u``."""
    for r in range(3):
        out[r] = trans[k, r]
    if kind[k] == ENV_BOX:
        for i in range(3):
            d = rot[k, 0, i] * u[0] + rot[k, 1, i] * u[1] + rot[k, 2, i] * u[2]
            h = params[k, i] if d >= 0.0 else -params[k, i]
            for r in range(3):
                out[r] += h * rot[k, r, i]
    elif kind[k] == ENV_CAPSULE or kind[k] == ENV_CYLINDER:
        d = rot[k, 0, 2] * u[0] + rot[k, 1, 2] * u[1] + rot[k, 2, 2] * u[2]
        h = params[k, 1] if d >= 0.0 else -params[k, 1]
        for r in range(3):
            out[r] += h * rot[k, r, 2]
        if kind[k] == ENV_CYLINDER:  # the rim: the part of u across the axis, at the radius
            px, py, pz = u[0] - d * rot[k, 0, 2], u[1] - d * rot[k, 1, 2], u[2] - d * rot[k, 2, 2]
            n = np.sqrt(px * px + py * py + pz * pz)
            if n > 1e-12:
                out[0] += params[k, 0] * px / n
                out[1] += params[k, 0] * py / n
                out[2] += params[k, 0] * pz / n
    elif kind[k] == ENV_POLYTOPE:
        best, arg = -1e300, vert_start[k]
        for v in range(vert_start[k], vert_start[k + 1]):
            d = u[0] * env_vertices[v, 0] + u[1] * env_vertices[v, 1] + u[2] * env_vertices[v, 2]
            if d > best:
                best, arg = d, v
        for r in range(3):
            out[r] = env_vertices[arg, r]
    # ENV_SPHERE: the centre


@_njit
def env_core_radius(k, kind, params):
    """The radius grown around environment shape ``k``'s core (spheres and capsules)."""
    if kind[k] == ENV_SPHERE or kind[k] == ENV_CAPSULE:
        return params[k, 0]
    return 0.0


@_njit
def core_distance_bound(vertices, first, count, pose, other_first, other_count, other_pose, k, kind, rot, trans, params,
                        vert_start, env_vertices, need, a, b, u):
    """A lower bound on the distance between a robot core (``first``/``count`` at ``pose``) and either
    environment shape ``k``'s core (``k >= 0``) or another robot core (``k < 0``: ``other_*``).
    Iterates until the bound exceeds ``need`` by a quarter of the remaining gap, the gap closes, the
    distance is shown to be below ``need`` (returns the bound then, below ``need``) or ``ITERATIONS``
    pass. ``a``, ``b``, ``u``: scratch (3,)."""
    if k >= 0 and kind[k] == ENV_HALFSPACE:  # exact: the lowest vertex above the plane z = 0 of its frame
        low = 1e300
        for v in range(first, first + count):
            for r in range(3):
                a[r] = (pose[r, 0] * vertices[v, 0] + pose[r, 1] * vertices[v, 1] + pose[r, 2] * vertices[v, 2]
                        + pose[r, 3])
            h = ((a[0] - trans[k, 0]) * rot[k, 0, 2] + (a[1] - trans[k, 1]) * rot[k, 1, 2]
                 + (a[2] - trans[k, 2]) * rot[k, 2, 2])
            low = min(low, h)
        return low
    simplex, lam, e, G, h = np.empty((4, 3)), np.empty(4), np.empty((3, 3)), np.empty((3, 3)), np.empty(3)
    idx = np.empty(4, dtype=np.int64)
    for r in range(3):  # points of the two cores (a polytope's frame origin may lie outside it: a vertex)
        a[r] = pose[r, 0] * vertices[first, 0] + pose[r, 1] * vertices[first, 1] + pose[r, 2] * vertices[first, 2] + pose[r, 3]
        if k < 0:
            b[r] = (other_pose[r, 0] * vertices[other_first, 0] + other_pose[r, 1] * vertices[other_first, 1]
                    + other_pose[r, 2] * vertices[other_first, 2] + other_pose[r, 3])
        elif kind[k] == ENV_POLYTOPE:
            b[r] = env_vertices[vert_start[k], r]
        else:  # the centre: on the core of a box, sphere, capsule or cylinder
            b[r] = trans[k, r]
    v = np.empty(3)
    for r in range(3):
        v[r] = a[r] - b[r]
    n = 0
    lower = -1e300
    for _ in range(ITERATIONS):
        norm = np.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
        if norm < 1e-12:  # touching or overlapping
            return lower
        # the Minkowski difference's point lowest along v: the robot core's lowest, the other's highest
        u[0], u[1], u[2] = -v[0], -v[1], -v[2]
        _vertex_support(vertices, first, count, pose, u, a)
        if k >= 0:
            _env_support(k, kind, rot, trans, params, vert_start, env_vertices, v, b)
        else:
            _vertex_support(vertices, other_first, other_count, other_pose, v, b)
        w0, w1, w2 = a[0] - b[0], a[1] - b[1], a[2] - b[2]
        lower = max(lower, (v[0] * w0 + v[1] * w1 + v[2] * w2) / norm)  # every point of it lies beyond this along v
        if norm <= need or norm - lower < 1e-9:  # below need (the distance is at most norm), or converged
            return lower
        if lower >= need and norm - lower <= 0.25 * (lower - need):
            return lower
        simplex[n, 0], simplex[n, 1], simplex[n, 2] = w0, w1, w2
        n = _closest_on_simplex(simplex, n + 1, v, lam, e, G, h, idx)
        if n == 0:  # degenerate (numerically): keep what is proved
            return lower
        if n == 4:  # the origin inside: overlapping
            return lower
    return lower


@_njit
def _closest_on_simplex(simplex, n, v, lam, e, G, h, idx):
    """The point of the hull of ``simplex[:n]`` (n <= 4 points) nearest the origin into ``v``; the
    simplex is reduced to the points of the face it lies on, whose number is returned (0: none found;
    4: the origin is inside the tetrahedron). Each face's affine projection is solved directly and the
    nearest one with non-negative weights is kept (Johnson's distance subalgorithm by enumeration).
    ``lam (4,)``, ``e``, ``G (3, 3)``, ``h (3,)``, ``idx (4,) int``: scratch."""
    best, best_mask = 1e300, 0
    for mask in range(1, 1 << n):
        m = 0
        for i in range(n):
            if mask & (1 << i):
                idx[m] = i
                m += 1
        o = idx[0]
        for i in range(1, m):
            for r in range(3):
                e[i - 1, r] = simplex[idx[i], r] - simplex[o, r]
        # G mu = -E w_o, G = E E^T ((m - 1) x (m - 1))
        ok = True
        mu0 = mu1 = mu2 = 0.0
        if m == 2:
            g = e[0, 0] * e[0, 0] + e[0, 1] * e[0, 1] + e[0, 2] * e[0, 2]
            if g < 1e-24:
                ok = False
            else:
                mu0 = -(e[0, 0] * simplex[o, 0] + e[0, 1] * simplex[o, 1] + e[0, 2] * simplex[o, 2]) / g
        elif m >= 3:
            for i in range(m - 1):
                h[i] = -(e[i, 0] * simplex[o, 0] + e[i, 1] * simplex[o, 1] + e[i, 2] * simplex[o, 2])
                for j in range(m - 1):
                    G[i, j] = e[i, 0] * e[j, 0] + e[i, 1] * e[j, 1] + e[i, 2] * e[j, 2]
            if m == 3:
                det = G[0, 0] * G[1, 1] - G[0, 1] * G[1, 0]
                scale = G[0, 0] * G[1, 1] + 1e-300
                if abs(det) < 1e-12 * scale:
                    ok = False
                else:
                    mu0 = (h[0] * G[1, 1] - G[0, 1] * h[1]) / det
                    mu1 = (G[0, 0] * h[1] - h[0] * G[1, 0]) / det
            else:
                det = (G[0, 0] * (G[1, 1] * G[2, 2] - G[1, 2] * G[2, 1]) - G[0, 1] * (G[1, 0] * G[2, 2] - G[1, 2] * G[2, 0])
                       + G[0, 2] * (G[1, 0] * G[2, 1] - G[1, 1] * G[2, 0]))
                scale = G[0, 0] * G[1, 1] * G[2, 2] + 1e-300
                if abs(det) < 1e-12 * scale:
                    ok = False
                else:
                    mu0 = (h[0] * (G[1, 1] * G[2, 2] - G[1, 2] * G[2, 1]) - G[0, 1] * (h[1] * G[2, 2] - G[1, 2] * h[2])
                           + G[0, 2] * (h[1] * G[2, 1] - G[1, 1] * h[2])) / det
                    mu1 = (G[0, 0] * (h[1] * G[2, 2] - G[1, 2] * h[2]) - h[0] * (G[1, 0] * G[2, 2] - G[1, 2] * G[2, 0])
                           + G[0, 2] * (G[1, 0] * h[2] - h[1] * G[2, 0])) / det
                    mu2 = (G[0, 0] * (G[1, 1] * h[2] - h[1] * G[2, 1]) - G[0, 1] * (G[1, 0] * h[2] - h[1] * G[2, 0])
                           + h[0] * (G[1, 0] * G[2, 1] - G[1, 1] * G[2, 0])) / det
        if not ok:
            continue
        lam[0], lam[1], lam[2], lam[3] = 1.0 - mu0 - mu1 - mu2, mu0, mu1, mu2
        if m < 4:
            lam[3] = 0.0
        if m < 3:
            lam[2] = 0.0
            lam[0] = 1.0 - mu0
        if m < 2:
            lam[0] = 1.0
        neg = False
        for i in range(m):
            if lam[i] < -1e-12:
                neg = True
        if neg:
            continue
        px = py = pz = 0.0
        for i in range(m):
            px += lam[i] * simplex[idx[i], 0]
            py += lam[i] * simplex[idx[i], 1]
            pz += lam[i] * simplex[idx[i], 2]
        d = px * px + py * py + pz * pz
        if d < best:
            best, best_mask = d, mask
            v[0], v[1], v[2] = px, py, pz
    if best_mask == 0:
        return 0
    m = 0
    for i in range(n):  # keep the face's points, in order
        if best_mask & (1 << i):
            for r in range(3):
                simplex[m, r] = simplex[i, r]
            m += 1
    return m
