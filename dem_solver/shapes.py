"""The DEM's bodies as arrays: spheres, infinite walls, and oriented facet meshes."""
from __future__ import annotations

import math
from dataclasses import dataclass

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
    velocity: np.ndarray   # (nv, 3) prescribed (kinematic) vertex velocity
    group: list            # (nf,) group names

    @classmethod
    def build(cls, vertices: np.ndarray, triangles: np.ndarray, material=None, velocity=None,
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
                   np.zeros_like(vertices) if velocity is None else np.asarray(velocity, dtype=float),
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
                         np.concatenate([m.velocity for m in meshes]), sum((m.group for m in meshes), []))


def read_surface(path: str, scale: float = 1.0, offset=(0.0, 0.0, 0.0), flip: bool = False):
    """Vertices and triangles of a surface mesh file (meshio), duplicate vertices merged (STL repeats them)."""
    import meshio
    mesh = meshio.read(path)
    tri = np.concatenate([c.data for c in mesh.cells if c.type == "triangle"]).astype(np.int64)
    pts = np.asarray(mesh.points, dtype=float)[:, :3] * scale + np.asarray(offset, dtype=float)
    span = max(float(np.ptp(pts, axis=0).max()), 1e-300)
    keys = np.round(pts / (span * 1e-9)).astype(np.int64)
    _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first)
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    verts = pts[first[order]]
    tri = rank[inverse.ravel()[tri]]
    tri = tri[(tri[:, 0] != tri[:, 1]) & (tri[:, 1] != tri[:, 2]) & (tri[:, 0] != tri[:, 2])]
    return verts, (tri[:, ::-1].copy() if flip else tri)
