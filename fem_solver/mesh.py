"""FE meshes (a generated block, or a tetrahedral mesh file) and the selection of their boundary triangles."""
from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree
from skfem import MeshTet

from cosim_common.scene.fem import BLOCK_FACES, BoundarySpec, MeshSpec

from .errors import MeshError
from cosim_common.fe_numbering import FACE_EDGES, edge_nodes, node_coordinates


# Tetrahedron quality 6 sqrt(2) V / l_rms^3: 1 for the regular one; a Kuhn tet of a 100:100:1 cell is ~0.01.
SLIVER_QUALITY = 0.01
# Below this the element is flat to rounding: its stiffness is singular, no solver can use it.
DEGENERATE_QUALITY = 1e-6


@dataclass
class FeMesh:
    """The body's tetrahedral mesh plus the named boundary groups its file carried.

    `groups` maps a group name to corner triangles (k, 3) in the coordinates of the mesh *before* refinement,
    so that a group survives uniform refinement (each refined boundary triangle lies inside one of them).
    """
    mesh: MeshTet
    groups: dict[str, np.ndarray] = field(default_factory=dict)   # name -> (k, 3, 3) triangle corner coords
    slivers: int = 0                 # tetrahedra of the file below SLIVER_QUALITY
    worst_quality: float = 1.0
    worst_element: int = -1          # the file's tetrahedron number (from 0) of the worst quality

    def sliver_warning(self) -> str:
        if not self.slivers:
            return ""
        return (f"{self.slivers} sliver tetrahedra (quality 6*sqrt(2)*V/l_rms^3 below {SLIVER_QUALITY:g}; worst "
                f"{self.worst_quality:.3g} at tetrahedron {self.worst_element}): stresses near them are poor")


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
    return positive_mesh(points, np.hstack(tets))


def positive_mesh(points: np.ndarray, t: np.ndarray) -> MeshTet:
    """The mesh of tetrahedra t (4, m) on points (3, n), each turned to a positive volume (a block's corners
    moved onto a curved body may turn some over)."""
    a, b, c, d = (points[:, t[r]] for r in range(4))
    volume = np.einsum("ij,ij->j", np.cross(b - a, c - a, axis=0), d - a)
    flip = volume < 0
    t = t.copy()
    t[1, flip], t[2, flip] = t[2, flip].copy(), t[1, flip].copy()
    return MeshTet(np.ascontiguousarray(points, dtype=float), np.ascontiguousarray(t, dtype=np.int64))


def tet_quality(points: np.ndarray, tets: np.ndarray) -> np.ndarray:
    """Signed quality 6 sqrt(2) V / l_rms^3 of tetrahedra (m, 4) on points (n, 3): 1 regular, 0 flat,
    negative for the opposite corner order."""
    a, b, c, d = (points[tets[:, r]] for r in range(4))
    volume = np.einsum("ij,ij->i", np.cross(b - a, c - a), d - a) / 6.0
    edges = (b - a, c - a, d - a, c - b, d - b, d - c)
    l_rms = np.sqrt(sum(np.einsum("ij,ij->i", e, e) for e in edges) / 6.0)
    return 6.0 * np.sqrt(2.0) * volume / np.maximum(l_rms, 1e-300) ** 3


def _check_tets(path: str, points: np.ndarray, tets: np.ndarray) -> np.ndarray:
    """Qualities of the file's tetrahedra in its own corner order; degenerate and inverted ones are errors.

    Files may use either corner order (a mirrored convention is flipped as a whole); a tetrahedron against the
    order of the majority is turned inside out: the mesh folds over itself there.
    """
    q = tet_quality(points, tets)
    if np.sum(q < 0) > np.sum(q > 0):
        q = -q
    flat = np.flatnonzero(np.abs(q) < DEGENERATE_QUALITY)
    if len(flat):
        raise MeshError(f"mesh file {path!r}: {len(flat)} degenerate (zero-volume) tetrahedra, the first is "
                        f"tetrahedron {flat[0]} (counting from 0): its corners lie in one plane")
    inverted = np.flatnonzero(q < 0)
    if len(inverted):
        raise MeshError(f"mesh file {path!r}: {len(inverted)} inverted tetrahedra (corner order opposite to the "
                        f"other {len(q) - len(inverted)}), the first is tetrahedron {inverted[0]} (counting from 0)")
    return q


