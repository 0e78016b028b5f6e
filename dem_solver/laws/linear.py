"""Linear spring-dashpot normal law, F = k*delta + c*d(delta)/dt, never pulling.

The dashpot is c = 2*zeta*sqrt(m* k) with zeta solved for the wanted restitution with the clamp in place
(`restitution.py`), so the measured restitution is the input one.
"""
import math

from numba import njit


@njit(cache=True, nogil=True)
def normal_force(overlap, overlap_rate, stiffness, damping_ratio, effective_mass):
    force = stiffness * overlap + 2.0 * damping_ratio * math.sqrt(effective_mass * stiffness) * overlap_rate
    return force if force > 0.0 else 0.0
