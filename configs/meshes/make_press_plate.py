"""Writes press_plate.stl, the DEM's facets of configs/press.toml's plate as a mesh of their own:

    python configs/meshes/make_press_plate.py

The 200 corner triangles of the FE block's top face at fem.refine = 0 (10 x 10 squares of 30 mm, two triangles
each), as the DEM takes them from the FE body. With `dem.facet_mesh.file = "meshes/press_plate.stl"` the DEM
sees the same plate whatever `fem.refine` is, so a refinement study of the press loads every FE mesh with the
same contacts (README, the press's FE convergence). Metres.
"""
from __future__ import annotations

import tomllib
from pathlib import Path

import meshio
import numpy as np

from cosim_common.scene import FemSpec, build
from fem_solver import mesh as meshing


def press_plate() -> tuple[np.ndarray, np.ndarray]:
    scene = tomllib.loads((Path(__file__).parents[1] / "press.toml").read_text())
    fem = build(FemSpec, scene["fem"], "fem")
    body = meshing.build_mesh(fem.mesh, 0)
    facets = meshing.select_facets(body, fem.interface, fem.boundaries)
    corners = body.mesh.facets[:, facets].T
    nodes, tri = np.unique(corners, return_inverse=True)
    points = body.mesh.p.T[nodes]
    tri = tri.reshape(-1, 3)
    n = np.cross(points[tri[:, 1]] - points[tri[:, 0]], points[tri[:, 2]] - points[tri[:, 0]])
    flip = n[:, 2] < 0                                   # normals up, towards the rock
    tri[flip, 1], tri[flip, 2] = tri[flip, 2].copy(), tri[flip, 1].copy()
    return points, tri


def main() -> None:
    path = Path(__file__).parent / "press_plate.stl"
    points, tri = press_plate()
    meshio.write(path, meshio.Mesh(points, [("triangle", tri)]), binary=True)
    print(f"{path}: {len(points)} vertices, {len(tri)} triangles")


if __name__ == "__main__":
    main()
