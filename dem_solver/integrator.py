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
