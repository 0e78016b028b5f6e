"""Convex polyhedron against a sphere.

The common volume is taken as the spherical cap cut off by the tangent plane at the polyhedron's point nearest
the sphere centre, of height h = R - distance (R + depth when the centre is inside): exact while the sphere
crosses one face away from its edges, an overestimate at edges and corners, and continuous everywhere (the
distance to a convex body is). Its centroid, on the axis through the centre, is the contact point.
The force is the volumetric law's (k_n V along n, shear history per contact), as between polyhedra.
"""
import math

from numba import njit

from ..laws import table
from ..laws.volumetric import contact_force, reset_history


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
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


@njit(cache=True, nogil=True)
def rows(shapes, spheres, cross, params, dt):
    """Force of each candidate row (polyhedron cross.body[c] of records.Shapes, sphere cross.sphere[c] of
    records.Spheres; records.CrossRows): cross.force[c] on the polyhedron (-force[c] on the sphere), and the
    torques about each one's centre. cross.hist (m, 6): the rows' shear history (0 rows: no friction)."""
    for c in range(cross.body.shape[0]):
        row(c, shapes, spheres, cross, params, dt)


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def row(c, shapes, spheres, cross, params, dt):
    """Row c of `rows`."""
    b, s = cross.body[c], cross.sphere[c]
    world_vertices, world_normals, world_offsets = shapes.world_vertices, shapes.world_normals, shapes.world_offsets
    face_start, face_index, vbeg, fbeg, ibeg = shapes.face_start, shapes.face_index, shapes.vbeg, shapes.fbeg, \
        shapes.ibeg
    pos, vel, omega, radius, mass, mat = shapes.pos, shapes.vel, shapes.omega, shapes.radius, shapes.mass, \
        shapes.material
    s_pos, s_vel, s_omega, s_radius, s_mass, s_mat = spheres.pos, spheres.vel, spheres.omega, spheres.radius, \
        spheres.mass, spheres.material
    hist, row_force, row_torque_body, row_torque_sphere = cross.hist, cross.force, cross.torque_body, \
        cross.torque_sphere
    for k in range(3):
        row_force[c, k] = 0.0
        row_torque_body[c, k] = 0.0
        row_torque_sphere[c, k] = 0.0
    dx, dy, dz = s_pos[s, 0] - pos[b, 0], s_pos[s, 1] - pos[b, 1], s_pos[s, 2] - pos[b, 2]
    reach = radius[b] + s_radius[s]
    volume = 0.0
    if dx * dx + dy * dy + dz * dz < reach * reach:
        volume, cx, cy, cz, nx, ny, nz = overlap(
            world_vertices[vbeg[b]:vbeg[b + 1]], face_start[fbeg[b] + b:fbeg[b + 1] + b + 1],
            face_index[ibeg[b]:ibeg[b + 1]], world_normals[fbeg[b]:fbeg[b + 1]],
            world_offsets[fbeg[b]:fbeg[b + 1]], s_pos[s], s_radius[s])
    if volume <= 0.0:
        reset_history(hist, c)
        return
    p = params[mat[b], s_mat[s]]
    rbx, rby, rbz = cx - pos[b, 0], cy - pos[b, 1], cz - pos[b, 2]
    rsx, rsy, rsz = cx - s_pos[s, 0], cy - s_pos[s, 1], cz - s_pos[s, 2]
    vx = (vel[b, 0] + omega[b, 1] * rbz - omega[b, 2] * rby
          - (s_vel[s, 0] + s_omega[s, 1] * rsz - s_omega[s, 2] * rsy))
    vy = (vel[b, 1] + omega[b, 2] * rbx - omega[b, 0] * rbz
          - (s_vel[s, 1] + s_omega[s, 2] * rsx - s_omega[s, 0] * rsz))
    vz = (vel[b, 2] + omega[b, 0] * rby - omega[b, 1] * rbx
          - (s_vel[s, 2] + s_omega[s, 0] * rsy - s_omega[s, 1] * rsx))
    twist = 0.5 * ((omega[b, 0] + s_omega[s, 0]) * nx + (omega[b, 1] + s_omega[s, 1]) * ny
                   + (omega[b, 2] + s_omega[s, 2]) * nz)
    # the cap's cross-section at a small overlap: V = pi r h^2, A = 2 pi r h
    area = math.sqrt(4.0 * math.pi * s_radius[s] * volume)
    fx, fy, fz = contact_force(volume, area, nx, ny, nz, vx, vy, vz, twist, p[table.KN], p[table.KS],
                               p[table.MU], p[table.DAMP], mass[b] * s_mass[s] / (mass[b] + s_mass[s]), dt,
                               hist, c)
    row_force[c, 0], row_force[c, 1], row_force[c, 2] = fx, fy, fz
    row_torque_body[c, 0] = rby * fz - rbz * fy
    row_torque_body[c, 1] = rbz * fx - rbx * fz
    row_torque_body[c, 2] = rbx * fy - rby * fx
    row_torque_sphere[c, 0] = -(rsy * fz - rsz * fy)
    row_torque_sphere[c, 1] = -(rsz * fx - rsx * fz)
    row_torque_sphere[c, 2] = -(rsx * fy - rsy * fx)


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def gather(body, sphere, row_force, row_torque_body, row_torque_sphere, force, torque, s_force, s_torque):
    """Adds the rows to the polyhedra's force and torque and to the spheres' (in row order: the rows are sorted
    by (body, sphere), so the sums do not depend on how the list was built)."""
    for c in range(body.shape[0]):
        b, s = body[c], sphere[c]
        for k in range(3):
            force[b, k] += row_force[c, k]
            torque[b, k] += row_torque_body[c, k]
            s_force[s, k] -= row_force[c, k]
            s_torque[s, k] += row_torque_sphere[c, k]
