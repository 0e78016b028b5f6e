"""Spheres against oriented triangular facets (the tool surface).

Each facet has an outward side (its vertex order, counter-clockwise seen from outside) and a fixed depth
behind it: a sphere whose centre has crossed the plane, but not by more than the depth, is still pushed back
out along the facet normal, so a fast particle cannot tunnel through a thin plate.

A sphere touching an edge or a vertex shared by several facets of a surface gets one contact: an edge or
vertex contact counts only where it is a local minimum of the distance to the surface (no facet around that
feature is nearer), and then only for the lowest-numbered facet that reports it.
"""
import math

from numba import njit

from ..laws.linear import normal_force

FACE, EDGE_AB, EDGE_BC, EDGE_CA, VERTEX_A, VERTEX_B, VERTEX_C = 0, 1, 2, 3, 4, 5, 6


@njit(cache=True, nogil=True)
def closest_point(px, py, pz, ax, ay, az, bx, by, bz, cx, cy, cz):
    """Barycentric weights (wa, wb, wc) of the point of triangle abc nearest to p, and its feature."""
    abx, aby, abz = bx - ax, by - ay, bz - az
    acx, acy, acz = cx - ax, cy - ay, cz - az
    apx, apy, apz = px - ax, py - ay, pz - az
    d1 = abx * apx + aby * apy + abz * apz
    d2 = acx * apx + acy * apy + acz * apz
    if d1 <= 0.0 and d2 <= 0.0:
        return 1.0, 0.0, 0.0, VERTEX_A
    bpx, bpy, bpz = px - bx, py - by, pz - bz
    d3 = abx * bpx + aby * bpy + abz * bpz
    d4 = acx * bpx + acy * bpy + acz * bpz
    if d3 >= 0.0 and d4 <= d3:
        return 0.0, 1.0, 0.0, VERTEX_B
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        v = d1 / (d1 - d3)
        return 1.0 - v, v, 0.0, EDGE_AB
    cpx, cpy, cpz = px - cx, py - cy, pz - cz
    d5 = abx * cpx + aby * cpy + abz * cpz
    d6 = acx * cpx + acy * cpy + acz * cpz
    if d6 >= 0.0 and d5 <= d6:
        return 0.0, 0.0, 1.0, VERTEX_C
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        w = d2 / (d2 - d6)
        return 1.0 - w, 0.0, w, EDGE_CA
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        w = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        return 0.0, 1.0 - w, w, EDGE_BC
    denom = 1.0 / (va + vb + vc)
    v = vb * denom
    w = vc * denom
    return 1.0 - v - w, v, w, FACE


@njit(cache=True, nogil=True)
def _distance(p, verts, tri, f):
    a, b, c = tri[f, 0], tri[f, 1], tri[f, 2]
    wa, wb, wc, _ = closest_point(p[0], p[1], p[2], verts[a, 0], verts[a, 1], verts[a, 2],
                                  verts[b, 0], verts[b, 1], verts[b, 2], verts[c, 0], verts[c, 1], verts[c, 2])
    dx = p[0] - (wa * verts[a, 0] + wb * verts[b, 0] + wc * verts[c, 0])
    dy = p[1] - (wa * verts[a, 1] + wb * verts[b, 1] + wc * verts[c, 1])
    dz = p[2] - (wa * verts[a, 2] + wb * verts[b, 2] + wc * verts[c, 2])
    return math.sqrt(dx * dx + dy * dy + dz * dz)


@njit(cache=True, nogil=True)
def _owns_feature(p, dist, f, feature, verts, tri, vf_start, vf_list):
    """True where facet f's edge/vertex contact is the surface's one contact for that feature."""
    if feature >= VERTEX_A:
        v0 = tri[f, feature - VERTEX_A]
        v1 = -1
    else:
        v0 = tri[f, feature - EDGE_AB]
        v1 = tri[f, (feature - EDGE_AB + 1) % 3]
    tol = 1e-12 * (dist + 1e-300) + 1e-15
    for slot in range(vf_start[v0], vf_start[v0 + 1]):
        g = vf_list[slot]
        if g == f:
            continue
        if v1 >= 0 and tri[g, 0] != v1 and tri[g, 1] != v1 and tri[g, 2] != v1:
            continue
        dg = _distance(p, verts, tri, g)
        if dg < dist - tol or (dg <= dist + tol and g < f):
            return False
    return True


