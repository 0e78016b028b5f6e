"""Linear spring-dashpot normal law, F = k*delta + c*d(delta)/dt, never pulling."""
import math

from numba import njit


@njit(cache=True, nogil=True)
def normal_force(overlap, overlap_rate, stiffness, damping_ratio, effective_mass):
    force = stiffness * overlap + 2.0 * damping_ratio * math.sqrt(effective_mass * stiffness) * overlap_rate
    return force if force > 0.0 else 0.0
