"""Spheres against oriented triangular facets (the tool surface).

Each facet has an outward side (its vertex order, counter-clockwise seen from outside) and a fixed depth
behind it: a sphere whose centre has crossed the plane, but not by more than the depth, is still pushed back
out along the facet normal, so a fast particle cannot tunnel through a thin plate.

A sphere touching an edge or a vertex shared by several facets of a surface gets one contact: an edge or
vertex contact counts only where it is a local minimum of the distance to the surface (no facet around that
feature is nearer), and then only for the lowest-numbered facet that reports it. Contacts of one sphere whose
normals lie within 30 degrees of each other are one contact, the deepest (a shallow crease of a deformed
tool surface is not two contacts). A contact that passes from one facet to another within those 30 degrees
(over an edge or vertex of a flat or gently curved tool) keeps its tangential history.

The contacts of a sphere are its candidates from the facet grid (`collider.build_facet_candidates`); each
candidate row keeps its tangential history and, every step, its force, point, normal, overlap and the
barycentric weights that reduce the force to the facet's vertices.
"""
import math

from numba import njit

from ..laws import coulomb
from ..laws.pair import contact_force
from ..laws.table import MU_ROLL

FACE, EDGE_AB, EDGE_BC, EDGE_CA, VERTEX_A, VERTEX_B, VERTEX_C = 0, 1, 2, 3, 4, 5, 6
COS_MERGE_ANGLE = math.cos(math.radians(30.0))


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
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


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def _distance(p, verts, tri, f):
    a, b, c = tri[f, 0], tri[f, 1], tri[f, 2]
    wa, wb, wc, _ = closest_point(p[0], p[1], p[2], verts[a, 0], verts[a, 1], verts[a, 2],
                                  verts[b, 0], verts[b, 1], verts[b, 2], verts[c, 0], verts[c, 1], verts[c, 2])
    dx = p[0] - (wa * verts[a, 0] + wb * verts[b, 0] + wc * verts[c, 0])
    dy = p[1] - (wa * verts[a, 1] + wb * verts[b, 1] + wc * verts[c, 1])
    dz = p[2] - (wa * verts[a, 2] + wb * verts[b, 2] + wc * verts[c, 2])
    return math.sqrt(dx * dx + dy * dy + dz * dz)


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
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


