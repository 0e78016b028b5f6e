"""The `vertex` mapping between the DEM facet vertices and the FE interface nodes: one sparse matrix H.

Each DEM vertex is projected onto the FE surface and the FE surface shape functions (3-node or 6-node
triangles) are evaluated there. Displacements go u_dem = H u_fe (consistent), forces f_fe = H^T f_dem
(conservative): the same matrix both ways, so total force, moment and work agree on both sides.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .surface import FeSurface, conservation, loads_matrix

if TYPE_CHECKING:
    import scipy.sparse

NAME = "vertex"
DOC = ("facet-vertex forces through H^T, conservative with the displacement mapping H")
NEEDS_CONTACTS = False


@dataclass
class VertexMapping:
    H: "scipy.sparse.csr_matrix"  # (n_dem_vertices, n_fe_nodes)
    dem_vertices: np.ndarray      # (n_dem_vertices, 3)
    fe_coords: np.ndarray         # (n_fe_nodes, 3)
    max_distance: float

    @classmethod
    def build(cls, dem_vertices: np.ndarray, fe_coords: np.ndarray, fe_triangles: np.ndarray,
              tolerance: float) -> "VertexMapping":
        surface = FeSurface(fe_coords, fe_triangles)
        dem_vertices = np.asarray(dem_vertices, dtype=float)
        tri, bary, dist = surface.place(dem_vertices, tolerance, "DEM facet vertex")
        return cls(loads_matrix(surface, tri, bary), dem_vertices, surface.coords,
                   float(dist.max()) if len(dist) else 0.0)

    def forces_to_fe(self, dem_force: np.ndarray) -> np.ndarray:
        return self.H.T @ dem_force

    def loads(self, vertex_force: np.ndarray, dem_reply) -> tuple[np.ndarray, np.ndarray, float, float]:
        """(the DEM's forces, the FE nodal forces, relative force and moment errors) of one exchange."""
        fe_force = self.forces_to_fe(vertex_force)
        return (vertex_force, fe_force) + self.conservation(vertex_force, fe_force)

    def displacements_to_dem(self, fe_displacement: np.ndarray) -> np.ndarray:
        return self.H @ fe_displacement

    def vertex_forces_to_fe(self, vertex_force: np.ndarray) -> np.ndarray:
        return self.H.T @ vertex_force

    def conservation(self, dem_force: np.ndarray, fe_force: np.ndarray) -> tuple[float, float]:
        """Relative errors of total force and of total moment about the interface centroid."""
        return conservation(self.dem_vertices, dem_force, self.fe_coords, fe_force)


def for_coupling(dem_vertices, fe_coords, fe_triangles, tolerance: float, size: float) -> VertexMapping:
    return VertexMapping.build(dem_vertices, fe_coords, fe_triangles, tolerance)


@dataclass
class PointLoads:
    """Forces at arbitrary points on the FE surface (contact points, facet centroids of a force file) as FE
    nodal loads: f_fe = H^T F with H the surface shape functions at the projected points."""
    surface: FeSurface
    tolerance: float

    @classmethod
    def build(cls, fe_coords: np.ndarray, fe_triangles: np.ndarray, tolerance: float) -> "PointLoads":
        return cls(FeSurface(fe_coords, fe_triangles), tolerance)

    def forces_to_fe(self, points: np.ndarray, forces: np.ndarray) -> np.ndarray:
        tri, bary, _ = self.surface.place(points, self.tolerance, "loaded point")
        return loads_matrix(self.surface, tri, bary).T @ np.asarray(forces, dtype=float)
