"""Small DEM scenes built in memory for the kernel and validation tests (no processes)."""
from __future__ import annotations

import numpy as np

from cosim_common.scene import DemSpec, build
from cosim_common.scene.motion import MotionSpec
from dem_solver.shapes import FacetMesh
from dem_solver.solver import DemSolver


def plate(nx: int, ny: int, lo=(0.0, 0.0), hi=(1.0, 1.0), z: float = 0.0):
    """A flat facet plate of nx*ny squares, two triangles each, normals +z."""
    xs = np.linspace(lo[0], hi[0], nx + 1)
    ys = np.linspace(lo[1], hi[1], ny + 1)
    verts = np.array([[x, y, z] for y in ys for x in xs])
    tri = []
    for j in range(ny):
        for i in range(nx):
            a = j * (nx + 1) + i
            b, c, d = a + 1, a + nx + 2, a + nx + 1
            tri += [[a, b, c], [a, c, d]]
    return verts, np.array(tri, dtype=np.int64)


def solver(dem: dict, window: float, facets=None, contacts_output=False, fe_motion=None) -> DemSolver:
    """fe_motion: the facets' rigid motion (a `motion` table), as the FE body's `fem.motion`."""
    spec = build(DemSpec, dem, "dem")
    mesh = FacetMesh.build(*facets) if facets is not None else FacetMesh.empty()
    motion = build(MotionSpec, fe_motion, "fem.motion") if fe_motion is not None else None
    return DemSolver(spec, mesh, window, contacts_output, motion)


def sphere(radius, position, density=2600.0, velocity=(0.0, 0.0, 0.0), **extra):
    return {"radius": radius, "density": density, "position": list(position), "velocity": list(velocity), **extra}
