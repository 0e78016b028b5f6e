"""Convex polyhedron against a sphere.

The common volume is taken as the spherical cap cut off by the tangent plane at the polyhedron's point nearest
the sphere centre, of height h = R - distance (R + depth when the centre is inside): exact while the sphere
crosses one face away from its edges, an overestimate at edges and corners, and continuous everywhere (the
distance to a convex body is). Its centroid, on the axis through the centre, is the contact point.
"""
import math

from numba import njit


@njit(cache=True, nogil=True)
def _segment_distance2(px, py, pz, ax, ay, az, bx, by, bz):
    ex, ey, ez = bx - ax, by - ay, bz - az
    len2 = ex * ex + ey * ey + ez * ez
    t = 0.0
    if len2 > 0.0:
        t = ((px - ax) * ex + (py - ay) * ey + (pz - az) * ez) / len2
        t = min(1.0, max(0.0, t))
    dx, dy, dz = px - ax - t * ex, py - ay - t * ey, pz - az - t * ez
    return dx * dx + dy * dy + dz * dz, ax + t * ex, ay + t * ey, az + t * ez


@njit(cache=True, nogil=True)
def overlap(verts, face_start, face_index, normals, offsets, centre, radius):
    """-> (volume, cx, cy, cz, nx, ny, nz): n out of the sphere into the polyhedron (force on the polyhedron
    +F n, on the sphere -F n). No overlap gives zeros."""
    px, py, pz = centre[0], centre[1], centre[2]
    best_face = 0
    highest = -math.inf
    for f in range(normals.shape[0]):
        s = normals[f, 0] * px + normals[f, 1] * py + normals[f, 2] * pz - offsets[f]
        if s > highest:
            highest = s
            best_face = f
    if highest >= radius:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    if highest <= 0.0:
        h = radius - highest
        nx, ny, nz = -normals[best_face, 0], -normals[best_face, 1], -normals[best_face, 2]
    else:
        best2 = math.inf
        qx, qy, qz = px, py, pz
        for f in range(normals.shape[0]):
            fnx, fny, fnz = normals[f, 0], normals[f, 1], normals[f, 2]
            s = fnx * px + fny * py + fnz * pz - offsets[f]
            if s <= 0.0 or s * s >= best2:
                continue
            a0 = face_start[f]
            a1 = face_start[f + 1]
            inside = True
            for p in range(a0, a1):
                i = face_index[p]
                j = face_index[p + 1] if p + 1 < a1 else face_index[a0]
                ex = verts[j, 0] - verts[i, 0]
                ey = verts[j, 1] - verts[i, 1]
                ez = verts[j, 2] - verts[i, 2]
                ox = ey * fnz - ez * fny
                oy = ez * fnx - ex * fnz
                oz = ex * fny - ey * fnx
                if (px - verts[i, 0]) * ox + (py - verts[i, 1]) * oy + (pz - verts[i, 2]) * oz > 0.0:
                    inside = False
                    break
            if inside:
                best2 = s * s
                qx, qy, qz = px - s * fnx, py - s * fny, pz - s * fnz
                continue
            for p in range(a0, a1):
                i = face_index[p]
                j = face_index[p + 1] if p + 1 < a1 else face_index[a0]
                d2, sx, sy, sz = _segment_distance2(px, py, pz, verts[i, 0], verts[i, 1], verts[i, 2],
                                                    verts[j, 0], verts[j, 1], verts[j, 2])
                if d2 < best2:
                    best2 = d2
                    qx, qy, qz = sx, sy, sz
        dist = math.sqrt(best2)
        if dist >= radius:
            return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
        h = radius - dist
        if dist > 1e-12 * radius:
            nx, ny, nz = (qx - px) / dist, (qy - py) / dist, (qz - pz) / dist
        else:
            nx, ny, nz = -normals[best_face, 0], -normals[best_face, 1], -normals[best_face, 2]
    h = min(h, 2.0 * radius)
    volume = math.pi * h * h * (3.0 * radius - h) / 3.0
    if volume <= 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    axial = 3.0 * (2.0 * radius - h) ** 2 / (4.0 * (3.0 * radius - h))
    return volume, px + axial * nx, py + axial * ny, pz + axial * nz, nx, ny, nz
