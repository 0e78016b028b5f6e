"""Convex polyhedron against oriented facets, each a triangle with a fixed depth of material behind it.

A facet is the convex region under its triangle: below the top plane (the triangle's plane, normal outward by
vertex order), above a bottom plane `depth` behind it, and inside three side planes, each through one edge and
that edge's direction `edge_dir` (the facet normal, or on a mesh the mean normal of the two facets sharing the
edge, so that neighbouring facets share their side plane exactly and partition the layer under the surface:
on a flat plate the overlaps over all facets add up to the volume under the plate, however it is cut into
triangles). The side is fixed by the facet's orientation, never by where the particle is, so a particle whose
centre crosses the plane is still pushed out (no tunnelling).

Planes per facet: 0 top, 1 bottom, 2..4 the sides of edges (a, b), (b, c), (c, a).
"""
import numpy as np
from numba import njit

from ..laws.table import KN, KS, MU
from ..laws.volumetric import contact_force, reset_history
from ..polyhedra.clip import (CLIPPED, EMPTY, FIRST, clip_by_plane_range, clip_by_planes, copy_polytope, face_area_vector,
                              load, make_workspace, volume_centroid)

TOP = 0
PLANES_PER_FACET = 5


@njit(cache=True, nogil=True)
def facet_planes(verts, tri, edge_dir, depth, normals, offsets):
    """Fills normals (nf, 5, 3) and offsets (nf, 5) of every facet's region, from its current vertices."""
    for f in range(tri.shape[0]):
        a, b, c = tri[f, 0], tri[f, 1], tri[f, 2]
        e1x, e1y, e1z = verts[b, 0] - verts[a, 0], verts[b, 1] - verts[a, 1], verts[b, 2] - verts[a, 2]
        e2x, e2y, e2z = verts[c, 0] - verts[a, 0], verts[c, 1] - verts[a, 1], verts[c, 2] - verts[a, 2]
        nx = e1y * e2z - e1z * e2y
        ny = e1z * e2x - e1x * e2z
        nz = e1x * e2y - e1y * e2x
        length = (nx * nx + ny * ny + nz * nz) ** 0.5
        nx, ny, nz = nx / length, ny / length, nz / length
        top = nx * verts[a, 0] + ny * verts[a, 1] + nz * verts[a, 2]
        normals[f, 0, 0], normals[f, 0, 1], normals[f, 0, 2] = nx, ny, nz
        offsets[f, 0] = top
        normals[f, 1, 0], normals[f, 1, 1], normals[f, 1, 2] = -nx, -ny, -nz
        offsets[f, 1] = depth - top
        for e in range(3):
            p = tri[f, e]
            q = tri[f, (e + 1) % 3]
            ex, ey, ez = verts[q, 0] - verts[p, 0], verts[q, 1] - verts[p, 1], verts[q, 2] - verts[p, 2]
            dx, dy, dz = edge_dir[f, e, 0], edge_dir[f, e, 1], edge_dir[f, e, 2]
            sx = ey * dz - ez * dy
            sy = ez * dx - ex * dz
            sz = ex * dy - ey * dx
            length = (sx * sx + sy * sy + sz * sz) ** 0.5
            sx, sy, sz = sx / length, sy / length, sz / length
            normals[f, 2 + e, 0], normals[f, 2 + e, 1], normals[f, 2 + e, 2] = sx, sy, sz
            offsets[f, 2 + e] = sx * verts[p, 0] + sy * verts[p, 1] + sz * verts[p, 2]


