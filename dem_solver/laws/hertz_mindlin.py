"""Hertz normal law with Tsuji-type damping, and the Mindlin no-slip tangential stiffness.

F_n = k_h delta^(3/2) + alpha sqrt(m* k_h) delta^(1/4) d(delta)/dt with k_h = 4/3 E* sqrt(R*); this damping
makes the restitution independent of the impact speed, and alpha is solved once per restitution with the
no-tension clamp in place (`restitution.py`). Tangential stiffness k_t = 8 G* sqrt(R* delta).
"""
import math

from numba import njit


@njit(cache=True, nogil=True)
def normal_force(overlap, overlap_rate, e_star, r_star, alpha, effective_mass):
    k_h = 4.0 / 3.0 * e_star * math.sqrt(r_star)
    root = math.sqrt(overlap)
    force = k_h * overlap * root + alpha * math.sqrt(effective_mass * k_h) * math.sqrt(root) * overlap_rate
    return force if force > 0.0 else 0.0


@njit(cache=True, nogil=True)
def tangential_stiffness(overlap, g_star, r_star):
    return 8.0 * g_star * math.sqrt(r_star * overlap)
