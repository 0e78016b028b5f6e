"""The `vertex` mapping between the DEM facet vertices and the FE interface nodes: one sparse matrix H.

Each DEM vertex is projected onto the FE surface and the FE surface shape functions (3-node or 6-node
triangles) are evaluated there. Displacements go u_dem = H u_fe (consistent), forces f_fe = H^T f_dem
(conservative): the same matrix both ways, so total force, moment and work agree on both sides.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from .geometry import closest_on_triangles


class MappingError(ValueError):
    """A DEM point that cannot be placed on the FE surface."""


def triangle_shape_functions(bary: np.ndarray, n_nodes: int) -> np.ndarray:
    l0, l1, l2 = bary.T
    if n_nodes == 3:
        return bary.copy()
    return np.column_stack([l0 * (2 * l0 - 1), l1 * (2 * l1 - 1), l2 * (2 * l2 - 1),
                            4 * l0 * l1, 4 * l1 * l2, 4 * l2 * l0])


@dataclass
class VertexMapping:
    H: sp.csr_matrix              # (n_dem_vertices, n_fe_nodes)
    dem_vertices: np.ndarray      # (n_dem_vertices, 3)
    fe_coords: np.ndarray         # (n_fe_nodes, 3)
    max_distance: float

    @classmethod
    def build(cls, dem_vertices: np.ndarray, fe_coords: np.ndarray, fe_triangles: np.ndarray,
              tolerance: float) -> "VertexMapping":
        corners = fe_triangles[:, :3]
        a, b, c = fe_coords[corners[:, 0]], fe_coords[corners[:, 1]], fe_coords[corners[:, 2]]
        k = min(8, len(fe_triangles))
        _, candidates = cKDTree((a + b + c) / 3.0).query(dem_vertices, k=k)
        candidates = candidates.reshape(len(dem_vertices), k)
        best_dist = np.full(len(dem_vertices), np.inf)
        best_tri = np.zeros(len(dem_vertices), dtype=np.int64)
        best_bary = np.zeros((len(dem_vertices), 3))
        for col in range(k):
            tri = candidates[:, col]
            bary, dist = closest_on_triangles(dem_vertices, a[tri], b[tri], c[tri])
            better = dist < best_dist
            best_dist[better], best_tri[better], best_bary[better] = dist[better], tri[better], bary[better]
        worst = int(np.argmax(best_dist)) if len(best_dist) else 0
        if len(best_dist) and best_dist[worst] > tolerance:
            raise MappingError(f"DEM facet vertex {worst} at {dem_vertices[worst].tolist()} is "
                               f"{best_dist[worst]:.3g} m from the FE surface (tolerance {tolerance:.3g} m)")
        n_nodes = fe_triangles.shape[1]
        weights = triangle_shape_functions(best_bary, n_nodes)
        rows = np.repeat(np.arange(len(dem_vertices)), n_nodes)
        H = sp.csr_matrix((weights.ravel(), (rows, fe_triangles[best_tri].ravel())),
                          shape=(len(dem_vertices), len(fe_coords)))
        H.eliminate_zeros()
        return cls(H, np.asarray(dem_vertices, dtype=float), fe_coords, float(best_dist.max()) if len(best_dist) else 0.0)

    def forces_to_fe(self, dem_force: np.ndarray) -> np.ndarray:
        return self.H.T @ dem_force

    def displacements_to_dem(self, fe_displacement: np.ndarray) -> np.ndarray:
        return self.H @ fe_displacement

    def conservation(self, dem_force: np.ndarray, fe_force: np.ndarray) -> tuple[float, float]:
        """Relative errors of total force and of total moment about the interface centroid."""
        centre = self.fe_coords.mean(axis=0)
        total = dem_force.sum(axis=0)
        scale = np.linalg.norm(total)
        if scale == 0.0:
            return 0.0, 0.0
        length = np.linalg.norm(self.fe_coords.max(axis=0) - self.fe_coords.min(axis=0))
        m_dem = np.cross(self.dem_vertices - centre, dem_force).sum(axis=0)
        m_fe = np.cross(self.fe_coords - centre, fe_force).sum(axis=0)
        return (float(np.linalg.norm(fe_force.sum(axis=0) - total) / scale),
                float(np.linalg.norm(m_fe - m_dem) / (scale * length)))