# inlined into the sphere loop (sphere_phases.sphere_steps): a call passing its records is too wide to make per sphere
@njit(cache=True, nogil=True, inline="always", no_cpython_wrapper=True)
def sphere_contacts(i, spheres, run, surface, lists, contacts, totals):
    """Adds sphere i's facet contacts (its candidates, lists.cand_*) to its force and torque (totals) and records
    each candidate's contact (the records: records.py)."""
    pos, vel, omega, radius, mass, mat = spheres.pos, spheres.vel, spheres.omega, spheres.radius, spheres.mass, \
        spheres.material
    params, dt, rolling = run.params, run.dt, run.rolling
    verts, vert_vel, vert_omega, tri, facet_normal = surface.verts, surface.vert_vel, surface.vert_omega, surface.tri, \
        surface.facet_normal
    facet_mat, vf_start, vf_list, depth = surface.facet_mat, surface.vf_start, surface.vf_list, surface.depth
    cand_start, cand_facet, hist = lists.cand_start, lists.cand_facet, lists.hist_sf
    c_force, c_point, c_normal, c_weight, c_overlap = contacts.c_force, contacts.c_point, contacts.c_normal, \
        contacts.c_weight, contacts.c_overlap
    force, torque = totals.force, totals.torque
    r = radius[i]
    p = pos[i]
    first, last = cand_start[i], cand_start[i + 1]
    for c in range(first, last):
        c_overlap[c] = _overlap(p, r, cand_facet[c], verts, tri, facet_normal, vf_start, vf_list, depth, c_normal,
                                c_weight, c)
    _merge_near_parallel(first, last, c_overlap, c_normal, hist)
    for c in range(first, last):
        f = cand_facet[c]
        overlap = c_overlap[c]
        if overlap <= 0.0:
            for k in range(3):
                c_force[c, k] = 0.0
            c_overlap[c] = 0.0
            if hist.shape[0]:
                hist[c, 0] = 0.0
                hist[c, 1] = 0.0
                hist[c, 2] = 0.0
            continue
        a, b, cc = tri[f, 0], tri[f, 1], tri[f, 2]
        wa, wb, wc = c_weight[c, 0], c_weight[c, 1], c_weight[c, 2]
        nx, ny, nz = c_normal[c, 0], c_normal[c, 1], c_normal[c, 2]
        arm = r - overlap
        for k in range(3):
            c_point[c, k] = wa * verts[a, k] + wb * verts[b, k] + wc * verts[cc, k]
        wvx = wa * vert_vel[a, 0] + wb * vert_vel[b, 0] + wc * vert_vel[cc, 0]
        wvy = wa * vert_vel[a, 1] + wb * vert_vel[b, 1] + wc * vert_vel[cc, 1]
        wvz = wa * vert_vel[a, 2] + wb * vert_vel[b, 2] + wc * vert_vel[cc, 2]
        # the surface's velocity at the half step (surface.vert_vel) where the contact point was then, half the
        # sphere's step back: a turning tool's field differs there by omega x (dt/2 v); at the point of this step
        # a sphere stuck on a turning tool crept towards its axis at omega^2 r dt / 2
        ox = wa * vert_omega[a, 0] + wb * vert_omega[b, 0] + wc * vert_omega[cc, 0]
        oy = wa * vert_omega[a, 1] + wb * vert_omega[b, 1] + wc * vert_omega[cc, 1]
        oz = wa * vert_omega[a, 2] + wb * vert_omega[b, 2] + wc * vert_omega[cc, 2]
        back = 0.5 * dt
        wvx -= back * (oy * vel[i, 2] - oz * vel[i, 1])
        wvy -= back * (oz * vel[i, 0] - ox * vel[i, 2])
        wvz -= back * (ox * vel[i, 1] - oy * vel[i, 0])
        vx = vel[i, 0] - wvx - arm * (omega[i, 1] * nz - omega[i, 2] * ny)
        vy = vel[i, 1] - wvy - arm * (omega[i, 2] * nx - omega[i, 0] * nz)
        vz = vel[i, 2] - wvz - arm * (omega[i, 0] * ny - omega[i, 1] * nx)
        rate = -(vx * nx + vy * ny + vz * nz)
        pp = params[mat[i], facet_mat[f]]
        fn, ftx, fty, ftz = contact_force(pp, overlap, rate, nx, ny, nz, vx + rate * nx, vy + rate * ny,
                                          vz + rate * nz, hist, c, mass[i], r, dt)
        fx, fy, fz = fn * nx + ftx, fn * ny + fty, fn * nz + ftz
        force[i, 0] += fx
        force[i, 1] += fy
        force[i, 2] += fz
        torque[i, 0] -= arm * (ny * ftz - nz * fty)
        torque[i, 1] -= arm * (nz * ftx - nx * ftz)
        torque[i, 2] -= arm * (nx * fty - ny * ftx)
        if rolling:
            rx, ry, rz = coulomb.rolling_torque(omega[i, 0], omega[i, 1], omega[i, 2], pp[MU_ROLL], r, fn)
            torque[i, 0] += rx
            torque[i, 1] += ry
            torque[i, 2] += rz
        c_force[c, 0], c_force[c, 1], c_force[c, 2] = fx, fy, fz
        c_overlap[c] = overlap


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def _merge_near_parallel(first, last, c_overlap, c_normal, hist):
    """Keeps one contact per contact direction: the deepest, greedily, dropping the others whose normal is
    within MERGE_ANGLE of a kept one; then hands the tangential history on (_hand_over).

    On a tool surface that deforms, neighbouring facets are almost coplanar and a sphere in a shallow crease
    overlaps two or three of them by nearly the same amount; counting each would multiply its force, and
    which of them count would flip as the surface moves, making the force jump.
    Accepted contacts are marked by a negative overlap while the selection runs.
    """
    while True:
        best = -1
        for c in range(first, last):
            if c_overlap[c] > 0.0 and (best < 0 or c_overlap[c] > c_overlap[best]):
                best = c
        if best < 0:
            break
        keeper = -1
        for c in range(first, last):
            if c_overlap[c] < 0.0 and (c_normal[c, 0] * c_normal[best, 0] + c_normal[c, 1] * c_normal[best, 1]
                                       + c_normal[c, 2] * c_normal[best, 2]) > COS_MERGE_ANGLE:
                keeper = c
                break
        if keeper < 0:
            c_overlap[best] = -c_overlap[best]
        else:
            c_overlap[best] = 0.0
    for c in range(first, last):
        if c_overlap[c] < 0.0:
            c_overlap[c] = -c_overlap[c]
    if hist.shape[0]:
        _hand_over(first, last, c_overlap, c_normal, hist)


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def _hand_over(first, last, c_overlap, c_normal, hist):
    """A row that holds a history but no contact (its facet no longer the nearest, or merged away) hands it to
    a contact that starts this step with its normal within MERGE_ANGLE, the nearest in direction: on a flat or
    gently curved tool cut into facets, the contact of a sticking sphere passes from facet to facet over their
    edges and vertices, and its shear spring goes on with it (the stretch is turned into the new tangent plane
    by the friction law). A row's normal is the one of its last contact, so the giver's is that of the last
    step (or of this one where the merge dropped it); a history is only nonzero where the row touched then.
    """
    for c in range(first, last):
        if c_overlap[c] > 0.0 or (hist[c, 0] == 0.0 and hist[c, 1] == 0.0 and hist[c, 2] == 0.0):
            continue
        taker, closest = -1, COS_MERGE_ANGLE
        for k in range(first, last):
            if c_overlap[k] <= 0.0 or hist[k, 0] != 0.0 or hist[k, 1] != 0.0 or hist[k, 2] != 0.0:
                continue
            cos = c_normal[c, 0] * c_normal[k, 0] + c_normal[c, 1] * c_normal[k, 1] + c_normal[c, 2] * c_normal[k, 2]
            if cos > closest:
                taker, closest = k, cos
        if taker >= 0:
            for k in range(3):
                hist[taker, k] = hist[c, k]


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def _overlap(p, r, f, verts, tri, facet_normal, vf_start, vf_list, depth, c_normal, c_weight, c):
    """Overlap of the sphere with facet f (<= 0: no contact of this facet); sets the normal and weights."""
    a, b, cc = tri[f, 0], tri[f, 1], tri[f, 2]
    nx, ny, nz = facet_normal[f, 0], facet_normal[f, 1], facet_normal[f, 2]
    height = (p[0] - verts[a, 0]) * nx + (p[1] - verts[a, 1]) * ny + (p[2] - verts[a, 2]) * nz
    if height >= r or height <= -depth:
        return 0.0
    wa, wb, wc, feature = closest_point(p[0], p[1], p[2], verts[a, 0], verts[a, 1], verts[a, 2],
                                        verts[b, 0], verts[b, 1], verts[b, 2],
                                        verts[cc, 0], verts[cc, 1], verts[cc, 2])
    c_weight[c, 0], c_weight[c, 1], c_weight[c, 2] = wa, wb, wc
    if feature == FACE:
        c_normal[c, 0], c_normal[c, 1], c_normal[c, 2] = nx, ny, nz
        return r - height
    if height < 0.0:
        return 0.0
    dx = p[0] - (wa * verts[a, 0] + wb * verts[b, 0] + wc * verts[cc, 0])
    dy = p[1] - (wa * verts[a, 1] + wb * verts[b, 1] + wc * verts[cc, 1])
    dz = p[2] - (wa * verts[a, 2] + wb * verts[b, 2] + wc * verts[cc, 2])
    dist = math.sqrt(dx * dx + dy * dy + dz * dz)
    overlap = r - dist
    if overlap <= 0.0 or not _owns_feature(p, dist, f, feature, verts, tri, vf_start, vf_list):
        return 0.0
    if dist > 0.0:
        c_normal[c, 0], c_normal[c, 1], c_normal[c, 2] = dx / dist, dy / dist, dz / dist
    else:
        c_normal[c, 0], c_normal[c, 1], c_normal[c, 2] = nx, ny, nz
    return overlap


