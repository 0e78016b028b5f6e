"""Convex polyhedron against an infinite rigid wall (the half-space behind a plane, normal towards the particles)."""
from numba import njit

from ..polyhedra.clip import CLIPPED, FIRST, UNCHANGED, clip, face_area_vector, load, volume_centroid


@njit(cache=True, nogil=True)
def overlap(ws, verts, face_start, face_index, point, normal, tol):
    """Part of the polyhedron behind the wall -> (volume, cx, cy, cz, area).

    The contact normal is the wall's normal (force on the polyhedron +F normal), the contact point the centroid
    of the part behind it, area the cut's area. No overlap gives zeros.
    """
    nx, ny, nz = normal[0], normal[1], normal[2]
    d = nx * point[0] + ny * point[1] + nz * point[2]
    lowest = 0.0
    for i in range(verts.shape[0]):
        s = verts[i, 0] * nx + verts[i, 1] * ny + verts[i, 2] * nz - d
        if i == 0 or s < lowest:
            lowest = s
    if lowest >= -tol:
        return 0.0, 0.0, 0.0, 0.0, 0.0
    nv, nf = load(ws, FIRST, verts, face_start, face_index)
    if nv < 0:
        return 0.0, 0.0, 0.0, 0.0, 0.0
    status, nv2, nf2 = clip(ws, 0, nv, nf, nx, ny, nz, d, 0, tol)
    if status == CLIPPED:
        buf, nv, nf = 1, nv2, nf2
    elif status == UNCHANGED:
        buf = 0  # wholly behind the wall
    else:
        return 0.0, 0.0, 0.0, 0.0, 0.0
    volume, cx, cy, cz = volume_centroid(ws, buf, nv, nf)
    if volume <= 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0
    area = 0.0
    for f in range(nf):
        if ws.ftag[buf, f] == 0 or ws.ftag[buf, f] == -2:
            ax, ay, az = face_area_vector(ws, buf, f)
            area += ax * nx + ay * ny + az * nz
    return volume, cx, cy, cz, area
