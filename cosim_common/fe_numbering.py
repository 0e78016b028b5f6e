"""The FE node numbering, its one owner (scikit-fem's, checked in tests/test_fem_assembly.py): nodes are the mesh
vertices, then (P2) the edges as unique sorted vertex pairs in lexicographic order, an element's local nodes its 4
vertices then its 6 edges in scikit-fem's RefTet order; a boundary face's 6 local nodes its 3 corners then the mid-nodes
of its edges 01, 12, 20 (FACE_EDGES)."""
from __future__ import annotations

import numpy as np

# local edge order of skfem's RefTet (t2e rows)
TET_EDGES = np.array([[0, 1], [1, 2], [0, 2], [0, 3], [1, 3], [2, 3]], dtype=np.int64)
# the edges of a boundary face whose mid-nodes are its local nodes 3, 4, 5
FACE_EDGES = np.array([[0, 1], [1, 2], [2, 0]], dtype=np.int64)
# a 6-node face's nodes in its own barycentric coordinates (corners, then the mid-nodes of FACE_EDGES)
FACE_NODE_COORDINATES = np.vstack([np.eye(3), 0.5 * (np.eye(3)[FACE_EDGES[:, 0]] + np.eye(3)[FACE_EDGES[:, 1]])])
# the 4 straight triangles of a 6-node face (local nodes), turned as the face: its 3 corner ones, then the middle one
FACE_SUBTRIANGLES = np.array([[0, 3, 5], [3, 1, 4], [5, 4, 2], [3, 4, 5]], dtype=np.int64)


def tet_edges(t):
    """Global edges (2, n_edges) and t2e (6, n_tets), same as skfem's."""
    t = np.asarray(t, dtype=np.int64)
    nv = int(t.max()) + 1
    a = t[TET_EDGES[:, 0]]  # (6, ne)
    b = t[TET_EDGES[:, 1]]
    lo = np.minimum(a, b)
    hi = np.maximum(a, b)
    key = (lo * nv + hi).ravel()
    uniq, inv = np.unique(key, return_inverse=True)
    edges = np.vstack((uniq // nv, uniq % nv))
    return edges, inv.reshape(6, t.shape[1])


def element_nodes(p, t, order):
    """Element -> node connectivity (nloc, nelem) int64 and number of nodes."""
    t = np.asarray(t, dtype=np.int64)
    nv = np.asarray(p).shape[1]
    if order == 1:
        return np.ascontiguousarray(t), nv
    if order == 2:
        edges, t2e = tet_edges(t)
        return np.ascontiguousarray(np.vstack((t, nv + t2e))), nv + edges.shape[1]
    raise ValueError("order must be 1 or 2")


def node_coordinates(p, t, order):
    """Coordinates (3, n_nodes) of all nodes (vertices, then edge midpoints)."""
    p = np.asarray(p, dtype=np.float64)
    if order == 1:
        return p
    edges, _ = tet_edges(t)
    return np.hstack((p, 0.5 * (p[:, edges[0]] + p[:, edges[1]])))


def edge_nodes(t, n_vertices: int, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The node numbers of the edges (u[i], v[i]) of the mesh of tets t (P2)."""
    edges, _ = tet_edges(t)
    key = edges[0] * n_vertices + edges[1]
    wanted = np.minimum(u, v).astype(np.int64) * n_vertices + np.maximum(u, v)
    return n_vertices + np.searchsorted(key, wanted)