def read_mesh_file(path: str, scale: float) -> FeMesh:
    """Tetrahedra (4- or 10-node: P2 mid-nodes are rebuilt straight) and boundary groups from a meshio file.

    Groups: Gmsh physical surfaces, triangle cell sets, and node sets (Abaqus/CalculiX NSET: the boundary
    triangles whose three corners are all in the set).
    """
    from cosim_common.meshfiles import MeshFileError, read
    try:
        m = read(path)
    except MeshFileError as exc:
        raise MeshError(f"cannot read mesh file {path!r}: {exc}") from None
    blocks = [(i, b) for i, b in enumerate(m.cells) if b.type in ("tetra", "tetra10")]
    if not blocks:
        raise MeshError(f"mesh file {path!r} has no tetrahedra (cell types: "
                        f"{', '.join(sorted({b.type for b in m.cells})) or 'none'})")
    tets = np.vstack([b.data[:, :4] for _, b in blocks]).astype(np.int64)
    if tets.min() < 0 or tets.max() >= len(m.points):
        raise MeshError(f"mesh file {path!r}: tetrahedra refer to nodes it does not have")
    used, compact = np.unique(tets, return_inverse=True)
    points = np.asarray(m.points, dtype=float)[used] * scale
    if points.ndim != 2 or points.shape[1] != 3:
        raise MeshError(f"mesh file {path!r} is not three-dimensional")
    bad = np.flatnonzero(~np.all(np.isfinite(points), axis=1))
    if len(bad):
        raise MeshError(f"mesh file {path!r}: node {used[bad[0]]} has non-finite coordinates "
                        f"({len(bad)} such nodes)")
    compact = compact.reshape(tets.shape)
    quality = _check_tets(path, points, compact)
    mesh = positive_mesh(points.T, compact.T)
    renumber = np.full(len(m.points), -1, dtype=np.int64)
    renumber[used] = np.arange(len(used))

    triangle_sets: dict[str, list[np.ndarray]] = {}

    def add(name, corners):
        corners = renumber[np.asarray(corners, dtype=np.int64)[:, :3]]
        if len(corners) and np.all(corners >= 0):
            triangle_sets.setdefault(name, []).append(corners)

    tags = m.cell_data.get("gmsh:physical")
    if tags is not None:
        names = {(int(v[1]), int(v[0])): k for k, v in (m.field_data or {}).items() if len(v) >= 2}
        for block, block_tags in zip(m.cells, tags):
            if block.type in ("triangle", "triangle6"):
                for tag in np.unique(block_tags):
                    add(names.get((2, int(tag)), str(int(tag))), block.data[block_tags == tag])
    for name, per_block in (m.cell_sets or {}).items():
        for block, ids in zip(m.cells, per_block):
            if ids is not None and len(ids) and block.type in ("triangle", "triangle6"):
                add(name, block.data[np.asarray(ids, dtype=np.int64)])
    boundary = mesh.facets[:, mesh.boundary_facets()].T
    for name, ids in (m.point_sets or {}).items():
        inside = np.zeros(mesh.p.shape[1], dtype=bool)
        ids = renumber[np.asarray(ids, dtype=np.int64)]
        inside[ids[ids >= 0]] = True
        chosen = boundary[inside[boundary].all(axis=1)]
        if len(chosen):
            triangle_sets.setdefault(name, []).append(chosen)
    p = mesh.p.T
    groups = {name: p[np.vstack(parts)] for name, parts in triangle_sets.items()}
    slivers = quality < SLIVER_QUALITY
    worst = int(np.argmin(quality))
    return FeMesh(mesh, groups, int(slivers.sum()), float(quality[worst]), worst)


