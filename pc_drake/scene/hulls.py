"""Drake's convex hull of a mesh shape as triangles (what Drake's distance queries use)."""

from __future__ import annotations

import numpy as np

__all__ = ["hull_triangles", "hull_planes"]


def hull_triangles(shape) -> tuple[np.ndarray, np.ndarray]:
    """``(vertices (V, 3), triangles (F, 3) int)`` of ``shape.GetConvexHull()`` (Mesh or Convex, scaled)."""
    hull = shape.GetConvexHull()
    verts = np.array([hull.vertex(i) for i in range(hull.num_vertices())], dtype=float)
    tris = []
    for f in range(hull.num_faces()):
        poly = hull.element(f)
        ids = [poly.vertex(j) for j in range(poly.num_vertices())]
        tris.extend([ids[0], ids[j], ids[j + 1]] for j in range(1, len(ids) - 1))  # fan
    return verts, np.asarray(tris, dtype=np.int32)


def hull_planes(vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Face planes ``(F, 4)`` of a convex hull (its ``vertices`` and ``triangles``): unit outward normal
    n and offset d, the hull lying where n.p <= d for every face."""
    w = np.asarray(vertices, float)
    n = np.cross(w[triangles[:, 1]] - w[triangles[:, 0]], w[triangles[:, 2]] - w[triangles[:, 0]])
    norm = np.linalg.norm(n, axis=1)
    keep = norm > 1e-12
    n = n[keep] / norm[keep, None]
    d = np.einsum("fi,fi->f", n, w[triangles[keep, 0]])
    flip = n @ w.mean(0) > d  # outward normals: the centroid lies inside every face plane
    n[flip], d[flip] = -n[flip], -d[flip]
    return np.column_stack([n, d])
