"""Writes tine.msh: a curved tine shank of 10-node-ready linear tetrahedra with two Gmsh physical surfaces.

    python configs/meshes/make_tine.py

The shank is a plate of thickness H and width B whose centre line (in the x-z plane) runs straight down from
the mount at z = TOP for L_STRAIGHT, then bends forward (+x, the direction of travel) on an arc of radius R
through ANGLE, ending in a flat toe. Structured: the (along, through, across) grid of hexahedra is mapped onto
the curved shank and each hexahedron cut into 6 tetrahedra (Kuhn: fem_solver.mesh.block_tets), so the mesh is
conforming and the script needs no Gmsh. Physical surfaces: "mount" (the top face, clamped to the frame) and
"skin" (every other boundary face: the coupling surface); physical volume "tine". Metres, world position at
the start of the scene configs/tine_in_soil.toml.
"""
from __future__ import annotations

from pathlib import Path

import meshio
import numpy as np

from fem_solver.mesh import block_tets, positive_mesh

H, B = 0.012, 0.04                 # thickness (x at the top), width (y)
TOP, L_STRAIGHT = 0.185, 0.12      # z of the mount, length of the straight part
R, ANGLE = 0.06, np.radians(50.0)  # bend radius of the centre line, bend angle
X0, Y0 = -0.05, 0.06               # the centre line's x at the top, the shank's mid-width y
N_STRAIGHT, N_ARC, N_THROUGH, N_ACROSS = 12, 8, 2, 4


def centre_line(s: np.ndarray):
    """Point (x, z) and unit in-plane normal (forward side) at arc length s from the mount."""
    theta = np.clip((s - L_STRAIGHT) / R, 0.0, None)
    straight = s <= L_STRAIGHT
    x = np.where(straight, X0, X0 + R - R * np.cos(theta))
    z = np.where(straight, TOP - s, TOP - L_STRAIGHT - R * np.sin(theta))
    return x, z, np.cos(theta), np.sin(theta)


def tetrahedra():
    s = np.concatenate([np.linspace(0.0, L_STRAIGHT, N_STRAIGHT + 1),
                        L_STRAIGHT + R * ANGLE * np.linspace(0.0, 1.0, N_ARC + 1)[1:]])
    t = np.linspace(-H / 2, H / 2, N_THROUGH + 1)
    w = np.linspace(Y0 - B / 2, Y0 + B / 2, N_ACROSS + 1)
    # the block of the grid's (along, through, across) indices, its corners moved onto the shank
    cells = [len(s) - 1, len(t) - 1, len(w) - 1]
    grid = block_tets(cells, cells, [0, 0, 0])
    i, j, k = np.rint(grid.p).astype(int)
    x, z, nx, nz = centre_line(s[i])
    points = np.column_stack([x + t[j] * nx, w[k], z + t[j] * nz])
    return points, positive_mesh(points.T, grid.t).t.T


def boundary(tets: np.ndarray) -> np.ndarray:
    """Triangles that belong to one tetrahedron only."""
    faces = np.vstack([tets[:, [0, 1, 2]], tets[:, [0, 1, 3]], tets[:, [0, 2, 3]], tets[:, [1, 2, 3]]])
    _, index, count = np.unique(np.sort(faces, axis=1), axis=0, return_index=True, return_counts=True)
    return faces[index[count == 1]]


def main() -> None:
    points, tets = tetrahedra()
    faces = boundary(tets)
    on_mount = np.all(np.abs(points[faces, 2] - TOP) < 1e-9, axis=1)
    mount, skin = faces[on_mount], faces[~on_mount]
    cells = [("triangle", mount), ("triangle", skin), ("tetra", tets)]
    tags = [np.full(len(mount), 1), np.full(len(skin), 2), np.full(len(tets), 3)]
    mesh = meshio.Mesh(points, cells, cell_data={"gmsh:physical": tags, "gmsh:geometrical": tags},
                       field_data={"mount": np.array([1, 2]), "skin": np.array([2, 2]), "tine": np.array([3, 3])})
    path = Path(__file__).with_name("tine.msh")
    meshio.write(path, mesh, file_format="gmsh22", binary=False)
    print(f"{path}: {len(points)} nodes, {len(tets)} tetrahedra, {len(mount)} mount and {len(skin)} skin "
          f"triangles")


if __name__ == "__main__":
    main()
