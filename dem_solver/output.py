"""DEM result files: particles as a VTU point cloud, the facets as a triangle mesh with their forces."""
from __future__ import annotations

import meshio
import numpy as np


def write_particles(path, spheres) -> None:
    n = len(spheres.radius)
    cells = [("vertex", np.arange(n, dtype=np.int64).reshape(-1, 1))]
    meshio.write(path, meshio.Mesh(spheres.pos, cells, point_data={
        "velocity": spheres.vel, "radius": spheres.radius, "mass": spheres.mass}))


def write_facets(path, positions, triangles, vertex_force) -> None:
    meshio.write(path, meshio.Mesh(positions, [("triangle", triangles)], point_data={"force": vertex_force}))
