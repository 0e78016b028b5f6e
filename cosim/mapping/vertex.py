"""The `vertex` mapping between the DEM facet vertices and the FE interface nodes: one sparse matrix H.

Each DEM vertex is projected onto the FE surface and the FE surface shape functions (3-node or 6-node
triangles) are evaluated there. Displacements go u_dem = H u_fe (consistent), forces f_fe = H^T f_dem
(conservative): the same matrix both ways, so total force, moment and work agree on both sides.

On 6-node faces the DEM meets as their sub-triangles (`faces.py`), forces instead enter through the faces'
quadratic shape functions at each contact point (`ConsistentFaceLoads`).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from . import faces
from .surface import FeSurface, conservation, loads_matrix

if TYPE_CHECKING:
    import scipy.sparse

NAME = "vertex"
DOC = ("facet-vertex forces through H^T, conservative with the displacement mapping H; on the 6-node faces of "
       "the FE surface's own facets each contact's force through the face's 6 shape functions at its point")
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


@dataclass
class ConsistentFaceLoads:
    """The `vertex` mapping of 6-node faces the DEM meets as their 4 sub-triangles (`faces.py`).

    Displacements: u_dem = H u_fe with H from the DEM vertices, which are the faces' nodes, so H picks each
    node's displacement, mid-nodes included; between them the DEM moves each sub-triangle linearly, so a point
    on a face moves as the piecewise-linear interpolant u_PL of its 6 nodal displacements.

    Forces: each contact's force F at face coordinates L goes to the face's nodes as N_i(L) F, the consistent
    load of a point force (the transpose of interpolating u_P2 = sum N_i u_i at the contact point). The force
    map is therefore not the transpose of the displacement map: that would be H^T W^T, the DEM's own
    reduction W of F to the sub-triangle's vertices, spread on as point loads. The two differ by
    (N_i(L) - phi_i(L)) F, phi the sub-triangles' linear hat functions; both reproduce constant and linear
    fields, so the difference carries no resultant and no moment, and the work F . (u_P2 - u_PL) it leaves
    unmatched is F times the interpolation error of u over the face, zero for rigid motion and uniform
    strain, O(h^2 |u''|) otherwise. Under a uniform pressure H^T W^T puts pA/12 on each corner and pA/4 on each
    mid-node, the consistent load 0 and pA/3.

    The contacts are the window's last step's. Where the coupling loads the FE with other vertex forces (the
    window mean), their difference from the last step's goes on through H^T: exact at the window's end,
    conservative always. The interface compliance and the implicit coupling's Newton step model the loads as
    H^T of the DEM's vertex forces (`vertex_forces_to_fe`), over the same DEM vertices; they miss the
    redistribution within a face, which moves no resultant, and the iterations correct for it.
    """
    vertices: VertexMapping
    fe_triangles: np.ndarray      # (m, 6)

    def loads(self, vertex_force: np.ndarray, dem_reply) -> tuple[np.ndarray, np.ndarray, float, float]:
        fe_force = faces.contact_loads(self.fe_triangles, len(self.vertices.fe_coords),
                                       np.array(dem_reply["contact_facet"]), np.array(dem_reply["contact_weight"]),
                                       np.array(dem_reply["contact_force"]))
        fe_force += self.vertices.forces_to_fe(vertex_force - np.array(dem_reply["vertex_force_last"]))
        return (vertex_force, fe_force) + self.vertices.conservation(vertex_force, fe_force)

    def displacements_to_dem(self, fe_displacement: np.ndarray) -> np.ndarray:
        return self.vertices.displacements_to_dem(fe_displacement)

    def vertex_forces_to_fe(self, vertex_force: np.ndarray) -> np.ndarray:
        return self.vertices.vertex_forces_to_fe(vertex_force)


def for_coupling(dem_vertices, fe_coords, fe_triangles, tolerance: float, size: float,
                 fe_facets: bool = False) -> VertexMapping | ConsistentFaceLoads:
    """fe_facets: the DEM's facets are the FE surface's own (`faces.dem_facets`)."""
    vertices = VertexMapping.build(dem_vertices, fe_coords, fe_triangles, tolerance)
    if fe_facets and faces.is_quadratic(fe_triangles):
        return ConsistentFaceLoads(vertices, np.asarray(fe_triangles, dtype=np.int64))
    return vertices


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
