"""Random convex grains: the Voronoi cell of a central nucleus among random neighbours."""
from __future__ import annotations

import numpy as np

from .clip import CLIPPED, FIRST, clip_by_planes, load, make_workspace
from .rotation import matrix_from_quaternion, random_quaternion
from .shape import Polyhedron

_BOX_VERTICES = np.array([[x, y, z] for z in (-1.0, 1.0) for y in (-1.0, 1.0) for x in (-1.0, 1.0)])
_BOX_FACES = np.array([[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]])


def voronoi_polyhedron(rng: np.random.Generator, size=0.1, n_neighbours: int = 40,
                       min_spacing: float = 0.45) -> Polyhedron:
    """A random convex polyhedron whose bounding box (world axes) is `size` (a length, or three lengths for an
    aspect ratio), reproducible from the generator's state.

    Nuclei are drawn uniformly in [-1, 1]^3 at least `min_spacing` from each other and from the central nucleus
    at the origin (rejection sampling); the grain is the central cell, randomly rotated, then scaled along the
    world axes to the requested box, which keeps it convex.
    """
    size = np.broadcast_to(np.asarray(size, dtype=float), (3,))
    nuclei = np.zeros((n_neighbours + 1, 3))
    count = 1
    attempts = 0
    while count <= n_neighbours and attempts < 100_000:
        attempts += 1
        p = rng.uniform(-1.0, 1.0, 3)
        if np.linalg.norm(nuclei[:count] - p, axis=1).min() >= min_spacing:
            nuclei[count] = p
            count += 1
    others = nuclei[1:count]
    normals = others / np.linalg.norm(others, axis=1, keepdims=True)
    offsets = 0.5 * np.linalg.norm(others, axis=1)
    ws = make_workspace(1024, 512)
    face_start = np.concatenate([[0], np.cumsum([4] * 6)]).astype(np.int64)
    nv, nf = load(ws, FIRST, _BOX_VERTICES, face_start, _BOX_FACES.ravel().astype(np.int64))
    status, buf, nv, nf = clip_by_planes(ws, nv, nf, normals, offsets, 1e-12)
    if status != CLIPPED:
        raise RuntimeError("Voronoi cell could not be built")
    cell = ws.vx[buf, :nv].copy()
    cell = cell @ matrix_from_quaternion(random_quaternion(rng)).T
    lo, hi = cell.min(axis=0), cell.max(axis=0)
    cell = (cell - 0.5 * (lo + hi)) / (hi - lo) * size
    return Polyhedron.from_vertices(cell)
