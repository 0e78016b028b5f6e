"""The DEM's facets of the FE coupling surface, and the consistent nodal loads of contacts on them.

A 3-node face is one DEM facet. A 6-node face is its 4 straight sub-triangles (`cosim_common.fe_numbering`'s
FACE_SUBTRIANGLES): DEM facet 4 k + j is sub-triangle j of face k, its vertices nodes of the face, so the DEM
moves with the mid-node displacements too.

A contact with barycentric weights w on sub-triangle j sits at the face's own coordinates
L = sum_a w_a X_a, X_a the coordinates of the sub-triangle's corners (0, 1/2 or 1: mid-nodes halve straight
edges), exactly, with no search. Its force F enters the face's 6 nodes as N_i(L) F, the consistent load of a
point force (`triangle_shape_functions`). On a straight face sum_i N_i = 1 and sum_i N_i x_i = x, as for w on the
sub-triangle: the consistent load and the DEM's own reduction to the facet's vertices have the same resultant
and the same moment.
"""
from __future__ import annotations

import numpy as np

from cosim_common.fe_numbering import FACE_NODE_COORDINATES, FACE_SUBTRIANGLES

from .surface import triangle_shape_functions

# a sub-triangle's corners in its face's barycentric coordinates: (4 sub-triangles, 3 corners, 3)
_SUBTRIANGLE_COORDINATES = FACE_NODE_COORDINATES[FACE_SUBTRIANGLES]


def is_quadratic(fe_triangles: np.ndarray) -> bool:
    return np.shape(fe_triangles)[1] == 6


def dem_facets(fe_triangles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The FE surface nodes that are the DEM facets' vertices (indices into the surface's nodes), and the DEM
    facets (k, 3) over them, indices into that list: the faces (3 nodes), or their sub-triangles (6 nodes)."""
    fe_triangles = np.asarray(fe_triangles, dtype=np.int64)
    pieces = fe_triangles[:, FACE_SUBTRIANGLES] if is_quadratic(fe_triangles) else fe_triangles
    nodes, facets = np.unique(pieces.reshape(-1, 3), return_inverse=True)
    return nodes, facets.reshape(-1, 3).astype(np.int64)


def face_coordinates(facet: np.ndarray, weight: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The 6-node face (m,) of contacts on DEM facets `facet` (m,) from `dem_facets`, and their barycentric
    coordinates in it (m, 3), from their weights on the facet (m, 3)."""
    facet = np.asarray(facet, dtype=np.int64)
    sub = _SUBTRIANGLE_COORDINATES[facet % len(FACE_SUBTRIANGLES)]
    weight = np.asarray(weight, dtype=float).reshape(-1, 3)
    return facet // len(FACE_SUBTRIANGLES), np.einsum("ca,cal->cl", weight, sub)


def contact_loads(fe_triangles: np.ndarray, n_nodes: int, facet: np.ndarray, weight: np.ndarray,
                  force: np.ndarray) -> np.ndarray:
    """FE nodal loads (n_nodes, 3) of contact forces (m, 3) on the sub-triangle facets of 6-node faces: each
    through its face's 6 shape functions at the contact point."""
    face, coordinates = face_coordinates(facet, weight)
    phi = triangle_shape_functions(coordinates, 6)                          # (m, 6)
    node = np.asarray(fe_triangles, dtype=np.int64)[face].ravel()
    spread = (phi[:, :, None] * np.asarray(force, dtype=float).reshape(-1, 1, 3)).reshape(-1, 3)
    loads = np.zeros((n_nodes, 3))
    for k in range(3):
        loads[:, k] = np.bincount(node, spread[:, k], minlength=n_nodes)
    return loads
