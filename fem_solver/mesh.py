"""FE meshes and their named boundary faces."""
from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np
from skfem import MeshTet

from cosim.scene import BlockMeshSpec


def block_tets(size, divisions, origin) -> MeshTet:
    """A box of nx*ny*nz grid cubes, each cut into 6 tetrahedra around its main diagonal (Kuhn).

    Every square of the grid is then split into two triangles along the same diagonal direction, so the
    top face is a plate of 2*nx*ny triangles: the seed's facet plate.
    """
    nx, ny, nz = divisions
    axes = [np.linspace(o, o + s, n + 1) for o, s, n in zip(origin, size, divisions)]
    X, Y, Z = np.meshgrid(*axes, indexing="ij")
    points = np.vstack([X.ravel(), Y.ravel(), Z.ravel()])

    def node(i, j, k):
        return (i * (ny + 1) + j) * (nz + 1) + k

    i, j, k = (a.ravel() for a in np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij"))
    tets = []
    for perm in itertools.permutations(range(3)):
        corner = np.zeros(3, dtype=int)
        path = [node(i, j, k)]
        for axis in perm:
            corner[axis] = 1
            path.append(node(i + corner[0], j + corner[1], k + corner[2]))
        tets.append(np.vstack(path))
    t = np.hstack(tets)
    a, b, c, d = (points[:, t[r]] for r in range(4))
    volume = np.einsum("ij,ij->j", np.cross(b - a, c - a, axis=0), d - a)
    flip = volume < 0
    t[1, flip], t[2, flip] = t[2, flip].copy(), t[1, flip].copy()
    return MeshTet(points, t)


def build_mesh(spec: BlockMeshSpec, refine: int) -> MeshTet:
    mesh = block_tets(spec.size, spec.divisions, spec.origin)
    return mesh.refined(refine) if refine else mesh


def face_facets(mesh: MeshTet, face: str) -> np.ndarray:
    """Indices of the boundary facets lying on a named face of the body's bounding box."""
    axis, side = {"xmin": (0, 0), "xmax": (0, 1), "ymin": (1, 0), "ymax": (1, 1),
                  "bottom": (2, 0), "top": (2, 1)}[face]
    coords = mesh.p[axis]
    target = coords.min() if side == 0 else coords.max()
    tol = 1e-9 * (coords.max() - coords.min())
    boundary = mesh.boundary_facets()
    on_face = np.all(np.abs(coords[mesh.facets[:, boundary]] - target) <= tol, axis=0)
    return boundary[on_face]


@dataclass
class Surface:
    """Boundary triangles of the FE body: outward-oriented, with their FE node numbers.

    `nodes` are global node numbers (vertices first, then edge midpoints for P2); `triangles` index into
    `nodes`, 3 corners then (P2) the mid-nodes of edges 01, 12, 20.
    """
    nodes: np.ndarray       # (ni,)
    coords: np.ndarray      # (ni, 3)
    triangles: np.ndarray   # (m, 3) or (m, 6)
    normals: np.ndarray     # (m, 3) unit outward


def surface(mesh: MeshTet, facets: np.ndarray, order: int) -> Surface:
    corners = mesh.facets[:, facets].T.copy()
    p = mesh.p.T
    a, b, c = p[corners[:, 0]], p[corners[:, 1]], p[corners[:, 2]]
    normal = np.cross(b - a, c - a)
    owner = mesh.t[:, mesh.f2t[0, facets]].T
    inner = p[owner].mean(axis=1)
    inward = np.einsum("ij,ij->i", normal, inner - a) > 0
    corners[inward, 1], corners[inward, 2] = corners[inward, 2].copy(), corners[inward, 1].copy()
    normal[inward] *= -1
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    if order == 2:
        n_vertices = mesh.p.shape[1]
        key = mesh.edges[0].astype(np.int64) * n_vertices + mesh.edges[1]
        sort = np.argsort(key)

        def edge_node(u, v):
            k = np.minimum(u, v).astype(np.int64) * n_vertices + np.maximum(u, v)
            return n_vertices + sort[np.searchsorted(key, k, sorter=sort)]

        mids = np.column_stack([edge_node(corners[:, 0], corners[:, 1]), edge_node(corners[:, 1], corners[:, 2]),
                                edge_node(corners[:, 2], corners[:, 0])])
        global_tris = np.hstack([corners, mids])
    else:
        global_tris = corners
    nodes, local = np.unique(global_tris, return_inverse=True)
    return Surface(nodes, node_coords(mesh, order)[nodes], local.reshape(global_tris.shape), normal)


def node_coords(mesh: MeshTet, order: int) -> np.ndarray:
    """Coordinates of the FE nodes: the mesh vertices, then (P2) the edge midpoints."""
    if order == 1:
        return mesh.p.T.copy()
    return np.vstack([mesh.p.T, mesh.p[:, mesh.edges].mean(axis=1).T])
