"""Explicit time integration (symplectic Euler: velocity first, then position)."""
from numba import njit


@njit(cache=True, nogil=True)
def step_translation(pos, vel, force, inv_mass, gravity, dt):
    for i in range(pos.shape[0]):
        for k in range(3):
            vel[i, k] += dt * (force[i, k] * inv_mass[i] + gravity[k])
            pos[i, k] += dt * vel[i, k]
