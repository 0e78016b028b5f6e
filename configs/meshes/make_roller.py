"""Writes roller.stl, the rigid roller of configs/roller.toml (numpy and meshio only):

    python configs/meshes/make_roller.py

A closed cylinder of radius RADIUS and width WIDTH, its axis along y through the origin (the scene places and
turns it), its mantle cut into SEGMENTS flat strips of two triangles each and its ends into fans; every normal
points out of the roller. Metres.
"""
from __future__ import annotations

from pathlib import Path

import meshio
import numpy as np

RADIUS = 0.06
WIDTH = 0.12
SEGMENTS = 48


def roller() -> tuple[np.ndarray, np.ndarray]:
    angle = np.linspace(0.0, 2.0 * np.pi, SEGMENTS, endpoint=False)
    ring = np.c_[RADIUS * np.cos(angle), np.zeros(SEGMENTS), RADIUS * np.sin(angle)]
    near, far = ring + [0.0, -WIDTH / 2, 0.0], ring + [0.0, WIDTH / 2, 0.0]
    points = np.vstack([near, far, [[0.0, -WIDTH / 2, 0.0], [0.0, WIDTH / 2, 0.0]]])
    i = np.arange(SEGMENTS)
    j = (i + 1) % SEGMENTS
    n = SEGMENTS
    mantle = np.vstack([np.c_[i, j, n + j], np.c_[i, n + j, n + i]])
    ends = np.vstack([np.c_[np.full(n, 2 * n), j, i], np.c_[np.full(n, 2 * n + 1), n + i, n + j]])
    triangles = np.vstack([mantle, ends])
    # outward: each normal away from the axis (mantle) or along +-y (ends)
    a, b, c = (points[triangles[:, k]] for k in range(3))
    normal = np.cross(b - a, c - a)
    centre = (a + b + c) / 3.0
    on_end = (np.abs(centre[:, 1]) > WIDTH / 2 - 1e-12)[:, None]
    away = np.where(on_end, centre * [0.0, 1.0, 0.0], centre * [1.0, 0.0, 1.0])
    inward = np.einsum("ij,ij->i", normal, away) < 0.0
    triangles[inward] = triangles[inward][:, [0, 2, 1]]
    return points, triangles


def main() -> None:
    points, triangles = roller()
    path = Path(__file__).with_name("roller.stl")
    meshio.write(path, meshio.Mesh(points, [("triangle", triangles)]), binary=True)
    print(f"{path}: {len(points)} points, {len(triangles)} triangles")


if __name__ == "__main__":
    main()
