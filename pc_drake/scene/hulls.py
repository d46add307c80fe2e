"""Drake's convex hull of a mesh shape as triangles (what Drake's distance queries use)."""

from __future__ import annotations

import numpy as np

__all__ = ["hull_triangles"]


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
