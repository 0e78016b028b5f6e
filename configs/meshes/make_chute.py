"""Writes the surfaces of configs/chute.toml as STL files (numpy and meshio only):

    python configs/meshes/make_chute.py

- chute.stl: a straight trough inclined at ANGLE, its lip at (LIP_X, LIP_Z) just before the plate's edge x = 0;
  floor, two side walls and a back wall at the upper end, every normal facing the inside of the trough.
- plate_facets.stl: the DEM's facets of the FE plate's top face (z = 0, 0.3 x 0.2 m): a 7 x 5 grid of squares
  cut along the other diagonal than the FE block's 15 x 10 grid, so the two surfaces do not match (no DEM
  vertex but the corners lies on an FE node) and the coupling maps them by projection.
Metres.
"""
from __future__ import annotations

from pathlib import Path

import meshio
import numpy as np

ANGLE = np.radians(35.0)
LENGTH = 0.3                  # along the slope
LIP_X, LIP_Z = -0.01, 0.06
Y_MIN, Y_MAX = 0.06, 0.14     # the trough's inner width
SIDE = 0.04                   # side wall height
SEGMENTS = 6                  # along the slope
PLATE = (0.3, 0.2)
PLATE_GRID = (7, 5)


def chute() -> tuple[np.ndarray, np.ndarray]:
    down = np.array([np.cos(ANGLE), 0.0, -np.sin(ANGLE)])          # down the slope
    up_normal = np.array([np.sin(ANGLE), 0.0, np.cos(ANGLE)])      # the floor's normal, into the trough
    lip = np.array([LIP_X, 0.0, LIP_Z])
    s = np.linspace(-LENGTH, 0.0, SEGMENTS + 1)
    points, quads = [], []

    def add(p):
        points.append(p)
        return len(points) - 1

    # rows of 4 points across the trough at each station: side top (y min), floor (y min), floor (y max),
    # side top (y max)
    rows = []
    for si in s:
        base = lip + si * down
        rows.append([add(base + [0, Y_MIN, 0] + SIDE * up_normal), add(base + [0, Y_MIN, 0]),
                     add(base + [0, Y_MAX, 0]), add(base + [0, Y_MAX, 0] + SIDE * up_normal)])
    y = np.array([0.0, 1.0, 0.0])
    for a, b in zip(rows[:-1], rows[1:]):
        quads.append(((a[1], b[1], b[2], a[2]), up_normal))     # floor
        quads.append(((a[0], b[0], b[1], a[1]), y))             # side at y min
        quads.append(((a[2], b[2], b[3], a[3]), -y))            # side at y max
    top = rows[0]
    quads.append(((top[0], top[1], top[2], top[3]), down))      # back wall at the upper end
    points = np.array(points)
    tri, wanted = [], []
    for (a, b, c, d), normal in quads:
        tri += [(a, b, c), (a, c, d)]
        wanted += [normal, normal]
    return points, _oriented(points, np.array(tri, dtype=np.int64), np.array(wanted))


def _oriented(points: np.ndarray, tri: np.ndarray, wanted: np.ndarray) -> np.ndarray:
    """Each triangle's vertex order turned so that its normal faces the wanted side (the particles')."""
    n = np.cross(points[tri[:, 1]] - points[tri[:, 0]], points[tri[:, 2]] - points[tri[:, 0]])
    flip = np.einsum("ij,ij->i", n, wanted) < 0
    tri = tri.copy()
    tri[flip, 1], tri[flip, 2] = tri[flip, 2].copy(), tri[flip, 1].copy()
    return tri


def plate_facets() -> tuple[np.ndarray, np.ndarray]:
    nx, ny = PLATE_GRID
    xs, ys = np.linspace(0.0, PLATE[0], nx + 1), np.linspace(0.0, PLATE[1], ny + 1)
    points = np.array([[x, y, 0.0] for y in ys for x in xs])
    tri = []
    for j in range(ny):
        for i in range(nx):
            a = j * (nx + 1) + i
            b, c, d = a + 1, a + nx + 2, a + nx + 1
            tri += [(a, b, d), (b, c, d)]             # diagonal b-d (the FE block cuts along a-c)
    return points, np.array(tri, dtype=np.int64)


def main() -> None:
    here = Path(__file__).parent
    for name, (points, tri) in (("chute.stl", chute()), ("plate_facets.stl", plate_facets())):
        meshio.write(here / name, meshio.Mesh(points, [("triangle", tri)]), binary=True)
        print(f"{here / name}: {len(points)} vertices, {len(tri)} triangles")


if __name__ == "__main__":
    main()
