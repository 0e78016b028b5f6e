"""Convex polyhedron against oriented facets, each a triangle with a fixed depth of material behind it.

A facet is the convex region under its triangle: below the top plane (the triangle's plane, normal outward by
vertex order), above a bottom plane `depth` behind it, and inside three side planes, each through one edge and
that edge's direction `edge_dir` (the facet normal, or on a mesh the mean normal of the two facets sharing the
edge, so that neighbouring facets share their side plane exactly and partition the layer under the surface:
on a flat plate the overlaps over all facets add up to the volume under the plate, however it is cut into
triangles). The side is fixed by the facet's orientation, never by where the particle is, so a particle whose
centre crosses the plane is still pushed out (no tunnelling).

Planes per facet: 0 top, 1 bottom, 2..4 the sides of edges (a, b), (b, c), (c, a), 5..7 one per vertex a, b, c.
At a convex fold the side planes alone overlap: a facet that meets the fold with a corner only (every strip of
triangles along a tool's edge has them) has its prism tilted along its own normal, under the facets across the
fold, and a body there would be counted twice (3 % of the overlap at a 90 degree edge, 4 mm deep on 25 mm facets).
A vertex's plane is the bisector of the facet's plane and that of the most folded facet across the vertex
(vertex_partners): below the surface a point then belongs to the facet whose plane it is nearest, as it does
across an edge. Without such a facet the vertex's plane lies `depth` above the top plane and cuts nothing.

A body's overlaps with facets joined by their edges make one contact (patch_forces), not one per facet: a rock
on a finely cut plate is one contact, as on a wall, with one shear spring, so neither its stick stiffness nor the
time step follows the facet count, and on a convex edge of the tool it is pushed by k_n V, not by the smaller
resultant of one push per facet along each facet's own normal.
"""
import math

import numpy as np
from numba import njit

from ..laws.table import DAMP, KN, KS, MU
from ..laws.volumetric import contact_force, reset_history
from ..laws.volumetric import NORMAL as HISTORY_NORMAL
from .sphere_facet import unit_normal
from ..polyhedra.clip import (CLIPPED, EMPTY, FIRST, clip_by_plane_range, clip_by_plane_range_called, clip_by_planes,
                              copy_polytope, face_area_vector, load, make_workspace, volume_centroid)

TOP = 0
PLANES_PER_FACET = 8
FIRST_VERTEX_PLANE = 5
# a row's contact[]: its overlap's volume, centroid, area on the facet; the normal, volume and first row of the
# contact it is part of (patch_forces)
VOLUME, CENTROID, NORMAL, AREA, PATCH_VOLUME, PATCH = 0, 1, 4, 7, 8, 9
CONTACT_COLUMNS = 10
# Facets meeting at a concave fold sharper than this are apart: a body pinched between two faces of a tool is
# pressed by both, which one contact along their summed normals would lose. Folds of a curved or deformed tool
# (a few degrees per edge) and any convex edge up to a knife's keep one contact; a fold beyond a right angle
# (the rim of a thin plate) would leave the union's normal undefined.
CONCAVE_FOLD_LIMIT = math.pi / 6
CONVEX_FOLD_LIMIT = 2 * math.pi / 3


@njit(cache=True, nogil=True)
def facet_planes(verts, tri, edge_dir, partner, depth, normals, offsets, moving):
    """Fills normals (nf, 8, 3) and offsets (nf, 8) of the region of every facet with moving[f], from its current
    vertices; partner from vertex_partners (a facet's partners are of its own mesh, moving with it)."""
    for f in range(tri.shape[0]):
        if not moving[f]:
            continue
        nx, ny, nz = unit_normal(verts, tri, f)
        top = nx * verts[tri[f, 0], 0] + ny * verts[tri[f, 0], 1] + nz * verts[tri[f, 0], 2]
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
        for k in range(3):
            plane = FIRST_VERTEX_PLANE + k
            g = partner[f, k]
            if g < 0:
                normals[f, plane, 0], normals[f, plane, 1], normals[f, plane, 2] = nx, ny, nz
                offsets[f, plane] = top + depth
                continue
            gx, gy, gz = unit_normal(verts, tri, g)
            bx, by, bz = gx - nx, gy - ny, gz - nz
            length = (bx * bx + by * by + bz * bz) ** 0.5
            bx, by, bz = bx / length, by / length, bz / length
            v = tri[f, k]
            normals[f, plane, 0], normals[f, plane, 1], normals[f, plane, 2] = bx, by, bz
            offsets[f, plane] = bx * verts[v, 0] + by * verts[v, 1] + bz * verts[v, 2]


