"""The FE coupling surface as the mappings see it: triangles (3 or 6 nodes), closest-point projection onto
them, and the surface shape functions."""
from __future__ import annotations

import numpy as np

from cosim_common.fe_numbering import FACE_EDGES

from .geometry import closest_on_triangles


class MappingError(ValueError):
    """A DEM point that cannot be placed on the FE surface; the message is one line for the user."""


def triangle_shape_functions(bary: np.ndarray, n_nodes: int) -> np.ndarray:
    """Values (n, 3|6) of the 3-node or 6-node triangle shape functions in the FE's face node order (corners,
    then the mid-nodes of fe_numbering.FACE_EDGES)."""
    if n_nodes == 3:
        return bary.copy()
    return np.column_stack([bary * (2 * bary - 1), 4 * bary[:, FACE_EDGES[:, 0]] * bary[:, FACE_EDGES[:, 1]]])


class FeSurface:
    """Triangles of the FE coupling surface with an exact closest-point search.

    Candidates come from a k-d tree of triangle centroids; a triangle can be nearer than the best one found
    only if its centroid is within (best distance + its circumradius bound), so a second ball query makes the
    search exact for any triangle sizes (non-matching meshes, long thin triangles).
    """

    def __init__(self, coords: np.ndarray, triangles: np.ndarray):
        self.coords = np.asarray(coords, dtype=float)
        self.triangles = np.asarray(triangles, dtype=np.int64)
        corners = self.coords[self.triangles[:, :3]]                    # (m, 3, 3)
        self.a, self.b, self.c = corners[:, 0], corners[:, 1], corners[:, 2]
        self.centroids = corners.mean(axis=1)
        self.reach = np.linalg.norm(corners - self.centroids[:, None], axis=2).max(axis=1)
        from scipy.spatial import cKDTree  # not at import: the master imports scipy while the solvers start
        self.tree = cKDTree(self.centroids)
        n = np.cross(self.b - self.a, self.c - self.a)
        self.areas = 0.5 * np.linalg.norm(n, axis=1)
        self.normals = n / (2 * self.areas[:, None])
        self.size = float(np.linalg.norm(self.coords.max(axis=0) - self.coords.min(axis=0)))

    @property
    def n_nodes_per_triangle(self) -> int:
        return self.triangles.shape[1]

    def project(self, points: np.ndarray):
        """Nearest triangle (n,), barycentric coordinates (n, 3) and distance (n,) of each point."""
        points = np.atleast_2d(np.asarray(points, dtype=float))
        n = len(points)
        k = min(4, len(self.triangles))
        _, first = self.tree.query(points, k=k)
        first = first.reshape(n, k)
        best_d = np.full(n, np.inf)
        best_t = np.zeros(n, dtype=np.int64)
        best_b = np.zeros((n, 3))
        self._improve(points, np.repeat(np.arange(n), k), first.ravel(), best_d, best_t, best_b)
        radius = best_d + self.reach.max()
        rows, cols = [], []
        for i, near in enumerate(self.tree.query_ball_point(points, radius)):
            rows.append(np.full(len(near), i))
            cols.append(np.asarray(near, dtype=np.int64))
        if rows:
            self._improve(points, np.concatenate(rows), np.concatenate(cols), best_d, best_t, best_b)
        return best_t, best_b, best_d

    def _improve(self, points, rows, tris, best_d, best_t, best_b):
        bary, dist = closest_on_triangles(points[rows], self.a[tris], self.b[tris], self.c[tris])
        order = np.lexsort((dist, rows))
        rows, tris, bary, dist = rows[order], tris[order], bary[order], dist[order]
        first = np.r_[True, rows[1:] != rows[:-1]]
        rows, tris, bary, dist = rows[first], tris[first], bary[first], dist[first]
        better = dist < best_d[rows]
        r = rows[better]
        best_d[r], best_t[r], best_b[r] = dist[better], tris[better], bary[better]

    def place(self, points: np.ndarray, tolerance: float, what: str = "point"):
        """`project`, raising a one-line MappingError for the farthest point beyond the tolerance."""
        tri, bary, dist = self.project(points)
        if len(dist):
            worst = int(np.argmax(dist))
            if dist[worst] > tolerance:
                p = np.atleast_2d(points)[worst]
                raise MappingError(f"{what} {worst} at [{p[0]:.6g}, {p[1]:.6g}, {p[2]:.6g}] is {dist[worst]:.3g} m "
                                   f"from the FE surface (tolerance {tolerance:.3g} m)")
        return tri, bary, dist

    def point_on(self, tri: np.ndarray, bary: np.ndarray) -> np.ndarray:
        return bary[:, :1] * self.a[tri] + bary[:, 1:2] * self.b[tri] + bary[:, 2:] * self.c[tri]


def loads_matrix(surface: FeSurface, tri: np.ndarray, bary: np.ndarray):
    """Rows of the sparse matrix with the surface shape functions of the points' triangles."""
    import scipy.sparse as sp
    n_nodes = surface.n_nodes_per_triangle
    weights = triangle_shape_functions(bary, n_nodes)
    rows = np.repeat(np.arange(len(tri)), n_nodes)
    H = sp.csr_matrix((weights.ravel(), (rows, surface.triangles[tri].ravel())),
                      shape=(len(tri), len(surface.coords)))
    H.eliminate_zeros()
    return H


def conservation(points: np.ndarray, forces: np.ndarray, fe_coords: np.ndarray, fe_force: np.ndarray,
                 centre: np.ndarray | None = None, length: float | None = None) -> tuple[float, float]:
    """Relative errors of total force and of total moment (about the interface centroid, scaled by the force
    and the interface's bounding-box diagonal) between point forces and FE nodal loads."""
    centre = fe_coords.mean(axis=0) if centre is None else centre
    length = float(np.linalg.norm(fe_coords.max(axis=0) - fe_coords.min(axis=0))) if length is None else length
    total = forces.sum(axis=0)
    scale = np.linalg.norm(total)
    if scale == 0.0:
        scale = np.abs(forces).sum()
        if scale == 0.0:
            return 0.0, 0.0
    m_dem = np.cross(points - centre, forces).sum(axis=0)
    m_fe = np.cross(fe_coords - centre, fe_force).sum(axis=0)
    return (float(np.linalg.norm(fe_force.sum(axis=0) - total) / scale),
            float(np.linalg.norm(m_fe - m_dem) / (scale * length)))