def edge_directions(verts: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """(nf, 3, 3): per facet edge, the mean unit normal of the facets sharing it (its own normal on a border)."""
    e1 = verts[tri[:, 1]] - verts[tri[:, 0]]
    e2 = verts[tri[:, 2]] - verts[tri[:, 0]]
    n = np.cross(e1, e2)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    sums: dict[tuple[int, int], np.ndarray] = {}
    for f, t in enumerate(tri):
        for e in range(3):
            key = tuple(sorted((int(t[e]), int(t[(e + 1) % 3]))))
            sums[key] = sums.get(key, 0.0) + n[f]
    out = np.empty((len(tri), 3, 3))
    for f, t in enumerate(tri):
        for e in range(3):
            s = sums[tuple(sorted((int(t[e]), int(t[(e + 1) % 3]))))]
            out[f, e] = s / np.linalg.norm(s)
    return out


@njit(cache=True, nogil=True)
def overlap(ws, verts, face_start, face_index, normals, offsets, tol, footprint):
    """The polyhedron's part inside one facet region (normals (5, 3), offsets (5,) from facet_planes).

    Returns (volume, cx, cy, cz, area, n_footprint): the force acts along the facet normal normals[0] at the
    centroid (cx, cy, cz); footprint[:n_footprint] (rows of xyz) is the polygon where the overlap meets the facet
    plane, counter-clockwise about the outward normal, and area its area. No overlap gives zeros.
    """
    nv, nf = load(ws, FIRST, verts, face_start, face_index)
    if nv < 0:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0
    status, buf, nv, nf = clip_by_planes(ws, nv, nf, normals, offsets, tol)
    if status != CLIPPED:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0
    return _measure(ws, buf, nv, nf, normals, footprint)


@njit(cache=True, nogil=True, inline="always")
def _measure(ws, buf, nv, nf, normals, footprint):
    """overlap's results from the clipped part in buffer `buf`."""
    volume, cx, cy, cz = volume_centroid(ws, buf, nv, nf)
    if volume <= 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0
    area = 0.0
    count = 0
    for f in range(nf):
        tag = ws.ftag[buf, f]
        if tag != TOP and tag != -2 - TOP:
            continue
        ax, ay, az = face_area_vector(ws, buf, f)
        area = ax * normals[0, 0] + ay * normals[0, 1] + az * normals[0, 2]
        a0 = ws.fstart[buf, f]
        a1 = ws.fstart[buf, f + 1]
        for p in range(a0, min(a1, a0 + footprint.shape[0])):
            v = ws.fidx[buf, p]
            footprint[count, 0] = ws.vx[buf, v, 0]
            footprint[count, 1] = ws.vx[buf, v, 1]
            footprint[count, 2] = ws.vx[buf, v, 2]
            count += 1
        break
    return volume, cx, cy, cz, area, count


@njit(cache=True, nogil=True)
def facet_forces(owner, cand_facet, world_vertices, face_start, face_index, vbeg, fbeg, ibeg, pos, vel, omega,
                 radius, facet_normals, facet_offsets, verts, tri, vert_vel, kn, ks, tan_phi, dt, tol_rel, hist,
                 c_force, c_weight, c_torque, footprints, footprint_count, contact, ws):
    """Volumetric force of each candidate row (body owner[c], facet cand_facet[c]), e.g. from the collider's
    build_facet_candidates with the bodies' bounding radii and candidate_owner.

    c_force[c] is the force on the body (its reaction goes to the facet's vertices with the barycentric
    weights c_weight[c] of the contact point: sphere_facet.reduce_to_vertices), c_torque[c] its torque about
    the body's centroid, footprints[c, :footprint_count[c]] the footprint polygon, contact[c] = (volume,
    centroid xyz, normal xyz, footprint area); zeros for a row not touching. hist (m, 6): the rows' history
    (0 rows: no friction). ws: a clip workspace (clip.workspace_for the set and PLANES_PER_FACET). Rows are
    independent, so the result does not depend on the order they are evaluated in.
    """
    for c in range(owner.shape[0]):
        _row(c, owner[c], cand_facet[c], world_vertices, face_start, face_index, vbeg, fbeg, ibeg, pos, vel,
             omega, radius, facet_normals, facet_offsets, verts, tri, vert_vel, kn, ks, tan_phi, dt, tol_rel,
             hist, c_force, c_weight, c_torque, footprints, footprint_count, contact, ws)


@njit(cache=True, nogil=True)
def _row(c, body, f, world_vertices, face_start, face_index, vbeg, fbeg, ibeg, pos, vel, omega, radius,
         facet_normals, facet_offsets, verts, tri, vert_vel, kn, ks, tan_phi, dt, tol_rel, hist, c_force,
         c_weight, c_torque, footprints, footprint_count, contact, ws):
    volume, cx, cy, cz, area, count = overlap(ws, world_vertices[vbeg[body]:vbeg[body + 1]],
                                              face_start[fbeg[body] + body:fbeg[body + 1] + body + 1],
                                              face_index[ibeg[body]:ibeg[body + 1]], facet_normals[f],
                                              facet_offsets[f], tol_rel * radius[body], footprints[c])
    _row_force(c, body, f, volume, cx, cy, cz, area, count, pos, vel, omega, facet_normals, verts, tri, vert_vel,
               kn, ks, tan_phi, dt, hist, c_force, c_weight, c_torque, footprint_count, contact)


@njit(cache=True, nogil=True)
def _row_force(c, body, f, volume, cx, cy, cz, area, count, pos, vel, omega, facet_normals, verts, tri, vert_vel,
               kn, ks, tan_phi, dt, hist, c_force, c_weight, c_torque, footprint_count, contact):
    """Row c's outputs from its overlap (zeros and a fresh history if there is none)."""
    for k in range(3):
        c_force[c, k] = 0.0
        c_weight[c, k] = 0.0
        c_torque[c, k] = 0.0
    for k in range(8):
        contact[c, k] = 0.0
    footprint_count[c] = count
    if volume <= 0.0:
        reset_history(hist, c)
        return
    nx, ny, nz = facet_normals[f, 0, 0], facet_normals[f, 0, 1], facet_normals[f, 0, 2]
    a, b, cc = tri[f, 0], tri[f, 1], tri[f, 2]
    wa, wb, wc = _barycentric(cx, cy, cz, verts, a, b, cc, nx, ny, nz)
    rx, ry, rz = cx - pos[body, 0], cy - pos[body, 1], cz - pos[body, 2]
    vx = vel[body, 0] + omega[body, 1] * rz - omega[body, 2] * ry
    vy = vel[body, 1] + omega[body, 2] * rx - omega[body, 0] * rz
    vz = vel[body, 2] + omega[body, 0] * ry - omega[body, 1] * rx
    vx -= wa * vert_vel[a, 0] + wb * vert_vel[b, 0] + wc * vert_vel[cc, 0]
    vy -= wa * vert_vel[a, 1] + wb * vert_vel[b, 1] + wc * vert_vel[cc, 1]
    vz -= wa * vert_vel[a, 2] + wb * vert_vel[b, 2] + wc * vert_vel[cc, 2]
    twist = 0.5 * (omega[body, 0] * nx + omega[body, 1] * ny + omega[body, 2] * nz)
    fx, fy, fz = contact_force(volume, nx, ny, nz, vx, vy, vz, twist, kn, ks, tan_phi, dt, hist, c)
    c_force[c, 0], c_force[c, 1], c_force[c, 2] = fx, fy, fz
    c_weight[c, 0], c_weight[c, 1], c_weight[c, 2] = wa, wb, wc
    c_torque[c, 0] = ry * fz - rz * fy
    c_torque[c, 1] = rz * fx - rx * fz
    c_torque[c, 2] = rx * fy - ry * fx
    contact[c, 0] = volume
    contact[c, 1], contact[c, 2], contact[c, 3] = cx, cy, cz
    contact[c, 4], contact[c, 5], contact[c, 6] = nx, ny, nz
    contact[c, 7] = area


@njit(cache=True, nogil=True)
def plane_groups(normals, offsets, plane, count, rebuild):
    """Groups the facets whose top and bottom planes are bit-identical (e.g. all of a flat plate's): plane[f] is
    the lowest facet index of f's group, count[g] the size of group g (0 for a facet that leads no group).

    Only exact equality groups facets, so the facets of a deformed surface each stay alone and keep their own
    path (facet_rows). rebuild: group from scratch (sorting by the top offset, O(n log n)); otherwise, for
    facets that moved since, only take out of its group each facet no longer in its leader's planes (O(n)).
    """
    nf = normals.shape[0]
    if not rebuild:
        for f in range(nf):
            g = plane[f]
            if g != f and not _same_planes(normals, offsets, f, g):
                plane[f] = f
                count[g] -= 1
                count[f] = 1
        return
    order = np.argsort(offsets[:, TOP])
    for f in range(nf):
        plane[f] = -1
        count[f] = 0
    i = 0
    while i < nf:
        j = i + 1
        while j < nf and offsets[order[j], TOP] == offsets[order[i], TOP]:
            j += 1
        for a in range(i, j):
            fa = order[a]
            for q in range(i, a):
                fq = order[q]
                if plane[fq] == fq and _same_planes(normals, offsets, fa, fq):
                    plane[fa] = fq
                    break
            if plane[fa] < 0:
                plane[fa] = fa
        i = j
    # label each group by its lowest facet index (the first member met in index order; count as scratch)
    for f in range(nf):
        count[f] = -1
    for f in range(nf):
        root = plane[f]
        if count[root] < 0:
            count[root] = f
        plane[f] = count[root]
    for f in range(nf):
        count[f] = 0
    for f in range(nf):
        count[plane[f]] += 1


@njit(cache=True, nogil=True)
def _same_planes(normals, offsets, f, g):
    for p in range(2):
        if offsets[f, p] != offsets[g, p]:
            return False
        for k in range(3):
            if normals[f, p, k] != normals[g, p, k]:
                return False
    return True


@njit(cache=True, nogil=True)
def plane_workspace(ws):
    """A second workspace of the same size, holding a body's part cut by a shared plane pair (facet_rows)."""
    return make_workspace(ws.vx.shape[1], ws.ftag.shape[1])


@njit(cache=True, nogil=True)
def facet_rows(start, cand_facet, plane, plane_count, world_vertices, face_start, face_index, vbeg, fbeg, ibeg,
               pos, vel, omega, radius, mat, facet_mat, params, facet_normals, facet_offsets, verts, tri, vert_vel,
               dt, tol_rel, hist, c_force, c_weight, c_torque, footprints, footprint_count, contact, ws, ws_plane):
    """The rows whose facet shares its top and bottom planes with others (plane_count > 1; the rest are left
    alone): each body is clipped once by a group's two planes, and that thin part by each facet's three side
    planes. The intersection of the same five half-spaces as overlap's, taken in another order, so the same
    region up to rounding, at a fraction of the cost when many facets touch (a flat plate: one cut of the whole
    body instead of one per facet). Rows are independent, as in facet_forces."""
    for body in range(start.shape[0] - 1):
        verts_b = world_vertices[vbeg[body]:vbeg[body + 1]]
        faces_b = face_start[fbeg[body] + body:fbeg[body + 1] + body + 1]
        index_b = face_index[ibeg[body]:ibeg[body + 1]]
        tol = tol_rel * radius[body]
        for c in range(start[body], start[body + 1]):
            g = plane[cand_facet[c]]
            if plane_count[g] <= 1 or _seen(plane, cand_facet, start[body], c, g):
                continue
            nv, nf = load(ws_plane, FIRST, verts_b, faces_b, index_b)
            status, buf = EMPTY, 0
            if nv >= 0:
                status, buf, nv, nf = clip_by_plane_range(ws_plane, nv, nf, facet_normals[g], facet_offsets[g], 0, 2,
                                                          tol)
            for r in range(c, start[body + 1]):
                f = cand_facet[r]
                if plane[f] != g:
                    continue
                # a typed zero count: a literal 0 would compile _row_force a second time
                volume, cx, cy, cz, area, count = 0.0, 0.0, 0.0, 0.0, 0.0, np.int64(0)
                if status == CLIPPED and not _outside_a_side(ws_plane, buf, nv, facet_normals[f],
                                                             facet_offsets[f], tol):
                    nv2, nf2 = copy_polytope(ws_plane, buf, nv, nf, ws)
                    if nv2 >= 0:
                        status2, buf2, nv2, nf2 = clip_by_plane_range(ws, nv2, nf2, facet_normals[f],
                                                                      facet_offsets[f], 2, PLANES_PER_FACET, tol)
                        if status2 == CLIPPED:
                            volume, cx, cy, cz, area, count = _measure(ws, buf2, nv2, nf2, facet_normals[f],
                                                                       footprints[r])
                if volume <= 0.0:
                    # most rows, and a call with this many arrays costs more than clearing them
                    _clear(r, hist, c_force, c_weight, c_torque, footprint_count, contact)
                    continue
                m, mf = mat[body], facet_mat[f]
                _row_force(r, body, f, volume, cx, cy, cz, area, count, pos, vel, omega, facet_normals, verts, tri,
                           vert_vel, params[m, mf, KN], params[m, mf, KS], params[m, mf, MU], dt, hist, c_force,
                           c_weight, c_torque, footprint_count, contact)


@njit(cache=True, nogil=True, inline="always")
def _clear(c, hist, c_force, c_weight, c_torque, footprint_count, contact):
    reset_history(hist, c)
    footprint_count[c] = 0
    for k in range(3):
        c_force[c, k] = 0.0
        c_weight[c, k] = 0.0
        c_torque[c, k] = 0.0
    for k in range(contact.shape[1]):
        contact[c, k] = 0.0


@njit(cache=True, nogil=True, inline="always")
def _seen(plane, cand_facet, first, c, g):
    """True if a row before c (from `first`) has a facet of plane group g: that row's pass did c too."""
    for r in range(first, c):
        if plane[cand_facet[r]] == g:
            return True
    return False


@njit(cache=True, nogil=True, inline="always")
def _outside_a_side(ws, buf, nv, normals, offsets, tol):
    """True if every vertex of the part lies on or outside one side plane: what clip_by_planes would report as
    EMPTY, found before copying the part."""
    vx = ws.vx[buf]
    for p in range(2, PLANES_PER_FACET):
        nx, ny, nz, d = normals[p, 0], normals[p, 1], normals[p, 2], offsets[p]
        outside = True
        for i in range(nv):
            if vx[i, 0] * nx + vx[i, 1] * ny + vx[i, 2] * nz - d < -tol:
                outside = False
                break
        if outside:
            return True
    return False


@njit(cache=True, nogil=True)
def gather(start, c_force, c_torque, force, torque):
    """Adds each body's candidate rows (CSR start by body) to its force and torque, in row order."""
    for body in range(start.shape[0] - 1):
        for c in range(start[body], start[body + 1]):
            for k in range(3):
                force[body, k] += c_force[c, k]
                torque[body, k] += c_torque[c, k]


@njit(cache=True, nogil=True)
def _barycentric(px, py, pz, verts, a, b, c, nx, ny, nz):
    """Barycentric weights of p projected on triangle abc along n, clamped to the triangle (weights >= 0)."""
    wa = ((verts[b, 1] - py) * (verts[c, 2] - pz) - (verts[b, 2] - pz) * (verts[c, 1] - py)) * nx \
        + ((verts[b, 2] - pz) * (verts[c, 0] - px) - (verts[b, 0] - px) * (verts[c, 2] - pz)) * ny \
        + ((verts[b, 0] - px) * (verts[c, 1] - py) - (verts[b, 1] - py) * (verts[c, 0] - px)) * nz
    wb = ((verts[c, 1] - py) * (verts[a, 2] - pz) - (verts[c, 2] - pz) * (verts[a, 1] - py)) * nx \
        + ((verts[c, 2] - pz) * (verts[a, 0] - px) - (verts[c, 0] - px) * (verts[a, 2] - pz)) * ny \
        + ((verts[c, 0] - px) * (verts[a, 1] - py) - (verts[c, 1] - py) * (verts[a, 0] - px)) * nz
    wc = ((verts[a, 1] - py) * (verts[b, 2] - pz) - (verts[a, 2] - pz) * (verts[b, 1] - py)) * nx \
        + ((verts[a, 2] - pz) * (verts[b, 0] - px) - (verts[a, 0] - px) * (verts[b, 2] - pz)) * ny \
        + ((verts[a, 0] - px) * (verts[b, 1] - py) - (verts[a, 1] - py) * (verts[b, 0] - px)) * nz
    wa, wb, wc = max(wa, 0.0), max(wb, 0.0), max(wc, 0.0)
    total = wa + wb + wc
    if total <= 0.0:
        return 1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0
    return wa / total, wb / total, wc / total