def region_planes(verts: np.ndarray, tri: np.ndarray, depth: float) -> tuple[np.ndarray, np.ndarray]:
    """(normals, offsets) of facet_planes for facets as given (a fixed tool, a test)."""
    normals, offsets = np.empty((len(tri), PLANES_PER_FACET, 3)), np.empty((len(tri), PLANES_PER_FACET))
    facet_planes(verts, tri, edge_directions(verts, tri), vertex_partners(verts, tri), depth, normals, offsets,
                 np.ones(len(tri), np.bool_))
    return normals, offsets


def edge_directions(verts: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """(nf, 3, 3): per facet edge, the mean unit normal of the facets sharing it (its own normal on a border)."""
    n = _unit_normals(verts, tri)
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


def _unit_normals(verts: np.ndarray, tri: np.ndarray) -> np.ndarray:
    n = np.cross(verts[tri[:, 1]] - verts[tri[:, 0]], verts[tri[:, 2]] - verts[tri[:, 0]])
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def _edge_pairs(tri: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Facet edges shared by exactly two facets: (f, e, g, d), edge e of f is edge d of g (edge e: corners e, e+1)."""
    a, b = tri, np.roll(tri, -1, axis=1)
    keys = np.stack([np.minimum(a, b).ravel(), np.maximum(a, b).ravel()], axis=1)
    order = np.lexsort((keys[:, 1], keys[:, 0]))
    keys = keys[order]
    start = np.r_[True, np.any(keys[1:] != keys[:-1], axis=1)]
    group = np.cumsum(start) - 1
    size = np.bincount(group)
    first = np.flatnonzero(start)
    two = first[size[group[first]] == 2]
    one, other = order[two], order[two + 1]
    return one // 3, one % 3, other // 3, other % 3


def facet_neighbours(verts: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """(nf, 3): per facet edge, the facet across it that makes one contact with it (patch_forces), -1 where none:
    a border, an edge of three or more facets, or a fold past CONCAVE_FOLD_LIMIT or CONVEX_FOLD_LIMIT. Taken
    once, on the facets as the scene gives them (a deformed tool keeps its patches)."""
    n = _unit_normals(verts, tri)
    f, e, g, d = _edge_pairs(tri)
    fold = np.arccos(np.clip(np.einsum("ij,ij->i", n[f], n[g]), -1.0, 1.0))
    beyond = tri[g, (d + 2) % 3]                  # g's corner off the shared edge
    concave = np.einsum("ij,ij->i", n[f], verts[beyond] - verts[tri[f, e]]) > 0.0
    join = fold <= np.where(concave, CONCAVE_FOLD_LIMIT, CONVEX_FOLD_LIMIT)
    out = np.full((len(tri), 3), -1, np.int64)
    out[f[join], e[join]] = g[join]
    out[g[join], d[join]] = f[join]
    return out


def vertex_partners(verts: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """(nf, 3): per facet corner, the facet whose plane bisects with the facet's own into its vertex plane
    (facet_planes), -1 for none: of the facets around the corner that share no edge with it, the most folded
    one convex against it (the facet below its plane), unless that fold is already an edge's side plane (an
    edge neighbour at the corner lies in the same plane). Taken once, on the facets as the scene gives them."""
    nf = len(tri)
    n = _unit_normals(verts, tri)
    across = np.full((nf, 3), -1, np.int64)       # the facet across each edge, whatever the fold
    f, e, g, d = _edge_pairs(tri)
    across[f, e], across[g, d] = g, f
    # every (facet, corner, other facet at that corner's vertex)
    corner_facet = np.repeat(np.arange(nf), 3)
    corner = np.tile(np.arange(3), nf)
    vertex = tri.ravel()
    order = np.argsort(vertex, kind="stable")
    start = np.searchsorted(vertex[order], np.arange(verts.shape[0] + 1))
    degree = np.diff(start)[vertex]
    mine = np.repeat(np.arange(3 * nf), degree)
    offset = np.arange(len(mine)) - np.repeat(np.cumsum(degree) - degree, degree)
    other = corner_facet[order[start[vertex[mine]] + offset]]
    f, k, g = corner_facet[mine], corner[mine], other
    keep = g != f
    f, k, g = f[keep], k[keep], g[keep]
    shared = (tri[f][:, :, None] == tri[g][:, None, :]).any(axis=2).sum(axis=1)
    edges_at_corner = np.stack([across[f, k], across[f, (k + 2) % 3]], axis=1)   # edges k and k-1 touch corner k
    parallel = np.einsum("ij,ij->i", n[f], n[g]) > 1.0 - 1e-9
    for column in range(2):
        h = edges_at_corner[:, column]
        parallel |= (h >= 0) & (np.einsum("ij,ij->i", n[np.maximum(h, 0)], n[g]) > 1.0 - 1e-9)
    size = np.ptp(verts[tri[f]], axis=1).max(axis=1)
    rise = np.einsum("ijk,ik->ij", verts[tri[f]] - verts[tri[f, k]][:, None, :], n[g]).max(axis=1)
    ok = (shared < 2) & ~parallel & (rise <= 1e-12 * size)
    f, k, g = f[ok], k[ok], g[ok]
    key = 3 * f + k
    order = np.lexsort((np.einsum("ij,ij->i", n[f], n[g]), key))     # per corner, the most folded first
    _, first = np.unique(key[order], return_index=True)
    pick = order[first]
    out = np.full((nf, 3), -1, np.int64)
    out[f[pick], k[pick]] = g[pick]
    return out


@njit(cache=True, nogil=True)
def overlap(ws, verts, face_start, face_index, normals, offsets, tol, footprint):
    """The polyhedron's part inside one facet region (normals (8, 3), offsets (8,) from facet_planes).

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
def facet_overlaps(owner, shapes, rows, tol_rel, ws):
    """The overlap of each candidate row (body owner[c] of records.Shapes, facet rows.facet[c] of records.FacetRows),
    e.g. from the collider's build_facet_candidates with the bodies' bounding radii and candidate_owner;
    patch_forces then turns the overlaps into forces.

    rows.contact[c] = (volume, centroid xyz, the facet's normal xyz, footprint area, 0), rows.weight[c] the
    barycentric weights of the centroid on the facet, rows.footprints[c, :footprint_count[c]] the footprint
    polygon; zeros and a fresh history (rows.hist (m, 6); 0 rows: no friction) for a row not touching. ws: a clip
    workspace (clip.workspace_for the set and PLANES_PER_FACET). Rows are independent, so the result does not
    depend on the order they are evaluated in.
    """
    for c in range(owner.shape[0]):
        _row(c, owner[c], rows.facet[c], shapes, rows, tol_rel, ws)


# _row and _row_overlap, made for each row, inlined: a call that passes the records is a few hundred machine words
# wide (sphere_phases.py)
@njit(cache=True, nogil=True, inline="always", no_cpython_wrapper=True)
def _row(c, body, f, shapes, rows, tol_rel, ws):
    vbeg, fbeg, ibeg = shapes.vbeg, shapes.fbeg, shapes.ibeg
    volume, cx, cy, cz, area, count = overlap(ws, shapes.world_vertices[vbeg[body]:vbeg[body + 1]],
                                              shapes.face_start[fbeg[body] + body:fbeg[body + 1] + body + 1],
                                              shapes.face_index[ibeg[body]:ibeg[body + 1]], rows.normals[f],
                                              rows.offsets[f], tol_rel * shapes.radius[body], rows.footprints[c])
    _row_overlap(c, f, volume, cx, cy, cz, area, count, rows)


@njit(cache=True, nogil=True, inline="always", no_cpython_wrapper=True)
def _row_overlap(c, f, volume, cx, cy, cz, area, count, rows):
    """Row c's overlap outputs (zeros and a fresh history if there is none)."""
    facet_normals, verts, tri, hist, c_weight = rows.normals, rows.verts, rows.tri, rows.hist, rows.weight
    footprint_count, contact = rows.footprint_count, rows.contact
    for k in range(3):
        c_weight[c, k] = 0.0
    for k in range(CONTACT_COLUMNS):
        contact[c, k] = 0.0
    footprint_count[c] = count
    if volume <= 0.0:
        reset_history(hist, c)
        return
    nx, ny, nz = facet_normals[f, 0, 0], facet_normals[f, 0, 1], facet_normals[f, 0, 2]
    wa, wb, wc = _barycentric(cx, cy, cz, verts, tri[f, 0], tri[f, 1], tri[f, 2], nx, ny, nz)
    c_weight[c, 0], c_weight[c, 1], c_weight[c, 2] = wa, wb, wc
    contact[c, VOLUME] = volume
    contact[c, CENTROID], contact[c, CENTROID + 1], contact[c, CENTROID + 2] = cx, cy, cz
    contact[c, NORMAL], contact[c, NORMAL + 1], contact[c, NORMAL + 2] = nx, ny, nz
    contact[c, AREA] = area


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


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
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
def facet_rows(shapes, rows, tol_rel, ws, ws_plane):
    """facet_overlaps of the rows whose facet shares its top and bottom planes with others (plane_count > 1; the
    rest are left alone): each body is clipped once by a group's two planes, and that thin part by each facet's
    three side planes. The intersection of the same five half-spaces as overlap's, taken in another order, so
    the same region up to rounding, at a fraction of the cost when many facets touch (a flat plate: one cut of
    the whole body instead of one per facet). Rows are independent, as in facet_overlaps."""
    plane_rows(0, rows.start.shape[0] - 1, shapes, rows, tol_rel, ws, ws_plane)


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def plane_rows(first, stop, shapes, rows, tol_rel, ws, ws_plane):
    """facet_rows of bodies first..stop-1: writes their rows only, so runs of bodies can go side by side (each
    run with its workspaces)."""
    world_vertices, face_start, face_index = shapes.world_vertices, shapes.face_start, shapes.face_index
    vbeg, fbeg, ibeg, radius = shapes.vbeg, shapes.fbeg, shapes.ibeg, shapes.radius
    start, cand_facet, plane, plane_count = rows.start, rows.facet, rows.plane, rows.plane_count
    facet_normals, facet_offsets, footprints = rows.normals, rows.offsets, rows.footprints
    for body in range(first, stop):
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
                status, buf, nv, nf = clip_by_plane_range_called(ws_plane, nv, nf, facet_normals[g], facet_offsets[g],
                                                                 0, 2, tol)
            for r in range(c, start[body + 1]):
                f = cand_facet[r]
                if plane[f] != g:
                    continue
                # a typed zero count: a literal 0 would compile _row_overlap a second time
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
                    clear(r, rows.hist, rows.weight, rows.footprint_count, rows.contact)
                    continue
                _row_overlap(r, f, volume, cx, cy, cz, area, count, rows)


@njit(cache=True, nogil=True)
def patch_forces(shapes, rows, params, dt):
    """The forces of every body's contacts from its rows' overlaps (facet_overlaps, facet_rows; rows by body,
    CSR `start`): the touching rows whose facets are joined by an edge (neighbours, from facet_neighbours) make
    one contact, each of its rows gets its share of the contact's force by its share of the overlap volume.

    One contact of the volumetric law on the union of the overlaps: the force k_n V (V the union's volume, k_n
    its volume-weighted mean where the facets' materials differ) along the union's volume gradient, the sum of
    the footprints' area vectors (the volume-weighted mean normal where the body reaches through the layer and
    leaves no footprint), at the union's centroid; the relative velocity there against the facets' volume-
    weighted velocity; one shear history, kept in every row of the contact, so that it goes on when the body
    slides onto the next facet or the collider rebuilds its rows (the history of the contact's largest row
    that had one wins when two contacts join). A row's moment is about the body's centroid with the contact's
    lever, so that the rows add up to the contact's torque. contact[c]'s normal becomes the contact's, its last
    columns the contact's volume and first row (the records: records.Shapes and records.FacetRows; their force
    and torque are written, members and in_patch are scratch of a row each).
    """
    patches(0, rows.start.shape[0] - 1, shapes, rows, params, dt)


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def patches(first_body, stop_body, shapes, rows, params, dt):
    """patch_forces of bodies first_body..stop_body-1. rows.members, rows.in_patch: scratch of a row each, of which
    each body uses its own rows, so runs of bodies can go side by side."""
    start, cand_facet, neighbours, members, in_patch = rows.start, rows.facet, rows.neighbours, rows.members, \
        rows.in_patch
    contact, c_force, c_torque = rows.contact, rows.force, rows.torque
    for body in range(first_body, stop_body):
        first, last = start[body], start[body + 1]
        for r in range(first, last):
            for k in range(3):
                c_force[r, k] = 0.0
                c_torque[r, k] = 0.0
            in_patch[r] = False
        for r in range(first, last):
            if contact[r, VOLUME] <= 0.0 or in_patch[r]:
                continue
            # the patch of row r: breadth-first over the touching rows of facets joined by an edge
            count = 1
            members[first] = r
            in_patch[r] = True
            i = 0
            while i < count:
                f = cand_facet[members[first + i]]
                for e in range(3):
                    g = neighbours[f, e]
                    q = _row_of_facet(cand_facet, first, last, g) if g >= 0 else -1
                    if q >= 0 and contact[q, VOLUME] > 0.0 and not in_patch[q]:
                        members[first + count] = q
                        in_patch[q] = True
                        count += 1
                i += 1
            _patch_force(members[first:first + count], body, shapes, rows, params, dt)


@njit(cache=True, nogil=True, inline="always", no_cpython_wrapper=True)
def _row_of_facet(cand_facet, first, last, f):
    """The row of facet f among rows first..last-1 (a body's, facets in increasing order), or -1."""
    lo, hi = first, last
    while lo < hi:
        mid = (lo + hi) // 2
        if cand_facet[mid] < f:
            lo = mid + 1
        else:
            hi = mid
    return lo if lo < last and cand_facet[lo] == f else -1


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def _patch_force(members, body, shapes, rows, params, dt):
    """The force of one contact, the union of rows `members`, shared among them (patch_forces)."""
    pos, vel, omega, mass, mat = shapes.pos, shapes.vel, shapes.omega, shapes.mass, shapes.material
    facet_mat, vert_vel, tri, cand_facet, hist = rows.facet_mat, rows.vert_vel, rows.tri, rows.facet, rows.hist
    contact, c_weight, c_force, c_torque = rows.contact, rows.weight, rows.force, rows.torque
    volume, cx, cy, cz, ax, ay, az, mx, my, mz = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    fn, ks, tan_phi, zeta, ux, uy, uz = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    lead, lead_volume = members[0], -1.0
    for r in members:
        v = contact[r, VOLUME]
        f = cand_facet[r]
        p = params[mat[body], facet_mat[f]]
        volume += v
        cx += v * contact[r, CENTROID]
        cy += v * contact[r, CENTROID + 1]
        cz += v * contact[r, CENTROID + 2]
        a = contact[r, AREA]
        ax += a * contact[r, NORMAL]
        ay += a * contact[r, NORMAL + 1]
        az += a * contact[r, NORMAL + 2]
        mx += v * contact[r, NORMAL]
        my += v * contact[r, NORMAL + 1]
        mz += v * contact[r, NORMAL + 2]
        fn += p[KN] * v
        ks += p[KS] * v
        tan_phi += p[MU] * v
        zeta += p[DAMP] * v
        for k in range(3):
            w, corner = c_weight[r, k], tri[f, k]
            ux += v * w * vert_vel[corner, 0]
            uy += v * w * vert_vel[corner, 1]
            uz += v * w * vert_vel[corner, 2]
        if hist.shape[0] and v > lead_volume and _has_history(hist, r):
            lead, lead_volume = r, v
    cx, cy, cz = cx / volume, cy / volume, cz / volume
    length = (ax * ax + ay * ay + az * az) ** 0.5
    area = length
    if length <= 0.0:
        ax, ay, az = mx, my, mz
        length = (ax * ax + ay * ay + az * az) ** 0.5
    nx, ny, nz = ax / length, ay / length, az / length
    rx, ry, rz = cx - pos[body, 0], cy - pos[body, 1], cz - pos[body, 2]
    vx = vel[body, 0] + omega[body, 1] * rz - omega[body, 2] * ry - ux / volume
    vy = vel[body, 1] + omega[body, 2] * rx - omega[body, 0] * rz - uy / volume
    vz = vel[body, 2] + omega[body, 0] * ry - omega[body, 1] * rx - uz / volume
    twist = 0.5 * (omega[body, 0] * nx + omega[body, 1] * ny + omega[body, 2] * nz)
    fx, fy, fz = contact_force(volume, area, nx, ny, nz, vx, vy, vz, twist, fn / volume, ks / volume,
                               tan_phi / volume, zeta / volume, mass[body], dt, hist, lead)
    tx, ty, tz = ry * fz - rz * fy, rz * fx - rx * fz, rx * fy - ry * fx
    for r in members:
        share = contact[r, VOLUME] / volume
        c_force[r, 0], c_force[r, 1], c_force[r, 2] = share * fx, share * fy, share * fz
        c_torque[r, 0], c_torque[r, 1], c_torque[r, 2] = share * tx, share * ty, share * tz
        contact[r, NORMAL], contact[r, NORMAL + 1], contact[r, NORMAL + 2] = nx, ny, nz
        contact[r, PATCH_VOLUME] = volume
        contact[r, PATCH] = members[0]
        if hist.shape[0] and r != lead:
            for k in range(hist.shape[1]):
                hist[r, k] = hist[lead, k]


@njit(cache=True, nogil=True, inline="always", no_cpython_wrapper=True)
def _has_history(hist, r):
    """A row that touched at the last step carries its contact's frame (a zero normal marks a fresh one)."""
    return hist[r, HISTORY_NORMAL] != 0.0 or hist[r, HISTORY_NORMAL + 1] != 0.0 or hist[r, HISTORY_NORMAL + 2] != 0.0


@njit(cache=True, nogil=True, inline="always", no_cpython_wrapper=True)
def clear(c, hist, c_weight, footprint_count, contact):
    """Row c without overlap: what _row_overlap writes for it, without measuring."""
    reset_history(hist, c)
    footprint_count[c] = 0
    for k in range(3):
        c_weight[c, k] = 0.0
    for k in range(CONTACT_COLUMNS):
        contact[c, k] = 0.0


@njit(cache=True, nogil=True, inline="always", no_cpython_wrapper=True)
def _seen(plane, cand_facet, first, c, g):
    """True if a row before c (from `first`) has a facet of plane group g: that row's pass did c too."""
    for r in range(first, c):
        if plane[cand_facet[r]] == g:
            return True
    return False


@njit(cache=True, nogil=True, inline="always", no_cpython_wrapper=True)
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


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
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
