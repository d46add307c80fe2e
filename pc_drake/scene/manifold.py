"""Planning on a constraint manifold: a point robot that should stay on a closed surface mesh.

The paper's CMP speed model (after Ni & Qureshi's physics-informed constrained planning):

    D_M(c) = min(D(c), d_max),    S*(c) = exp(-D_M(c)^2 / (beta d_max^2))

with D the distance from the robot (its body origin) to the surface. Speed is 1 on the
surface and exp(-1/beta) from d_max on, so the time field's shortest paths hug the surface:
they approximate its geodesics. Nothing is an obstacle: the surface is drawn, not collided.

D is the distance to the mesh itself, not to its convex hull (which a Drake query would use):
a KD-tree over 100,000 points sampled on the surface finds the 4 nearest (searched up to
1.2 d_max, beyond which the speed is constant), and D is the exact distance to the triangles they
lie on. ``exact_distance`` (every triangle, brute force) is the slow reference that
``tests/test_manifold.py`` compares it with. ``bunny_mesh`` builds the bunny-like test surface
(see its docs): trimesh ships no bunny and nothing can be downloaded here.
"""

from __future__ import annotations

import numpy as np
from pc_drake.errors import SceneError

__all__ = ["manifold_speed", "ManifoldSurface", "bunny_mesh", "sample_surface", "BUNNY_PARTS"]


def manifold_speed(distance, d_max: float, beta: float):
    """S* = exp(-min(|D|, d_max)^2 / (beta d_max^2)) (numpy)."""
    d = np.minimum(np.abs(np.asarray(distance, dtype=float)), d_max)
    return np.exp(-(d * d) / (beta * d_max * d_max))


# (centre, semi-axes) of the ellipsoids whose union the bunny follows, in metres
BUNNY_PARTS = [
    ((0.00, 0.00, 0.00), (0.26, 0.19, 0.17)),    # body
    ((0.21, 0.00, 0.13), (0.12, 0.11, 0.11)),    # head
    ((0.19, 0.05, 0.30), (0.035, 0.025, 0.14)),  # left ear
    ((0.19, -0.05, 0.30), (0.035, 0.025, 0.14)),  # right ear
    ((-0.27, 0.00, 0.05), (0.06, 0.06, 0.06)),   # tail
    ((0.13, 0.09, -0.14), (0.09, 0.05, 0.05)),   # front feet
    ((0.13, -0.09, -0.14), (0.09, 0.05, 0.05)),
    ((-0.12, 0.12, -0.12), (0.13, 0.06, 0.07)),  # haunches
    ((-0.12, -0.12, -0.12), (0.13, 0.06, 0.07)),
]


def _ray_exit(direction: np.ndarray, centre: np.ndarray, axes: np.ndarray) -> np.ndarray:
    """Farthest intersection distance of rays from the origin along ``direction (N, 3)`` with an
    ellipsoid (0 where the ray misses it)."""
    d = direction / axes
    o = -centre / axes
    a = (d * d).sum(1)
    b = 2 * (d @ o)
    c = o @ o - 1.0
    disc = b * b - 4 * a * c
    t = (-b + np.sqrt(np.maximum(disc, 0.0))) / (2 * a)
    return np.where((disc >= 0) & (t > 0), t, 0.0)


def _sample_surface(mesh, n: int, seed: int):
    """``n`` points uniformly on the surface (area-weighted), deterministic for a seed."""
    rng = np.random.default_rng(seed)
    tri = np.asarray(mesh.triangles)
    area = np.asarray(mesh.area_faces)
    face = rng.choice(len(tri), size=n, p=area / area.sum())
    r1, r2 = rng.random((2, n))
    s1 = np.sqrt(r1)
    a, b, c = tri[face, 0], tri[face, 1], tri[face, 2]
    pts = (1 - s1)[:, None] * a + (s1 * (1 - r2))[:, None] * b + (s1 * r2)[:, None] * c
    return pts, face


def sample_surface(mesh, n: int, seed: int = 0) -> np.ndarray:
    """``n`` points ``(n, 3)`` uniformly on a mesh's surface."""
    return _sample_surface(mesh, n, seed)[0]


