"""Collision proofs: a fast test that proves configurations *not* free without asking Drake.

The certificates (``pc_drake.scene.certify``) prove configurations free; what they leave goes to
Drake, and on a colliding path most of those Drake checks only confirm a collision. A point of the
robot's collision geometry (as Drake sees it) that lies closer to an environment shape than the
checker's padding for that pair is such a proof: the geometries are then closer than the padding
too, so Drake's verdict is "not free". The points (``witness_points``, in each body's frame):

- a mesh or convex shape: the vertices of its convex hull (Drake's own ``GetConvexHull``, which
  Drake's distance queries use for a mesh) and points of a grid inside that hull;
- a box, sphere, cylinder, capsule or ellipsoid: points of a grid over it (corners, faces and
  inside), and for the round ones points on their surface along their axes.

Against the environment, only shapes with an exact signed distance are used (box, sphere,
cylinder, capsule, half space): a polytope's face-plane distance is a lower bound, no proof. Between
two robot bodies that the checker tests, a point of one inside a shape of the other (a mesh: inside
Drake's convex hull, which its distance queries use; a box, sphere, cylinder or capsule: its exact
signed distance) proves contact. Pairs the checker filters are skipped. A proof needs the distance
below the padding by ``PROOF_TOLERANCE`` (floating point). Drake's own distances are not exact (its
box distances in particular), so on the boundary itself a proof can be the stricter verdict: seen once,
an arm4 configuration that Drake put 7e-11 m beyond the padding. ``tests/test_collision_proof.py``
checks every proof against Drake on thousands of configurations per scene, grazing ones included.

Its numba kernels release the GIL (``pc_drake.scene.jit``: the planner's workers run them side by side).
"""

from __future__ import annotations

import numpy as np

from pc_drake.scene.certify import _fk, _njit, _shape_distance
from pc_drake.scene.hulls import hull_planes, hull_triangles
from pc_drake.scene.spheres import ENV_HALFSPACE, ENV_POLYTOPE, UnsupportedShape, shape_primitive, shape_spheres

__all__ = ["witness_points", "CollisionProver", "PROOF_TOLERANCE"]

PROOF_TOLERANCE = 1e-5
"""A proof needs a witness point this much (m) closer than the padding (well above the tolerance of
Drake's distance queries)."""
MAX_POINTS_PER_SHAPE = 96
"""A shape with more witness points keeps this many of them, spread out (farthest-point order)."""
GRID_SPACING = 0.03
"""Spacing (m) of the grid of witness points inside a shape (below ``GRID_PER_AXIS`` points per axis)."""
GRID_PER_AXIS = 8


def _spread(points: np.ndarray, count: int) -> np.ndarray:
    """``count`` of ``points`` far apart from each other (farthest-point order from the first)."""
    if len(points) <= count:
        return points
    keep = [0]
    dist = np.linalg.norm(points - points[0], axis=1)
    for _ in range(count - 1):
        keep.append(int(np.argmax(dist)))
        dist = np.minimum(dist, np.linalg.norm(points - points[keep[-1]], axis=1))
    return points[keep]


