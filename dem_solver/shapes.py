"""The DEM's bodies as arrays: spheres, infinite walls, and oriented facet meshes."""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass
class Spheres:
    pos: np.ndarray          # (n, 3) m
    vel: np.ndarray          # (n, 3) m/s
    omega: np.ndarray        # (n, 3) rad/s
    radius: np.ndarray       # (n,) m
    mass: np.ndarray         # (n,) kg
    material: np.ndarray     # (n,) int64 index into the material table
    kinematic: np.ndarray    # (n,) bool: moves at its prescribed velocity
    group: list              # (n,) group names

    @classmethod
    def build(cls, pos, vel, omega, radius, density, material, kinematic, group) -> "Spheres":
        radius = np.asarray(radius, dtype=float)
        return cls(pos=np.array(pos, dtype=float).reshape(-1, 3), vel=np.array(vel, dtype=float).reshape(-1, 3),
                   omega=np.array(omega, dtype=float).reshape(-1, 3), radius=radius,
                   mass=4.0 / 3.0 * math.pi * radius ** 3 * np.asarray(density, dtype=float),
                   material=np.asarray(material, dtype=np.int64), kinematic=np.asarray(kinematic, dtype=bool),
                   group=list(group))

    @property
    def inv_mass(self) -> np.ndarray:
        return 1.0 / self.mass

    @property
    def inv_inertia(self) -> np.ndarray:
        return 1.0 / (0.4 * self.mass * self.radius ** 2)

    def kinetic_energy(self) -> float:
        translation = 0.5 * np.sum(self.mass * np.einsum("ij,ij->i", self.vel, self.vel))
        rotation = 0.5 * np.sum(0.4 * self.mass * self.radius ** 2 * np.einsum("ij,ij->i", self.omega, self.omega))
        return float(translation + rotation)


@dataclass
class Walls:
    point: np.ndarray      # (n, 3)
    normal: np.ndarray     # (n, 3) unit, towards the particles
    velocity: np.ndarray   # (n, 3)
    material: np.ndarray   # (n,) int64
    group: list

    @classmethod
    def from_specs(cls, specs, material_index) -> "Walls":
        point = np.array([w.point for w in specs], dtype=float).reshape(-1, 3)
        normal = np.array([w.normal for w in specs], dtype=float).reshape(-1, 3)
        normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-300)
        velocity = np.array([w.velocity for w in specs], dtype=float).reshape(-1, 3)
        material = np.array([material_index[w.material] for w in specs], dtype=np.int64)
        return cls(point, normal, velocity, material, [w.group for w in specs])


@dataclass
class FacetMesh:
    """Triangles with outward normals by vertex order, and each vertex's facets (CSR) for feature tests."""
    vertices: np.ndarray   # (nv, 3) reference positions
    triangles: np.ndarray  # (nf, 3) int64
    vf_start: np.ndarray   # (nv + 1,)
    vf_list: np.ndarray    # (3 nf,)
    material: np.ndarray   # (nf,) int64
    body: np.ndarray       # (nv,) int64: the moving body (its rigid motion) a vertex belongs to, -1 at rest
    group: list            # (nf,) group names

    @classmethod
    def build(cls, vertices: np.ndarray, triangles: np.ndarray, material=None, body=None,
              group=None) -> "FacetMesh":
        vertices = np.ascontiguousarray(vertices, dtype=float).reshape(-1, 3)
        triangles = np.ascontiguousarray(triangles, dtype=np.int64).reshape(-1, 3)
        owner = np.repeat(np.arange(len(triangles)), 3)
        corner = triangles.ravel()
        order = np.argsort(corner, kind="stable")
        vf_start = np.zeros(len(vertices) + 1, dtype=np.int64)
        np.add.at(vf_start, corner + 1, 1)
        nf = len(triangles)
        return cls(vertices, triangles, np.cumsum(vf_start), owner[order].astype(np.int64),
                   np.zeros(nf, np.int64) if material is None else np.asarray(material, dtype=np.int64),
                   np.full(len(vertices), -1, np.int64) if body is None else np.asarray(body, dtype=np.int64),
                   [""] * nf if group is None else list(group))

    @classmethod
    def empty(cls) -> "FacetMesh":
        return cls.build(np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64))

    @classmethod
    def concatenate(cls, meshes: list["FacetMesh"]) -> "FacetMesh":
        """One mesh of several; the first keeps its vertex numbering (the FE body's facets go first)."""
        meshes = [m for m in meshes if len(m.triangles)] or [cls.empty()]
        offsets = np.cumsum([0] + [len(m.vertices) for m in meshes])
        return cls.build(np.concatenate([m.vertices for m in meshes]),
                         np.concatenate([m.triangles + o for m, o in zip(meshes, offsets)]),
                         np.concatenate([m.material for m in meshes]),
                         np.concatenate([m.body for m in meshes]), sum((m.group for m in meshes), []))


