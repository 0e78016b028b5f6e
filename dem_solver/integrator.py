"""Explicit time integration of one sphere: symplectic Euler (velocity first, then position), i.e. leapfrog.

Cundall's non-viscous damping takes alpha*|F| off each component of the net force (gravity included)
against that component's velocity; it removes energy without a viscous drag on steady motion. A kinematic
sphere keeps its velocity (free = 0). Written without branches: this runs for every sphere every step.
"""
from numba import njit


@njit(cache=True, nogil=True, inline="always")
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


@njit(cache=True, nogil=True)
def cundall_damping(force, velocity, alpha):
    """Local non-viscous damping: each component loses alpha |F| against its velocity."""
    for k in range(3):
        if velocity[k] > 0.0:
            force[k] -= alpha * abs(force[k])
        elif velocity[k] < 0.0:
            force[k] += alpha * abs(force[k])


@njit(cache=True, nogil=True)
def facet_velocities(u_start, u_end, kin_vel, window, vert_vel):
    """Facet vertex velocities over a window (the FE displacement's rate plus the kinematic motion); returns
    whether any facet moves, so that their planes need updating every step."""
    moving = False
    for v in range(vert_vel.shape[0]):
        for k in range(3):
            vert_vel[v, k] = (u_end[v, k] - u_start[v, k]) / window + kin_vel[v, k]
            if vert_vel[v, k] != 0.0:
                moving = True
    return moving


@njit(cache=True, nogil=True)
def place_facets(vert_ref, u_start, u_end, kin_disp, frac, verts):
    """Facet vertices at fraction `frac` of the window: FE displacement interpolated in time, plus the rigid
    kinematic displacement."""
    for v in range(verts.shape[0]):
        for k in range(3):
            verts[v, k] = vert_ref[v, k] + u_start[v, k] + frac * (u_end[v, k] - u_start[v, k]) + kin_disp[v, k]