def build_mesh(spec: MeshSpec, refine: int) -> FeMesh:
    if spec.type == "block":
        body = FeMesh(block_tets(spec.size, spec.divisions, spec.origin))
    else:
        body = read_mesh_file(spec.path, spec.scale)
    if refine:
        body.mesh = body.mesh.refined(refine)
    return body


def _points_on_triangles(points: np.ndarray, triangles: np.ndarray, tol: float) -> np.ndarray:
    """Whether each point lies on (within tol of, inside) one of the triangles (k, 3, 3)."""
    if len(triangles) == 0:
        return np.zeros(len(points), dtype=bool)
    k = min(8, len(triangles))
    _, near = cKDTree(triangles.mean(axis=1)).query(points, k=k)
    near = near.reshape(len(points), k)
    hit = np.zeros(len(points), dtype=bool)
    for col in range(k):
        a, b, c = (triangles[near[:, col], r] for r in range(3))
        e1, e2, rel = b - a, c - a, points - a
        n = np.cross(e1, e2)
        nn = np.einsum("ij,ij->i", n, n)
        wb = np.einsum("ij,ij->i", np.cross(rel, e2), n) / nn
        wc = np.einsum("ij,ij->i", np.cross(e1, rel), n) / nn
        height = np.abs(np.einsum("ij,ij->i", rel, n)) / np.sqrt(nn)
        scale = np.sqrt(np.sqrt(nn))
        hit |= (wb >= -1e-9) & (wc >= -1e-9) & (wb + wc <= 1 + 1e-9) & (height <= tol + 1e-9 * scale)
    return hit


def select_facets(body: FeMesh, name: str, boundaries: list[BoundarySpec]) -> np.ndarray:
    """Indices of the boundary facets of the named boundary: a block face, a scene boundary, or a file group."""
    mesh = body.mesh
    boundary = mesh.boundary_facets()
    corners = mesh.p[:, mesh.facets[:, boundary]]           # (3 coords, 3 corners, m)
    size = float(np.linalg.norm(mesh.p.max(axis=1) - mesh.p.min(axis=1)))
    by_name = {b.name: b for b in boundaries}
    if name in by_name:
        spec = by_name[name]
        tol = spec.tolerance * size
        if spec.plane is not None:
            n = np.asarray(spec.plane.normal, float)
            n /= np.linalg.norm(n)
            dist = np.einsum("i,ijk->jk", n, corners - np.asarray(spec.plane.point, float)[:, None, None])
            chosen = np.all(np.abs(dist) <= tol, axis=0)
        elif spec.box is not None:
            lo = np.asarray(spec.box.min, float)[:, None, None] - tol
            hi = np.asarray(spec.box.max, float)[:, None, None] + tol
            chosen = np.all((corners >= lo) & (corners <= hi), axis=(0, 1))
        else:
            if spec.group not in body.groups:
                raise MeshError(f"boundary '{name}': the mesh has no group '{spec.group}' "
                                f"(groups: {', '.join(sorted(body.groups)) or 'none'})")
            chosen = _points_on_triangles(corners.mean(axis=1).T, body.groups[spec.group], tol)
    elif name in BLOCK_FACES:
        axis, side = {"xmin": (0, 0), "xmax": (0, 1), "ymin": (1, 0), "ymax": (1, 1),
                      "bottom": (2, 0), "top": (2, 1)}[name]
        coords = mesh.p[axis]
        target = coords.min() if side == 0 else coords.max()
        tol = 1e-9 * (coords.max() - coords.min())
        chosen = np.all(np.abs(corners[axis] - target) <= tol, axis=0)
    elif name in body.groups:
        chosen = _points_on_triangles(corners.mean(axis=1).T, body.groups[name], 1e-9 * size)
    else:
        raise MeshError(f"no boundary named '{name}' (faces: {', '.join(BLOCK_FACES)}; scene boundaries: "
                        f"{', '.join(by_name) or 'none'}; mesh groups: {', '.join(sorted(body.groups)) or 'none'})")
    facets = boundary[chosen]
    if len(facets) == 0:
        raise MeshError(f"boundary '{name}' selects no boundary triangle of the mesh")
    return facets


