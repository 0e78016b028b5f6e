"""Linear spring-dashpot normal law, F = k*delta + c*d(delta)/dt, never pulling; a linear tangential spring.

The dashpot is c = 2*zeta*sqrt(m* k) with zeta solved for the wanted restitution with the clamp in place
(`restitution.py`); the force of a step is the law's average over the step, its start and clamp included, with
the dashpot's velocity of `dashpot.py`, so the measured restitution is the input one at the automatic step
(within 1 % on average and 3 % at any arrival phase, e = 0.1 to 0.95: tests/test_restitution_phases.py).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from cosim_common.scene.core import spec

from .columns import DAMP, KN, KS, MU, MU_ROLL
from .lazy import kernels_on_first_use

NAME = "linear"
ID = 0
PARTICLES = "spheres"
DOC = "linear spring-dashpot normal law and a linear tangential spring"


@dataclass(kw_only=True)
class Parameters:
    stiffness: float = spec(doc="normal spring stiffness", unit="N/m", gt=0)
    tangential_stiffness: Optional[float] = spec(None, doc="tangential spring stiffness (left out: 2/7 of the "
                                                 "normal one)", unit="N/m", gt=0)


def fill(row, contact, own: Parameters, material_a, material_b, damping) -> None:
    row[KN] = own.stiffness
    row[KS] = own.tangential_stiffness if own.tangential_stiffness is not None else 2 / 7 * own.stiffness
    row[DAMP] = damping(ID, contact.sphere_restitution)
    row[MU] = contact.friction
    row[MU_ROLL] = contact.rolling_friction


def describe(contact, own: Parameters) -> str:
    return f"e = {contact.sphere_restitution:g}, k = {own.stiffness:g} N/m"


def critical_dt(rows, particle) -> float:
    """A mass on a spring, with the effective mass of two equal spheres, and the tangential spring with the
    rotation (omega^2 = 3.5 k_t/m*); the dashpot lowers it to 2/w (sqrt(1+z^2) - z)."""
    best = math.inf
    for p in rows:
        omega = math.sqrt(max(p[KN], 3.5 * p[KS] if p[MU] > 0 else 0.0) / particle.pair_mass)
        zeta = p[DAMP]
        best = min(best, 2.0 / omega * (math.sqrt(1.0 + zeta ** 2) - zeta))
    return best


def tangent(rows, contacts):
    """(dF_n/d delta, the dashpot's c, the tangential spring) of touching contacts: k, 2 zeta sqrt(m* k), k_t."""
    k = rows[:, KN]
    return k, 2.0 * rows[:, DAMP] * np.sqrt(contacts.mass * k), rows[:, KS]


KERNELS = ("normal_force", "force_and_tangent_stiffness", "unit_impact_force", "elastic_energy")


def _compiled() -> dict:
    """The law's kernels, compiled on first use (`lazy.py`)."""
    from numba import njit

    from . import dashpot

    @njit(cache=True, nogil=True, no_cpython_wrapper=True)
    def normal_force(overlap, overlap_rate, stiffness, damping_ratio, effective_mass, dt):
        """The force averaged over the step of length dt around now: over a step the overlap grows at a constant
        rate, so the unclamped force is linear in time and its clamped average is exact."""
        damping = 2.0 * damping_ratio * math.sqrt(effective_mass * stiffness)
        rate = dashpot.velocity(overlap_rate, damping, effective_mass, dt)
        force = stiffness * overlap + damping * rate
        slope = stiffness * rate
        starts = dashpot.starts_this_step(overlap, overlap_rate, dt)
        if not starts and force >= 0.5 * dt * abs(slope):
            return force  # pushing over the whole step, as nearly every contact: its mean is its value now
        first = -overlap / overlap_rate if starts else -0.5 * dt
        last = 0.5 * dt
        # the clamp: the part of the step where the force would pull counts as zero
        if slope > 0.0:
            first = max(first, -force / slope)
        elif slope < 0.0:
            last = min(last, -force / slope)
        elif force <= 0.0:
            return 0.0
        if last <= first:
            return 0.0
        return (last - first) / dt * (force + slope * 0.5 * (first + last))

    @njit(inline="always")
    def force_and_tangent_stiffness(p, overlap, rate, r_eff, m_eff, dt):
        return normal_force(overlap, rate, p[KN], p[DAMP], m_eff, dt), p[KS]

    @njit(inline="always", no_cpython_wrapper=True)
    def unit_impact_force(x, v, c):
        """The law in its dimensionless form, x'' = -(x + 2 zeta x'), for the damping of a restitution."""
        return x + 2.0 * c * v

    @njit(inline="always")
    def elastic_energy(p, overlap, r_eff):
        """The normal spring's stored energy k delta^2 / 2 and the tangential spring's stiffness."""
        return 0.5 * p[KN] * overlap * overlap, p[KS]

    return {"normal_force": normal_force,
            "force_and_tangent_stiffness": force_and_tangent_stiffness,
            "unit_impact_force": unit_impact_force,
            "elastic_energy": elastic_energy}


__getattr__ = kernels_on_first_use(__name__, KERNELS, _compiled)
