"""Damping coefficients that give a wanted coefficient of restitution with the no-tension clamp in place.

The textbook zeta(e) of a linear spring-dashpot assumes the dashpot may pull at the end of the contact; with the
clamp the contact ends earlier (when the force reaches zero) and the restitution comes out higher. The laws are
scale-free in their dimensionless form (each law's `unit_impact_force`, e.g. x'' = -(x + 2 zeta x') and
x'' = -(x^1.5 + alpha x^0.25 x')), so the restitution depends on the damping coefficient alone: it is solved
once per value by bisection on an accurate integration of that one equation. The stepper meets that continuous
impact at its own step by the rule of `dashpot.py`.
"""
from __future__ import annotations

from functools import lru_cache

from numba import njit

from .dispatch import by_law

unit_impact_force = by_law("unit_impact_force", "spheres")


@njit(cache=True, nogil=True, no_cpython_wrapper=True)
def _accel(law, x, v, c):
    f = unit_impact_force(law, x, v, c)
    return -f if f > 0.0 else 0.0


@njit(cache=True, nogil=True)
def _rebound_speed(law, c, h):
    """Impact at unit speed; the speed when the force has fallen back to zero (RK4)."""
    x, v = 0.0, 1.0
    for _ in range(100_000_000):
        k1x, k1v = v, _accel(law, x, v, c)
        k2x, k2v = v + 0.5 * h * k1v, _accel(law, x + 0.5 * h * k1x, v + 0.5 * h * k1v, c)
        k3x, k3v = v + 0.5 * h * k2v, _accel(law, x + 0.5 * h * k2x, v + 0.5 * h * k2v, c)
        k4x, k4v = v + h * k3v, _accel(law, x + h * k3x, v + h * k3v, c)
        x += h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x)
        v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v)
        if v < 0.0 and (x <= 0.0 or _accel(law, x, v, c) == 0.0):
            return -v
    return 0.0


@lru_cache(maxsize=None)
def damping_for_restitution(law: int, restitution: float) -> float:
    """zeta (linear) or alpha (Hertz) whose clamped impact rebounds at `restitution` times the impact speed;
    law: the law's ID."""
    if restitution >= 1.0:
        return 0.0
    lo, hi = 0.0, 1.0
    while _rebound_speed(law, hi, 1e-3) > restitution:
        hi *= 2.0
        if hi > 1e6:
            break
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if _rebound_speed(law, mid, 1e-3) > restitution:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)