@dataclass
class Surface:
    """Boundary triangles of the FE body: outward-oriented, with their FE node numbers.

    `nodes` are global node numbers (vertices first, then edge midpoints for P2); `triangles` index into
    `nodes`, 3 corners then (P2) the mid-nodes of fe_numbering.FACE_EDGES.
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
        nv = mesh.p.shape[1]
        mids = np.column_stack([edge_nodes(mesh.t, nv, corners[:, a], corners[:, b]) for a, b in FACE_EDGES])
        global_tris = np.hstack([corners, mids])
    else:
        global_tris = corners
    nodes, local = np.unique(global_tris, return_inverse=True)
    return Surface(nodes, node_coords(mesh, order)[nodes], local.reshape(global_tris.shape), normal)


def node_coords(mesh: MeshTet, order: int) -> np.ndarray:
    """Coordinates (n_nodes, 3) of the FE nodes in `cosim_common/fe_numbering.py`'s order."""
    return node_coordinates(mesh.p, mesh.t, order).T.copy()


COMPONENT = {"x": 0, "y": 1, "z": 2}


def support_dofs(fe_mesh: FeMesh, spec, order: int) -> tuple[np.ndarray, np.ndarray]:
    """Held DOFs and their prescribed values, from `fixed` (all components, zero) and `supports`."""
    def nodes(name):
        return surface(fe_mesh.mesh, select_facets(fe_mesh, name, spec.boundaries), order).nodes

    value_of: dict[int, float] = {}
    for name in spec.fixed:
        for dof in (3 * nodes(name)[:, None] + np.arange(3)).ravel():
            value_of[int(dof)] = 0.0
    for support in spec.supports:
        on = nodes(support.on)
        for comp in support.components:
            c = COMPONENT[comp]
            for dof in 3 * on + c:
                value_of[int(dof)] = support.displacement[c]
    held = np.array(sorted(value_of), dtype=np.int64)
    return held, np.array([value_of[d] for d in held], dtype=float)


RIGID_MOTIONS = ("translation x", "translation y", "translation z", "rotation about x", "rotation about y",
                 "rotation about z")


def free_motions(coords: np.ndarray, held: np.ndarray) -> list[str]:
    """The rigid-body motions the held DOFs do not prevent (empty: the body is supported).

    A motion is prevented when it moves some held DOF: the rigid motions restricted to the held DOFs must
    have full rank 6. A free combination is named by the pure motions it is made of.
    """
    node, comp = held // 3, held % 3
    x = coords[node] - coords.mean(axis=0)
    size = max(float(np.ptp(coords, axis=0).max()), 1e-300)
    x = x / size
    modes = np.zeros((len(held), 6))
    modes[np.arange(len(held)), comp] = 1.0
    # component c of (e_k x x) for rotation about axis k
    rot = {0: (np.zeros(len(held)), -x[:, 2], x[:, 1]), 1: (x[:, 2], np.zeros(len(held)), -x[:, 0]),
           2: (-x[:, 1], x[:, 0], np.zeros(len(held)))}
    for k in range(3):
        modes[:, 3 + k] = np.choose(comp, rot[k])
    if len(held) == 0:
        return list(RIGID_MOTIONS)
    _, sv, vt = np.linalg.svd(modes, full_matrices=True)
    rank = int(np.sum(sv > 1e-9 * sv[0])) if len(sv) and sv[0] > 0 else 0
    if rank == 6:
        return []
    null = vt[rank:]
    involved = np.flatnonzero(np.abs(null).max(axis=0) > 1e-6)
    return [RIGID_MOTIONS[i] for i in involved]