class SurfaceError(ValueError):
    """A surface mesh file the DEM cannot use as facets; the message is one line for the user."""


def read_surface(path: str, scale: float = 1.0, offset=(0.0, 0.0, 0.0), flip: bool = False):
    """Vertices and triangles of a surface mesh file (meshio), duplicate vertices merged (STL repeats them).

    A facet of zero area (collinear corners, or corners that merge) has no normal, and two facets that run
    through their shared edge the same way have normals on opposite sides: a particle would be pushed into the
    body at one of them. Both are errors, naming the facet by its number in the file (from 0).
    """
    from cosim_common.meshfiles import MeshFileError, read
    if not Path(path).is_file():
        raise SurfaceError(f"surface mesh file {path!r} does not exist")
    try:
        mesh = read(path)
    except MeshFileError as exc:
        raise SurfaceError(f"cannot read surface mesh file {path!r}: {exc}") from None
    blocks = [c.data for c in mesh.cells if c.type == "triangle"]
    if not blocks:
        raise SurfaceError(f"surface mesh file {path!r} has no triangles (cell types: "
                           f"{', '.join(sorted({c.type for c in mesh.cells})) or 'none'})")
    tri = np.concatenate(blocks).astype(np.int64)
    pts = np.asarray(mesh.points, dtype=float)[:, :3] * scale + np.asarray(offset, dtype=float)
    if not np.all(np.isfinite(pts)):
        raise SurfaceError(f"surface mesh file {path!r} has non-finite coordinates")
    span = max(float(np.ptp(pts, axis=0).max()), 1e-300)
    keys = np.round(pts / (span * 1e-9)).astype(np.int64)
    _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first)
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    verts = pts[first[order]]
    tri = rank[inverse.ravel()[tri]]
    _check_facets(path, verts, tri)
    return verts, (tri[:, ::-1].copy() if flip else tri)


def _check_facets(path: str, verts: np.ndarray, tri: np.ndarray) -> None:
    a, b, c = verts[tri[:, 0]], verts[tri[:, 1]], verts[tri[:, 2]]
    twice_area = np.linalg.norm(np.cross(b - a, c - a), axis=1)
    longest = np.max([np.linalg.norm(e, axis=1) for e in (b - a, c - b, a - c)], axis=0)
    flat = np.flatnonzero(twice_area <= 1e-9 * longest ** 2)
    if len(flat):
        raise SurfaceError(f"surface mesh file {path!r}: {len(flat)} facets of zero area, the first is facet "
                           f"{flat[0]} (counting from 0)")
    # Each directed edge of a consistently oriented surface is run through once; the same direction twice
    # on an edge of two facets means one of them is flipped.
    directed = np.stack([tri, np.roll(tri, -1, axis=1)], axis=2).reshape(-1, 2)
    owner = np.repeat(np.arange(len(tri)), 3)
    undirected = np.sort(directed, axis=1)
    _, edge_id, count = np.unique(undirected, axis=0, return_inverse=True, return_counts=True)
    edge_id = edge_id.ravel()
    forward = directed[:, 0] < directed[:, 1]
    shared = count[edge_id] == 2
    order = np.argsort(edge_id, kind="stable")
    pairs = order[shared[order]].reshape(-1, 2)
    same = forward[pairs[:, 0]] == forward[pairs[:, 1]]
    if np.any(same):
        i, j = owner[pairs[np.argmax(same)]]
        raise SurfaceError(f"surface mesh file {path!r}: facets {i} and {j} have inconsistent orientation (they "
                           f"run through their shared edge the same way; {int(same.sum())} such edges)")
