"""The scene's collision geometry in python-fcl, for the collision-checking time table.

Every proximity geometry of the plant becomes an FCL object: boxes, spheres, cylinders and
capsules natively; meshes as the triangles of their convex hull (what Drake's distance
queries use for meshes, so the two libraries see the same shapes). Robot objects are posed
from Drake's forward kinematics per configuration; the environment objects are fixed. Only
robot-environment pairs are queried (no self-collision), with no padding.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from pc_drake.errors import PcDrakeError
from pc_drake.scene.geometry import default_query_object, environment_geometry_ids
from pc_drake.scene.hulls import hull_triangles

if TYPE_CHECKING:
    from pc_drake.scene.scene import Scene

__all__ = ["FclScene"]


def _fcl_geometry(shape):
    import fcl
    from pydrake.geometry import Box, Capsule, Convex, Cylinder, Mesh, Sphere

    if isinstance(shape, Box):
        return fcl.Box(shape.width(), shape.depth(), shape.height())
    if isinstance(shape, Sphere):
        return fcl.Sphere(shape.radius())
    if isinstance(shape, Cylinder):
        return fcl.Cylinder(shape.radius(), shape.length())
    if isinstance(shape, Capsule):
        return fcl.Capsule(shape.radius(), shape.length())
    if isinstance(shape, (Mesh, Convex)):

        verts, tris = hull_triangles(shape)  # Drake's own hull (scaled), so both libraries see one shape
        model = fcl.BVHModel()
        model.beginModel(len(verts), len(tris))
        model.addSubModel(verts, tris)
        model.endModel()
        return model
    raise PcDrakeError(f"python-fcl: unsupported shape {type(shape).__name__}")


def _transform(X):
    import fcl

    return fcl.Transform(np.asarray(X.rotation().matrix()), np.asarray(X.translation()))


class FclScene:
    def __init__(self, scene: Scene):
        import fcl
        from pydrake.geometry import Role

        self.scene = scene
        plant = scene.plant
        inspector = scene.diagram.scene_graph().model_inspector()
        self.ctx = plant.CreateDefaultContext()
        # robot bodies welded to the world (a base) do not move: Drake filters them against the
        # environment, so they are left out here too
        static = set(int(b.index()) for b in plant.GetBodiesWeldedTo(plant.world_body()))
        self.robot: list[tuple] = []  # (body, X_BG, CollisionObject)
        for index in plant.GetBodyIndices(scene.robot_instance):
            frame_id = plant.GetBodyFrameIdIfExists(index)
            if frame_id is None or int(index) in static:
                continue
            for gid in inspector.GetGeometries(frame_id, Role.kProximity):
                geom = _fcl_geometry(inspector.GetShape(gid))
                self.robot.append((plant.get_body(index), inspector.GetPoseInFrame(gid),
                                   fcl.CollisionObject(geom, fcl.Transform())))
        query = default_query_object(scene)
        env = [fcl.CollisionObject(_fcl_geometry(inspector.GetShape(gid)), _transform(query.GetPoseInWorld(gid)))
               for gid in environment_geometry_ids(scene)]
        if not self.robot or not env:
            raise PcDrakeError("python-fcl: the scene needs robot and environment geometry")
        self.env = fcl.DynamicAABBTreeCollisionManager()
        self.env.registerObjects(env)
        self.env.setup()
        self.robot_manager = fcl.DynamicAABBTreeCollisionManager()
        self.robot_manager.registerObjects([o for _, _, o in self.robot])
        self.robot_manager.setup()

    def _pose(self, q) -> None:
        plant = self.scene.plant
        plant.SetPositions(self.ctx, np.asarray(q, dtype=float))
        for body, X_BG, obj in self.robot:
            obj.setTransform(_transform(plant.EvalBodyPoseInWorld(self.ctx, body) @ X_BG))
        self.robot_manager.update()

    def collides(self, q) -> bool:
        """Whether the robot at ``q`` touches the environment (no padding)."""
        import fcl

        self._pose(q)
        data = fcl.CollisionData()
        self.robot_manager.collide(self.env, data, fcl.defaultCollisionCallback)
        return bool(data.result.is_collision)

    def env_distance(self, q) -> float:
        """Minimum robot-environment distance at ``q`` (m; <= 0 when touching)."""
        import fcl

        self._pose(q)
        data = fcl.DistanceData()
        self.robot_manager.distance(self.env, data, fcl.defaultDistanceCallback)
        return float(data.result.min_distance)