def _grid(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Points of a grid over the box ``lo..hi``, about ``GRID_SPACING`` apart (at most
    ``GRID_PER_AXIS`` per axis, the box's faces included)."""
    n = np.clip(np.ceil((hi - lo) / GRID_SPACING).astype(int) + 1, 2, GRID_PER_AXIS)
    axes = [np.linspace(a, b, k) for a, b, k in zip(lo, hi, n)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)


def witness_points(shape) -> np.ndarray:
    """Points ``(P, 3)`` of ``shape``'s solid in its own frame (none for a shape not handled): its
    vertices or points on its surface, and points of a grid inside it (a thin obstacle through the
    middle of a link holds no vertex), at most ``MAX_POINTS_PER_SHAPE``, spread out."""
    from pydrake.geometry import Box, Capsule, Convex, Cylinder, Ellipsoid, Mesh, Sphere

    axes = np.vstack([np.eye(3), -np.eye(3)])
    if isinstance(shape, (Mesh, Convex)):
        verts, tris = hull_triangles(shape)  # Drake's hull, which its distance queries use
        planes = hull_planes(verts, tris)
        grid = _grid(verts.min(0), verts.max(0))
        inside = grid[(grid @ planes[:, :3].T - planes[:, 3]).max(1) <= -1e-9]
        return _spread(np.vstack([verts, inside]), MAX_POINTS_PER_SHAPE)
    if isinstance(shape, Box):
        half = 0.5 * np.array([shape.width(), shape.depth(), shape.height()])
        return _spread(_grid(-half, half), MAX_POINTS_PER_SHAPE)  # corners first: the spread starts there
    if isinstance(shape, (Sphere, Ellipsoid)):
        radii = (np.full(3, shape.radius()) if isinstance(shape, Sphere)
                 else np.array([shape.a(), shape.b(), shape.c()]))
        grid = _grid(-radii, radii)
        inside = grid[np.sum((grid / radii) ** 2, 1) <= 1 - 1e-9]
        return _spread(np.vstack([axes * radii, np.zeros((1, 3)), inside]), MAX_POINTS_PER_SHAPE)
    if isinstance(shape, (Cylinder, Capsule)):
        r, h = shape.radius(), shape.length() / 2
        ring = np.array([[np.cos(a), np.sin(a), 0.0] for a in np.linspace(0, 2 * np.pi, 8, endpoint=False)]) * r
        ends = [ring + [0.0, 0.0, z] for z in (-h, h)]  # on both shapes' surfaces
        tips = np.array([[0.0, 0.0, -h - r], [0.0, 0.0, h + r]]) if isinstance(shape, Capsule) else np.zeros((0, 3))
        grid = _grid(np.array([-r, -r, -h]), np.array([r, r, h]))
        inside = grid[np.hypot(grid[:, 0], grid[:, 1]) <= r * (1 - 1e-9)]
        return _spread(np.vstack(ends + [tips, np.array([[0.0, 0.0, -h], [0.0, 0.0, h]]), inside]),
                       MAX_POINTS_PER_SHAPE)
    return np.zeros((0, 3))


def _shape_in_body(shape, X: np.ndarray):
    """A robot shape at pose ``X`` (4x4) in its body's frame as a primitive: (kind, rotation,
    translation, parameters, face planes in the body frame); None for a shape without an exact
    inside test (an ellipsoid; a half space, which no certified robot carries)."""
    R, t = X[:3, :3], X[:3, 3]
    try:
        kind, params, planes = shape_primitive(shape, R, t)
    except UnsupportedShape:
        return None
    return None if kind == ENV_HALFSPACE else (kind, R, t, params, planes)


@_njit
def _inside_distance(p, k, kind, rot, trans, params, face_start, faces, pad, tol):
    """Whether point ``p`` (in the frame of shape ``k``'s body) proves contact with shape ``k`` at
    padding ``pad``: an exact signed distance below it, or for a polytope strictly inside."""
    if kind[k] == ENV_POLYTOPE:  # strictly inside every face plane (the first plane that fails ends it)
        limit = min(pad, 0.0) - tol
        for f in range(face_start[k], face_start[k + 1]):
            if faces[f, 0] * p[0] + faces[f, 1] * p[1] + faces[f, 2] * p[2] - faces[f, 3] >= limit:
                return False
        return True
    return _shape_distance(p, k, kind, rot, trans, params) < pad - tol


@_njit
def _world(pose, x, out):
    """``out`` = the point ``x`` of a body at world ``pose`` (4x4)."""
    for r in range(3):
        out[r] = pose[r, 0] * x[0] + pose[r, 1] * x[1] + pose[r, 2] * x[2] + pose[r, 3]


@_njit
def _env_proof(poses, centre, pts, body_first, body_count, body_radius, env_kind, env_rot, env_trans, env_params,
               env_pad, env_active, tol, p):
    """Some witness point closer to an environment shape (exact distance) than the pair's padding?"""
    for b in range(poses.shape[0]):
        if body_count[b] == 0:
            continue
        for k in range(env_kind.shape[0]):
            if not env_active[b, k] or env_kind[k] == ENV_POLYTOPE:
                continue
            if _shape_distance(centre[b], k, env_kind, env_rot, env_trans, env_params) - body_radius[b] >= env_pad[b, k] - tol:
                continue  # every point of the body is at least that far (the distance is exact)
            for s in range(body_first[b], body_first[b] + body_count[b]):
                _world(poses[b], pts[s], p)
                if _shape_distance(p, k, env_kind, env_rot, env_trans, env_params) < env_pad[b, k] - tol:
                    return True
    return False


@_njit
def _self_proof(poses, centre, cover, pts, body_first, body_count, body_radius, own_kind, own_rot, own_trans,
                own_params, own_face_start, own_faces, own_first, own_count, own_ball, cover_radius, pair_a, pair_b,
                pair_pad, tol, p, local):
    """Some witness point of one body of a tested pair inside a shape of the other?"""
    for j in range(pair_a.shape[0]):
        for side in range(2):
            a = pair_a[j] if side == 0 else pair_b[j]
            c = pair_b[j] if side == 0 else pair_a[j]
            if body_count[a] == 0 or own_count[c] == 0:
                continue
            dx, dy, dz = centre[a, 0] - cover[c, 0], centre[a, 1] - cover[c, 1], centre[a, 2] - cover[c, 2]
            if np.sqrt(dx * dx + dy * dy + dz * dz) - body_radius[a] - cover_radius[c] >= pair_pad[j] - tol:
                continue
            for s in range(body_first[a], body_first[a] + body_count[a]):
                _world(poses[a], pts[s], p)
                dx, dy, dz = p[0] - cover[c, 0], p[1] - cover[c, 1], p[2] - cover[c, 2]
                if dx * dx + dy * dy + dz * dz >= (cover_radius[c] + pair_pad[j]) ** 2:
                    continue  # outside body c's bounding ball: inside none of its shapes
                for r in range(3):  # into body c's frame: R^T (p - t)
                    local[r] = (poses[c, 0, r] * (p[0] - poses[c, 0, 3]) + poses[c, 1, r] * (p[1] - poses[c, 1, 3])
                                + poses[c, 2, r] * (p[2] - poses[c, 2, 3]))
                for k in range(own_first[c], own_first[c] + own_count[c]):
                    dx, dy, dz = local[0] - own_ball[k, 0], local[1] - own_ball[k, 1], local[2] - own_ball[k, 2]
                    if dx * dx + dy * dy + dz * dz >= (own_ball[k, 3] + pair_pad[j]) ** 2:
                        continue  # outside the shape's bounding ball (padded): no proof there
                    if _inside_distance(local, k, own_kind, own_rot, own_trans, own_params, own_face_start,
                                        own_faces, pair_pad[j], tol):
                        return True
    return False


@_njit
def _prove(q, kinds, parents, q_index, X_PF, X_MC, axes, X_root, pts, body_first, body_count, body_center,
           body_radius, env_kind, env_rot, env_trans, env_params, env_pad, env_active, tol,
           own_kind, own_rot, own_trans, own_params, own_face_start, own_faces, own_first, own_count, own_ball,
           cover_center, cover_radius, pair_a, pair_b, pair_pad):
    """Per configuration: does some witness point lie closer to an environment shape than the pair's
    padding (minus ``tol``), or inside a shape of another robot body it is tested against? A body
    whose points all lie farther (bounding spheres) is skipped."""
    n = q.shape[0]
    nb = kinds.shape[0]
    out = np.zeros(n, dtype=np.bool_)
    poses = np.empty((nb, 4, 4))
    centre = np.empty((nb, 3))  # each body's witness points' bounding centre, in the world
    cover = np.empty((nb, 3))  # each body's shapes' bounding centre, in the world
    p = np.empty(3)
    local = np.empty(3)
    for i in range(n):
        _fk(q[i], kinds, parents, q_index, X_PF, X_MC, axes, X_root, poses)
        for b in range(nb):
            _world(poses[b], body_center[b], centre[b])
            _world(poses[b], cover_center[b], cover[b])
        out[i] = (_env_proof(poses, centre, pts, body_first, body_count, body_radius, env_kind, env_rot, env_trans,
                             env_params, env_pad, env_active, tol, p)
                  or _self_proof(poses, centre, cover, pts, body_first, body_count, body_radius, own_kind, own_rot,
                                 own_trans, own_params, own_face_start, own_faces, own_first, own_count, own_ball,
                                 cover_radius, pair_a, pair_b, pair_pad, tol, p, local))
    return out


class CollisionProver:
    """The collision proofs of one scene, from a ``Certifier``'s kinematics, environment and pairs."""

    def __init__(self, scene, certifier):
        from pydrake.geometry import Role

        plant = scene.plant
        inspector = scene.diagram.scene_graph().model_inspector()
        names = certifier.kinematics_body_names
        pts, counts = [], []
        for name in names:
            frame = plant.GetBodyFrameIdIfExists(plant.GetBodyByName(name, scene.robot_instance).index())
            mine = []
            for g in ([] if frame is None else inspector.GetGeometries(frame, Role.kProximity)):
                X = inspector.GetPoseInFrame(g).GetAsMatrix4()
                w = witness_points(inspector.GetShape(g))
                mine.append(w @ X[:3, :3].T + X[:3, 3])
            mine = np.concatenate(mine) if mine else np.zeros((0, 3))
            pts.append(mine)
            counts.append(len(mine))
        self.points = np.concatenate(pts) if pts else np.zeros((0, 3))
        self.body_count = np.asarray(counts, dtype=np.int64)
        self.body_first = np.concatenate([[0], np.cumsum(self.body_count)[:-1]]).astype(np.int64)
        self.body_center = np.zeros((len(names), 3))
        self.body_radius = np.zeros(len(names))
        for b, own in enumerate(pts):
            if len(own):
                c = 0.5 * (own.min(0) + own.max(0))
                self.body_center[b], self.body_radius[b] = c, float(np.linalg.norm(own - c, axis=1).max())
        self._kinematics, self._env = certifier.kinematics, certifier.env
        self._pad, self._active = certifier.env_pad, certifier.env_active
        # each body's own shapes, for the robot-robot proofs (in the body's frame)
        shapes, first, count = [], [], []
        for name in names:
            frame = plant.GetBodyFrameIdIfExists(plant.GetBodyByName(name, scene.robot_instance).index())
            first.append(len(shapes))
            for g in ([] if frame is None else inspector.GetGeometries(frame, Role.kProximity)):
                shape, X = inspector.GetShape(g), inspector.GetPoseInFrame(g).GetAsMatrix4()
                own = _shape_in_body(shape, X)
                if own is not None:
                    c, r = shape_spheres(shape)  # they contain the shape
                    shapes.append((*own, (c @ X[:3, :3].T + X[:3, 3], r)))
            count.append(len(shapes) - first[-1])
        balls = []  # a ball about each shape (centre, radius in the body frame), from its cover's spheres
        for x in shapes:
            c, r = x[5]
            mid = 0.5 * (c.min(0) + c.max(0))
            balls.append([*mid, float((np.linalg.norm(c - mid, axis=1) + r).max())])
        starts = np.cumsum([0] + [len(x[4]) if x[0] == ENV_POLYTOPE else 0 for x in shapes])
        planes = [x[4] for x in shapes if x[0] == ENV_POLYTOPE]
        self._own = (np.array([x[0] for x in shapes], dtype=np.int64), np.array([x[1] for x in shapes]).reshape(-1, 3, 3),
                     np.array([x[2] for x in shapes]).reshape(-1, 3), np.array([x[3] for x in shapes]).reshape(-1, 3),
                     starts.astype(np.int64), np.concatenate(planes) if planes else np.zeros((0, 4)),
                     np.asarray(first, dtype=np.int64), np.asarray(count, dtype=np.int64),
                     np.asarray(balls, dtype=float).reshape(-1, 4))
        self._cover = (certifier.body_center, np.maximum(certifier.body_radius, 0.0))
        self._pairs = (certifier.pair_a, certifier.pair_b, certifier.pair_pad)

    @property
    def num_points(self) -> int:
        return len(self.points)

    def proves_collision(self, q) -> np.ndarray:
        """``(B, dof)`` joint positions -> ``(B,)`` bool: proved not free (False: not proved, ask Drake)."""
        q = np.atleast_2d(np.asarray(q, float))
        if len(q) == 0 or self.num_points == 0:
            return np.zeros(len(q), dtype=bool)
        e = self._env
        return _prove(q, *self._kinematics, self.points, self.body_first, self.body_count, self.body_center,
                      self.body_radius, e.kind, e.rotation, e.translation, e.params, self._pad, self._active,
                      PROOF_TOLERANCE, *self._own, *self._cover, *self._pairs)