@njit(cache=True, nogil=True)
def add_forces(pos, vel, radius, mass, verts, vert_vel, tri, vf_start, vf_list, depth,
               stiffness, damping_ratio, force, vertex_force):
    """Adds sphere-facet contact forces to the spheres and their reactions to the facet vertices."""
    nf = tri.shape[0]
    for i in range(pos.shape[0]):
        r = radius[i]
        p = pos[i]
        for f in range(nf):
            a, b, c = tri[f, 0], tri[f, 1], tri[f, 2]
            lo_x = min(verts[a, 0], verts[b, 0], verts[c, 0])
            hi_x = max(verts[a, 0], verts[b, 0], verts[c, 0])
            lo_y = min(verts[a, 1], verts[b, 1], verts[c, 1])
            hi_y = max(verts[a, 1], verts[b, 1], verts[c, 1])
            lo_z = min(verts[a, 2], verts[b, 2], verts[c, 2])
            hi_z = max(verts[a, 2], verts[b, 2], verts[c, 2])
            reach = max(r, depth)
            if (p[0] < lo_x - reach or p[0] > hi_x + reach or p[1] < lo_y - reach or p[1] > hi_y + reach
                    or p[2] < lo_z - reach or p[2] > hi_z + reach):
                continue
            e1x, e1y, e1z = verts[b, 0] - verts[a, 0], verts[b, 1] - verts[a, 1], verts[b, 2] - verts[a, 2]
            e2x, e2y, e2z = verts[c, 0] - verts[a, 0], verts[c, 1] - verts[a, 1], verts[c, 2] - verts[a, 2]
            nx = e1y * e2z - e1z * e2y
            ny = e1z * e2x - e1x * e2z
            nz = e1x * e2y - e1y * e2x
            nlen = math.sqrt(nx * nx + ny * ny + nz * nz)
            nx, ny, nz = nx / nlen, ny / nlen, nz / nlen
            height = (p[0] - verts[a, 0]) * nx + (p[1] - verts[a, 1]) * ny + (p[2] - verts[a, 2]) * nz
            if height >= r or height <= -depth:
                continue
            wa, wb, wc, feature = closest_point(p[0], p[1], p[2], verts[a, 0], verts[a, 1], verts[a, 2],
                                                verts[b, 0], verts[b, 1], verts[b, 2],
                                                verts[c, 0], verts[c, 1], verts[c, 2])
            if feature == FACE:
                overlap = r - height
                cnx, cny, cnz = nx, ny, nz
            else:
                if height < 0.0:
                    continue
                dx = p[0] - (wa * verts[a, 0] + wb * verts[b, 0] + wc * verts[c, 0])
                dy = p[1] - (wa * verts[a, 1] + wb * verts[b, 1] + wc * verts[c, 1])
                dz = p[2] - (wa * verts[a, 2] + wb * verts[b, 2] + wc * verts[c, 2])
                dist = math.sqrt(dx * dx + dy * dy + dz * dz)
                overlap = r - dist
                if overlap <= 0.0 or not _owns_feature(p, dist, f, feature, verts, tri, vf_start, vf_list):
                    continue
                if dist > 0.0:
                    cnx, cny, cnz = dx / dist, dy / dist, dz / dist
                else:
                    cnx, cny, cnz = nx, ny, nz
            wvx = wa * vert_vel[a, 0] + wb * vert_vel[b, 0] + wc * vert_vel[c, 0]
            wvy = wa * vert_vel[a, 1] + wb * vert_vel[b, 1] + wc * vert_vel[c, 1]
            wvz = wa * vert_vel[a, 2] + wb * vert_vel[b, 2] + wc * vert_vel[c, 2]
            rate = -((vel[i, 0] - wvx) * cnx + (vel[i, 1] - wvy) * cny + (vel[i, 2] - wvz) * cnz)
            fn = normal_force(overlap, rate, stiffness, damping_ratio, mass[i])
            fx, fy, fz = fn * cnx, fn * cny, fn * cnz
            force[i, 0] += fx
            force[i, 1] += fy
            force[i, 2] += fz
            vertex_force[a, 0] -= wa * fx
            vertex_force[a, 1] -= wa * fy
            vertex_force[a, 2] -= wa * fz
            vertex_force[b, 0] -= wb * fx
            vertex_force[b, 1] -= wb * fy
            vertex_force[b, 2] -= wb * fz
            vertex_force[c, 0] -= wc * fx
            vertex_force[c, 1] -= wc * fy
            vertex_force[c, 2] -= wc * fz
