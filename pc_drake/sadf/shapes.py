"""Surface point clouds of the robot's links (and of random primitives), sampled with trimesh.

A link's shape is the union of its proximity geometries in its body frame (meshes as Drake's
own convex hull, which is what Drake's distance queries use). The dense cloud has 1,024
surface points; the sparse cloud is 32 of them chosen by farthest-point sampling.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from pc_drake.errors import ConfigurationError, SceneError
from pc_drake.scene.hulls import hull_triangles

if TYPE_CHECKING:
    from pc_drake.scene.scene import Scene

__all__ = ["LinkShape", "shape_mesh", "body_mesh", "link_shapes", "sample_cloud", "farthest_points",
           "random_primitive"]


@dataclass
class LinkShape:
    name: str
    """Body name."""
    dense: np.ndarray
    """``(1024, 3)`` surface points in the body frame (m)."""
    sparse: np.ndarray
    """``(32, 3)`` farthest-point subset of ``dense``."""


def shape_mesh(shape):
    """A Drake shape as a trimesh mesh in the shape's own frame."""
    import trimesh
    from pydrake.geometry import Box, Capsule, Convex, Cylinder, Ellipsoid, Mesh, Sphere

    if isinstance(shape, Box):
        return trimesh.creation.box(extents=[shape.width(), shape.depth(), shape.height()])
    if isinstance(shape, Sphere):
        return trimesh.creation.icosphere(subdivisions=3, radius=shape.radius())
    if isinstance(shape, Cylinder):
        return trimesh.creation.cylinder(radius=shape.radius(), height=shape.length(), sections=32)
    if isinstance(shape, Capsule):
        return trimesh.creation.capsule(height=shape.length(), radius=shape.radius(), count=[16, 16])
    if isinstance(shape, Ellipsoid):
        m = trimesh.creation.icosphere(subdivisions=3, radius=1.0)
        m.apply_scale([shape.a(), shape.b(), shape.c()])
        return m
    if isinstance(shape, (Mesh, Convex)):

        verts, tris = hull_triangles(shape)
        return trimesh.Trimesh(verts, tris, process=True)
    raise SceneError(f"unsupported shape {type(shape).__name__} for point sampling")


def body_mesh(scene: Scene, body):
    """The union of a body's proximity geometries in its body frame, or None if it has none."""
    import trimesh
    from pydrake.geometry import Role

    plant = scene.plant
    inspector = scene.diagram.scene_graph().model_inspector()
    frame_id = plant.GetBodyFrameIdIfExists(body.index())
    if frame_id is None:
        return None
    parts = []
    for gid in inspector.GetGeometries(frame_id, Role.kProximity):
        mesh = shape_mesh(inspector.GetShape(gid))
        mesh.apply_transform(inspector.GetPoseInFrame(gid).GetAsMatrix4())
        parts.append(mesh)
    return trimesh.util.concatenate(parts) if parts else None


def sample_cloud(mesh, n: int, seed: int = 0) -> np.ndarray:
    """``n`` points uniform on the surface of ``mesh``."""
    import trimesh

    if mesh is None or len(mesh.faces) == 0 or mesh.area <= 1e-12:
        raise ConfigurationError("cannot sample points on an empty or degenerate surface")
    points, _ = trimesh.sample.sample_surface(mesh, int(n), seed=seed)
    return np.asarray(points, dtype=float)


def farthest_points(points: np.ndarray, k: int, seed: int = 0) -> np.ndarray:
    """Indices of ``k`` farthest-point samples of ``points (N, 3)``."""
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3 or len(points) == 0:
        raise ConfigurationError(f"point cloud must be (N, 3) with N > 0, got shape {points.shape}")
    if k > len(points):
        raise ConfigurationError(f"cannot pick {k} points from a cloud of {len(points)}")
    rng = np.random.default_rng(seed)
    chosen = [int(rng.integers(len(points)))]
    dist = np.linalg.norm(points - points[chosen[0]], axis=1)
    for _ in range(k - 1):
        nxt = int(np.argmax(dist))
        chosen.append(nxt)
        dist = np.minimum(dist, np.linalg.norm(points - points[nxt], axis=1))
    return np.asarray(chosen)


def link_shapes(scene: Scene, *, dense: int = 1024, sparse: int = 32, seed: int = 0) -> list[LinkShape]:
    """Clouds of every moving robot link that has collision geometry, in torch-FK body order."""
    plant = scene.plant
    static = {int(b.index()) for b in plant.GetBodiesWeldedTo(plant.world_body())}
    names = scene.torch_kinematics().body_names
    out = []
    for name in names:
        body = plant.GetBodyByName(name, scene.robot_instance)
        if int(body.index()) in static:
            continue
        mesh = body_mesh(scene, body)
        if mesh is None:
            continue
        cloud = sample_cloud(mesh, dense, seed)
        out.append(LinkShape(name, cloud, cloud[farthest_points(cloud, sparse, seed)]))
    if not out:
        raise SceneError(f"scene {scene.name!r}: the robot has no moving link with collision geometry")
    return out


def random_primitive(rng: np.random.Generator):
    """A random box, capsule, cylinder or sphere (2-40 cm) at a random pose: encoder training shapes."""
    import trimesh

    kind = rng.integers(4)
    a, b, c = rng.uniform(0.02, 0.4, 3)
    if kind == 0:
        m = trimesh.creation.box(extents=[a, b, c])
    elif kind == 1:
        m = trimesh.creation.capsule(height=a, radius=0.25 * b, count=[12, 12])
    elif kind == 2:
        m = trimesh.creation.cylinder(radius=0.25 * b, height=a, sections=24)
    else:
        m = trimesh.creation.icosphere(subdivisions=2, radius=0.5 * a)
    m.apply_transform(trimesh.transformations.random_rotation_matrix(rng.random(3)))
    m.apply_translation(rng.uniform(-0.1, 0.1, 3))
    return m
