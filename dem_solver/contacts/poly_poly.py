"""Convex polyhedron against convex polyhedron: the common volume by half-space clipping.

A is clipped by B's face planes; the common polytope gives the overlap volume V_c and its centroid (the contact
point), and its faces give the normal (clip.surface_normal: out of B into A, the direction in which moving A
shrinks the overlap fastest). A separating face plane found when the bodies are apart is cached per contact
(owned by the caller), so a pair that stays apart costs one pass over one body's vertices:
    cache[slot] = 0 nothing cached, k + 1 face k of B separates, -(k + 1) face k of A separates.
"""
from numba import njit

from ..laws.columns import DAMP, KN, KS, MU
from ..laws.volumetric import contact_force, reset_history
from ..polyhedra.clip import CLIPPED, FIRST, clip_by_planes, load, surface_normal, volume_centroid


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def _all_outside(verts, nx, ny, nz, d, tol):
    for i in range(verts.shape[0]):
        if verts[i, 0] * nx + verts[i, 1] * ny + verts[i, 2] * nz - d < -tol:
            return False
    return True


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def _cached_separation(verts_a, normals_a, offsets_a, verts_b, normals_b, offsets_b, tol, code):
    if code > 0:
        k = code - 1
        return _all_outside(verts_a, normals_b[k, 0], normals_b[k, 1], normals_b[k, 2], offsets_b[k], tol)
    if code < 0:
        k = -code - 1
        return _all_outside(verts_b, normals_a[k, 0], normals_a[k, 1], normals_a[k, 2], offsets_a[k], tol)
    return False


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def find_separating_face(verts_a, normals_a, offsets_a, verts_b, normals_b, offsets_b, tol):
    """Cache code of a face plane of either body that has the other wholly outside, or 0 if none does
    (then only an edge-edge axis separates them, or they touch)."""
    for k in range(normals_b.shape[0]):
        if _all_outside(verts_a, normals_b[k, 0], normals_b[k, 1], normals_b[k, 2], offsets_b[k], tol):
            return k + 1
    for k in range(normals_a.shape[0]):
        if _all_outside(verts_b, normals_a[k, 0], normals_a[k, 1], normals_a[k, 2], offsets_a[k], tol):
            return -(k + 1)
    return 0


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def _centre_line(verts_a, verts_b):
    """Fallback normal when every face of the overlap lies on both bodies (A and B coincide there)."""
    dx = 0.0
    dy = 0.0
    dz = 0.0
    for i in range(verts_a.shape[0]):
        dx += verts_a[i, 0] / verts_a.shape[0]
        dy += verts_a[i, 1] / verts_a.shape[0]
        dz += verts_a[i, 2] / verts_a.shape[0]
    for i in range(verts_b.shape[0]):
        dx -= verts_b[i, 0] / verts_b.shape[0]
        dy -= verts_b[i, 1] / verts_b.shape[0]
        dz -= verts_b[i, 2] / verts_b.shape[0]
    length = (dx * dx + dy * dy + dz * dz) ** 0.5
    if length > 0.0:
        return dx / length, dy / length, dz / length
    return 0.0, 0.0, 1.0


@njit(cache=True, nogil=True)
def overlap(ws, verts_a, face_start_a, face_index_a, normals_a, offsets_a, verts_b, normals_b, offsets_b,
            tol, cache, slot):
    """Common volume of A and B (world frame) -> (volume, cx, cy, cz, nx, ny, nz, area).

    (cx, cy, cz) is the centroid of the common volume, n the unit normal out of B into A (force on A is +F n),
    area the magnitude of B's part of the overlap surface projected on n (the contact's cross-section, for the
    tangent stiffness k_n * area). tol is a length (about 1e-12 of the bodies' size): a vertex nearer a plane
    than tol lies on it. No overlap gives all zeros.
    """
    code = cache[slot]
    if code != 0 and _cached_separation(verts_a, normals_a, offsets_a, verts_b, normals_b, offsets_b, tol, code):
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    nv, nf = load(ws, FIRST, verts_a, face_start_a, face_index_a)
    status = -1
    if nv > 0:
        status, buf, nv, nf = clip_by_planes(ws, nv, nf, normals_b, offsets_b, tol)
    if status == CLIPPED:
        volume, cx, cy, cz = volume_centroid(ws, buf, nv, nf)
        if volume > 0.0:
            cache[slot] = 0
            nx, ny, nz, area = surface_normal(ws, buf, nf)
            if area > 0.0:
                return volume, cx, cy, cz, nx, ny, nz, area
            nx, ny, nz = _centre_line(verts_a, verts_b)
            return volume, cx, cy, cz, nx, ny, nz, 0.0
    cache[slot] = find_separating_face(verts_a, normals_a, offsets_a, verts_b, normals_b, offsets_b, tol)
    return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0