@njit(cache=True, nogil=True)
def unit_normals(verts, tri, out):
    """Outward unit normals of the facets (counter-clockwise vertex order seen from outside)."""
    for f in range(tri.shape[0]):
        out[f, 0], out[f, 1], out[f, 2] = unit_normal(verts, tri, f)


@njit(cache=True, nogil=True, inline="always", no_cpython_wrapper=True)
def unit_normal(verts, tri, f):
    """Facet f's outward unit normal."""
    a, b, c = tri[f, 0], tri[f, 1], tri[f, 2]
    e1x, e1y, e1z = verts[b, 0] - verts[a, 0], verts[b, 1] - verts[a, 1], verts[b, 2] - verts[a, 2]
    e2x, e2y, e2z = verts[c, 0] - verts[a, 0], verts[c, 1] - verts[a, 1], verts[c, 2] - verts[a, 2]
    nx = e1y * e2z - e1z * e2y
    ny = e1z * e2x - e1x * e2z
    nz = e1x * e2y - e1y * e2x
    length = math.sqrt(nx * nx + ny * ny + nz * nz)
    return nx / length, ny / length, nz / length


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def reduce_to_vertices(cand_facet, tri, c_force, c_weight, vertex_force):
    """Adds each contact's reaction (-force on the sphere) to its facet's vertices by barycentric weights."""
    for c in range(cand_facet.shape[0]):
        fx, fy, fz = c_force[c, 0], c_force[c, 1], c_force[c, 2]
        if fx == 0.0 and fy == 0.0 and fz == 0.0:
            continue
        f = cand_facet[c]
        for k in range(3):
            w = c_weight[c, k]
            v = tri[f, k]
            vertex_force[v, 0] -= w * fx
            vertex_force[v, 1] -= w * fy
            vertex_force[v, 2] -= w * fz