def bunny_mesh(subdivisions: int = 5, smoothing: int = 8):
    """A closed, watertight, genus-0 bunny-like surface.

    Built by moving each vertex of an icosphere (``subdivisions``: 5 gives 10,242 vertices)
    along its ray from the origin to the farthest point where that ray leaves the union of
    ``BUNNY_PARTS`` (a star-shaped hull of body, head, ears, tail and feet), then a few
    Taubin smoothing passes (which keep the volume) to round the seams between parts.
    Deterministic: the same mesh every time.
    """
    import trimesh

    sphere = trimesh.creation.icosphere(subdivisions=subdivisions, radius=1.0)
    u = np.asarray(sphere.vertices)
    r = np.zeros(len(u))
    for centre, axes in BUNNY_PARTS:
        r = np.maximum(r, _ray_exit(u, np.asarray(centre), np.asarray(axes)))
    mesh = trimesh.Trimesh(u * r[:, None], sphere.faces, process=False)
    if smoothing:
        trimesh.smoothing.filter_taubin(mesh, iterations=smoothing)
    return mesh


class ManifoldSurface:
    """Exact point-to-surface distances and the CMP speed of one mesh."""

    def __init__(self, mesh, d_max: float, beta: float, *, samples: int = 100_000, seed: int = 0):
        from scipy.spatial import cKDTree

        self.mesh = mesh
        self.d_max, self.beta = float(d_max), float(beta)
        points, self._face_of = _sample_surface(mesh, samples, seed)
        self._tree = cKDTree(points)
        self._triangles = np.asarray(mesh.triangles)

    @classmethod
    def load(cls, path, d_max: float, beta: float) -> "ManifoldSurface":
        import trimesh


        try:
            mesh = trimesh.load(str(path), force="mesh")
        except Exception as exc:  # noqa: BLE001 - any reader error is a bad file
            raise SceneError(f"cannot read the manifold mesh {path}: {exc}") from None
        if len(mesh.faces) == 0:
            raise SceneError(f"the manifold mesh {path} has no triangles")
        return cls(mesh, d_max, beta)

    def distance(self, points: np.ndarray) -> np.ndarray:
        """Unsigned distance ``(N,)`` from points ``(N, 3)`` to the surface: the exact distance to the
        triangles under the 4 nearest surface samples (KD-tree), below 1.2 d_max; reported as
        1.2 d_max beyond (the same speed there)."""
        from trimesh.triangles import closest_point

        p = np.atleast_2d(np.asarray(points, dtype=float))
        bound = 1.2 * self.d_max
        k = 4
        dist, idx = self._tree.query(p, k=k, distance_upper_bound=bound)
        out = np.full(len(p), bound)
        rows, cols = np.nonzero(np.isfinite(dist))
        if len(rows):  # exact distance to the triangles the k nearest samples lie on
            tri = self._triangles[self._face_of[idx[rows, cols]]]
            near = closest_point(tri, p[rows])
            d = np.linalg.norm(near - p[rows], axis=1)
            np.minimum.at(out, rows, d)
        return np.minimum(out, bound)  # nothing within the bound -> the bound (same speed beyond d_max)

    def exact_distance(self, points: np.ndarray) -> np.ndarray:
        """The slow reference: the exact distance to every triangle of the mesh, brute force."""
        from trimesh.triangles import closest_point

        p = np.atleast_2d(np.asarray(points, dtype=float))
        tri = self._triangles
        out = np.empty(len(p))
        for i, x in enumerate(p):
            out[i] = np.linalg.norm(closest_point(tri, np.repeat(x[None], len(tri), 0)) - x, axis=1).min()
        return out

    def speed(self, points: np.ndarray) -> np.ndarray:
        return manifold_speed(self.distance(points), self.d_max, self.beta)

    def speed_range(self) -> tuple[float, float]:
        """(slowest, fastest) speed of the model: exp(-1/beta) from d_max on, 1 on the surface."""
        return float(np.exp(-1.0 / self.beta)), 1.0

    def geodesic_upper_bound(self, a: np.ndarray, b: np.ndarray) -> float:
        """Shortest path between the vertices nearest to ``a`` and ``b`` along the mesh's edges
        (Dijkstra): an upper bound of the geodesic distance (edge paths zig-zag: typically a few
        percent longer on a fine mesh), plus the two offsets to those vertices."""
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import dijkstra

        if not hasattr(self, "_graph"):
            edges = self.mesh.edges_unique
            w = self.mesh.edges_unique_length
            n = len(self.mesh.vertices)
            self._graph = coo_matrix((np.r_[w, w], (np.r_[edges[:, 0], edges[:, 1]], np.r_[edges[:, 1], edges[:, 0]])),
                                     shape=(n, n)).tocsr()
        v = np.asarray(self.mesh.vertices)
        ia, ib = int(np.argmin(((v - a) ** 2).sum(1))), int(np.argmin(((v - b) ** 2).sum(1)))
        d = dijkstra(self._graph, indices=ia)[ib]
        return float(d + np.linalg.norm(v[ia] - a) + np.linalg.norm(v[ib] - b))
