"""The DEM's bodies as arrays: spheres, infinite walls, and oriented facet meshes."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass
class Spheres:
    pos: np.ndarray        # (n, 3) m
    vel: np.ndarray        # (n, 3) m/s
    radius: np.ndarray     # (n,) m
    mass: np.ndarray       # (n,) kg

    @classmethod
    def from_specs(cls, specs) -> "Spheres":
        radius = np.array([s.radius for s in specs], dtype=float)
        density = np.array([s.density for s in specs], dtype=float)
        return cls(pos=np.array([s.position for s in specs], dtype=float),
                   vel=np.array([s.velocity for s in specs], dtype=float),
                   radius=radius, mass=4.0 / 3.0 * math.pi * radius ** 3 * density)

    @property
    def inv_mass(self) -> np.ndarray:
        return 1.0 / self.mass

    def kinetic_energy(self) -> float:
        return float(0.5 * np.sum(self.mass * np.einsum("ij,ij->i", self.vel, self.vel)))


@dataclass
class Walls:
    point: np.ndarray      # (n, 3)
    normal: np.ndarray     # (n, 3) unit, towards the particles

    @classmethod
    def from_specs(cls, specs) -> "Walls":
        point = np.array([w.point for w in specs], dtype=float).reshape(-1, 3)
        normal = np.array([w.normal for w in specs], dtype=float).reshape(-1, 3)
        normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-300)
        return cls(point, normal)


@dataclass
class FacetMesh:
    """Triangles with outward normals by vertex order, and each vertex's facets (CSR) for feature tests."""
    vertices: np.ndarray   # (nv, 3) reference positions
    triangles: np.ndarray  # (nf, 3) int64
    vf_start: np.ndarray   # (nv + 1,)
    vf_list: np.ndarray    # (3 nf,)

    @classmethod
    def build(cls, vertices: np.ndarray, triangles: np.ndarray) -> "FacetMesh":
        vertices = np.ascontiguousarray(vertices, dtype=float).reshape(-1, 3)
        triangles = np.ascontiguousarray(triangles, dtype=np.int64).reshape(-1, 3)
        owner = np.repeat(np.arange(len(triangles)), 3)
        corner = triangles.ravel()
        order = np.argsort(corner, kind="stable")
        vf_start = np.zeros(len(vertices) + 1, dtype=np.int64)
        np.add.at(vf_start, corner + 1, 1)
        return cls(vertices, triangles, np.cumsum(vf_start), owner[order].astype(np.int64))

    @classmethod
    def empty(cls) -> "FacetMesh":
        return cls.build(np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64))