@njit(cache=True, nogil=True)
def pair_forces(shapes, kernel, dt, tol_rel, pairs, ws):
    """Volumetric force of each candidate pair (i, j) of the bodies (records.Shapes), one output row per pair
    (records.PolyPairs); kernel: the law table's row of the pairs' materials.

    pairs.force[p] is the force on i (-force[p] on j), torque_i / torque_j the torques on each about its
    centroid; contact[p] = (volume, centroid xyz, normal xyz, area), all zero for a pair not touching.
    hist (m, 6) and cache (m,) are the pairs' history (laws.volumetric; separating plane), rows aligned with
    the pairs: carry hist over a rebuild with the collider's carry_rows; cache may be reset to 0.
    ws: a clip workspace (clip.workspace_for the set and its largest face count).
    """
    for p in range(pairs.pair_i.shape[0]):
        _pair(p, pairs.pair_i[p], pairs.pair_j[p], shapes, kernel, dt, tol_rel, pairs, ws)


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def _pair(p, a, b, shapes, kernel, dt, tol_rel, pairs, ws):
    world_vertices, world_normals, world_offsets = shapes.world_vertices, shapes.world_normals, shapes.world_offsets
    face_start, face_index, vbeg, fbeg, ibeg = shapes.face_start, shapes.face_index, shapes.vbeg, shapes.fbeg, \
        shapes.ibeg
    pos, vel, omega, radius, mass = shapes.pos, shapes.vel, shapes.omega, shapes.radius, shapes.mass
    kn, ks, tan_phi, zeta = kernel[KN], kernel[KS], kernel[MU], kernel[DAMP]
    hist, cache, pair_force, torque_i, torque_j = pairs.hist, pairs.cache, pairs.force, pairs.torque_i, pairs.torque_j
    contact = pairs.contact
    for k in range(3):
        pair_force[p, k] = 0.0
        torque_i[p, k] = 0.0
        torque_j[p, k] = 0.0
    for k in range(8):
        contact[p, k] = 0.0
    dx, dy, dz = pos[b, 0] - pos[a, 0], pos[b, 1] - pos[a, 1], pos[b, 2] - pos[a, 2]
    reach = radius[a] + radius[b]
    volume = 0.0
    if dx * dx + dy * dy + dz * dz < reach * reach:
        volume, cx, cy, cz, nx, ny, nz, area = overlap(
            ws, world_vertices[vbeg[a]:vbeg[a + 1]], face_start[fbeg[a] + a:fbeg[a + 1] + a + 1],
            face_index[ibeg[a]:ibeg[a + 1]], world_normals[fbeg[a]:fbeg[a + 1]],
            world_offsets[fbeg[a]:fbeg[a + 1]], world_vertices[vbeg[b]:vbeg[b + 1]],
            world_normals[fbeg[b]:fbeg[b + 1]], world_offsets[fbeg[b]:fbeg[b + 1]], tol_rel * reach, cache, p)
    if volume <= 0.0:
        reset_history(hist, p)
        return
    rax, ray, raz = cx - pos[a, 0], cy - pos[a, 1], cz - pos[a, 2]
    rbx, rby, rbz = cx - pos[b, 0], cy - pos[b, 1], cz - pos[b, 2]
    vx = vel[a, 0] + omega[a, 1] * raz - omega[a, 2] * ray - (vel[b, 0] + omega[b, 1] * rbz - omega[b, 2] * rby)
    vy = vel[a, 1] + omega[a, 2] * rax - omega[a, 0] * raz - (vel[b, 1] + omega[b, 2] * rbx - omega[b, 0] * rbz)
    vz = vel[a, 2] + omega[a, 0] * ray - omega[a, 1] * rax - (vel[b, 2] + omega[b, 0] * rby - omega[b, 1] * rbx)
    twist = 0.5 * ((omega[a, 0] + omega[b, 0]) * nx + (omega[a, 1] + omega[b, 1]) * ny
                   + (omega[a, 2] + omega[b, 2]) * nz)
    fx, fy, fz = contact_force(volume, area, nx, ny, nz, vx, vy, vz, twist, kn, ks, tan_phi, zeta,
                               mass[a] * mass[b] / (mass[a] + mass[b]), dt, hist, p)
    pair_force[p, 0], pair_force[p, 1], pair_force[p, 2] = fx, fy, fz
    torque_i[p, 0] = ray * fz - raz * fy
    torque_i[p, 1] = raz * fx - rax * fz
    torque_i[p, 2] = rax * fy - ray * fx
    torque_j[p, 0] = -(rby * fz - rbz * fy)
    torque_j[p, 1] = -(rbz * fx - rbx * fz)
    torque_j[p, 2] = -(rbx * fy - rby * fx)
    contact[p, 0] = volume
    contact[p, 1], contact[p, 2], contact[p, 3] = cx, cy, cz
    contact[p, 4], contact[p, 5], contact[p, 6] = nx, ny, nz
    contact[p, 7] = area
