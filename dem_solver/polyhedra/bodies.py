"""The scene's polyhedra as bodies: shape, world placement and mass properties from a PolyhedronSpec."""
from __future__ import annotations

import functools
import math

import numpy as np

from cosim_common.scene.core import SceneError

from .shape import Polyhedron
from .voronoi import voronoi_polyhedron


@functools.lru_cache(maxsize=4096)
def _voronoi(size: tuple, aspect: float, seed: int) -> Polyhedron:
    stretch = np.array([aspect, 1.0 / math.sqrt(aspect), 1.0 / math.sqrt(aspect)])
    return voronoi_polyhedron(np.random.default_rng(seed), size=np.array(size) * stretch)


def shape_of(p, path: str = "dem.polyhedra") -> tuple[Polyhedron, np.ndarray, np.ndarray]:
    """(shape, centroid position, orientation quaternion) of one polyhedron spec."""
    if p.voronoi is not None:
        v = p.voronoi
        shape = _voronoi(tuple(v.size), v.aspect, v.seed)
    else:
        try:
            shape = Polyhedron.from_vertices(np.array(p.vertices, dtype=float))
        except Exception as exc:  # scipy's Qhull error for flat or degenerate point sets
            raise SceneError(f"{path}.vertices do not span a solid: {str(exc).splitlines()[0]}") from None
        if not shape.volume > 0.0:
            raise SceneError(f"{path}.vertices do not span a solid")
    pos = np.array(p.position if p.position is not None else shape.centroid, dtype=float)
    quat = shape.orientation.copy()
    if p.lowest_z is not None:
        pos[2] += p.lowest_z - shape.world_vertices(pos, quat)[:, 2].min()
    return shape, pos, quat


def shapes_of(dem) -> list[tuple[Polyhedron, np.ndarray, np.ndarray]]:
    return [shape_of(p, f"dem.polyhedra[{i}]") for i, p in enumerate(dem.polyhedra)]
