"""Explicit time integration of one sphere: symplectic Euler (velocity first, then position), i.e. leapfrog.

Cundall's non-viscous damping takes alpha*|F| off each component of the net force (gravity included)
against that component's velocity; it removes energy without a viscous drag on steady motion.
"""
import math

from numba import njit


@njit(cache=True, nogil=True)
def step_sphere(i, pos, vel, omega, force, torque, mass, inv_mass, inv_inertia, kinematic, gravity, cundall, dt):
    if kinematic[i]:
        for k in range(3):
            pos[i, k] += dt * vel[i, k]
        return
    for k in range(3):
        f = force[i, k] + mass[i] * gravity[k]
        t = torque[i, k]
        if cundall > 0.0:
            f -= cundall * abs(f) * math.copysign(1.0, vel[i, k]) if vel[i, k] != 0.0 else 0.0
            t -= cundall * abs(t) * math.copysign(1.0, omega[i, k]) if omega[i, k] != 0.0 else 0.0
        vel[i, k] += dt * f * inv_mass[i]
        omega[i, k] += dt * t * inv_inertia[i]
        pos[i, k] += dt * vel[i, k]
