"""Explicit time integration of one sphere: symplectic Euler (velocity first, then position), i.e. leapfrog.

Cundall's non-viscous damping takes alpha*|F| off each component of the net force (gravity included)
against that component's velocity; it removes energy without a viscous drag on steady motion. A kinematic
sphere keeps its velocity (free = 0). Written without branches: this runs for every sphere every step.
"""
import numpy as np
from numba import njit


@njit(cache=True, nogil=True, inline="always", no_cpython_wrapper=True)
def step_sphere(i, pos, vel, omega, force, torque, mass, inv_mass, inv_inertia, kinematic, gravity, cundall, dt):
    free = 0.0 if kinematic[i] else 1.0
    scale_v = free * dt * inv_mass[i]
    scale_w = free * dt * inv_inertia[i]
    m = mass[i]
    for k in range(3):
        f = force[i, k] + m * gravity[k]
        t = torque[i, k]
        v = vel[i, k]
        w = omega[i, k]
        f -= cundall * abs(f) * ((v > 0.0) - (v < 0.0))
        t -= cundall * abs(t) * ((w > 0.0) - (w < 0.0))
        v += scale_v * f
        vel[i, k] = v
        omega[i, k] = w + scale_w * t
        pos[i, k] += dt * v


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def cundall_damping(force, velocity, alpha):
    """Local non-viscous damping: each component loses alpha |F| against its velocity."""
    for k in range(3):
        if velocity[k] > 0.0:
            force[k] -= alpha * abs(force[k])
        elif velocity[k] < 0.0:
            force[k] += alpha * abs(force[k])


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def place_facets(vert_local, u_start, u_end, frac, vert_body, rot, centre, verts):
    """Facet vertices at fraction `frac` of the window: the FE displacement interpolated in time, then, for a
    vertex of a moving body (vert_body >= 0, its position relative to the body's centre as drawn in
    vert_local), the body's rigid motion at this step (rot, centre: (n_bodies, 3, 3), (n_bodies, 3))."""
    for v in range(verts.shape[0]):
        x = vert_local[v, 0] + u_start[v, 0] + frac * (u_end[v, 0] - u_start[v, 0])
        y = vert_local[v, 1] + u_start[v, 1] + frac * (u_end[v, 1] - u_start[v, 1])
        z = vert_local[v, 2] + u_start[v, 2] + frac * (u_end[v, 2] - u_start[v, 2])
        b = vert_body[v]
        if b < 0:
            verts[v, 0], verts[v, 1], verts[v, 2] = x, y, z
            continue
        r = rot[b]
        verts[v, 0] = r[0, 0] * x + r[0, 1] * y + r[0, 2] * z + centre[b, 0]
        verts[v, 1] = r[1, 0] * x + r[1, 1] * y + r[1, 2] * z + centre[b, 1]
        verts[v, 2] = r[2, 0] * x + r[2, 1] * y + r[2, 2] * z + centre[b, 2]


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def add_in_body_frame(vertex_force_sum, vertex_force, vert_body, rot):
    """Adds this step's vertex forces into the window's sum, those on a moving body's vertices turned into its
    own axes with this step's rotation (R^T f), as its elastic solve wants them: a turning body's load summed in
    the world's axes would be smeared over the window's turn."""
    for v in range(vertex_force_sum.shape[0]):
        fx, fy, fz = vertex_force[v, 0], vertex_force[v, 1], vertex_force[v, 2]
        b = vert_body[v]
        if b < 0:
            vertex_force_sum[v, 0] += fx
            vertex_force_sum[v, 1] += fy
            vertex_force_sum[v, 2] += fz
            continue
        r = rot[b]
        vertex_force_sum[v, 0] += r[0, 0] * fx + r[1, 0] * fy + r[2, 0] * fz
        vertex_force_sum[v, 1] += r[0, 1] * fx + r[1, 1] * fy + r[2, 1] * fz
        vertex_force_sum[v, 2] += r[0, 2] * fx + r[1, 2] * fy + r[2, 2] * fz


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def facet_velocities(u_start, u_end, window, vert_body, rot, centre, velocity, omega, verts, vert_vel, vert_omega):
    """Facet vertex velocities at this step's vertices: the FE displacement's rate, turned with its body, plus the
    rigid motion's velocity field at the half step before, velocity + omega x (x - c) (velocity, omega:
    (n_bodies, 3); solver._kinematics), and the body's omega at each vertex (vert_omega); returns whether any
    facet moves, so that their planes need updating every step."""
    moving = velocity.shape[0] > 0
    for v in range(vert_vel.shape[0]):
        rx = (u_end[v, 0] - u_start[v, 0]) / window
        ry = (u_end[v, 1] - u_start[v, 1]) / window
        rz = (u_end[v, 2] - u_start[v, 2]) / window
        if rx != 0.0 or ry != 0.0 or rz != 0.0:
            moving = True
        b = vert_body[v]
        if b < 0:
            vert_vel[v, 0], vert_vel[v, 1], vert_vel[v, 2] = rx, ry, rz
            vert_omega[v, 0], vert_omega[v, 1], vert_omega[v, 2] = 0.0, 0.0, 0.0
            continue
        r, w = rot[b], omega[b]
        dx, dy, dz = verts[v, 0] - centre[b, 0], verts[v, 1] - centre[b, 1], verts[v, 2] - centre[b, 2]
        vert_vel[v, 0] = r[0, 0] * rx + r[0, 1] * ry + r[0, 2] * rz + velocity[b, 0] + w[1] * dz - w[2] * dy
        vert_vel[v, 1] = r[1, 0] * rx + r[1, 1] * ry + r[1, 2] * rz + velocity[b, 1] + w[2] * dx - w[0] * dz
        vert_vel[v, 2] = r[2, 0] * rx + r[2, 1] * ry + r[2, 2] * rz + velocity[b, 2] + w[0] * dy - w[1] * dx
        vert_omega[v, 0], vert_omega[v, 1], vert_omega[v, 2] = w[0], w[1], w[2]
    return moving


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def moving_facets(tri, vert_body, u_start, u_end):
    """(nf,) whether a facet moves in this window: a corner of a moving body or displaced by the FE body."""
    moving = np.zeros(tri.shape[0], np.bool_)
    for f in range(tri.shape[0]):
        for c in range(3):
            v = tri[f, c]
            if vert_body[v] >= 0 or u_end[v, 0] != u_start[v, 0] or u_end[v, 1] != u_start[v, 1] \
                    or u_end[v, 2] != u_start[v, 2]:
                moving[f] = True
    return moving
