"""Linear spring-dashpot normal law, F = k*delta + c*d(delta)/dt, never pulling; a linear tangential spring.

The dashpot is c = 2*zeta*sqrt(m* k) with zeta solved for the wanted restitution with the clamp in place
(`restitution.py`), so the measured restitution is the input one.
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
    row[DAMP] = damping(ID, contact.restitution)
    row[MU] = contact.friction
    row[MU_ROLL] = contact.rolling_friction


def describe(contact, own: Parameters) -> str:
    return f"e = {contact.restitution:g}, k = {own.stiffness:g} N/m"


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


KERNELS = ("normal_force", "force_and_tangent_stiffness", "unit_impact_force")


def _compiled() -> dict:
    """The law's kernels, compiled on first use (`lazy.py`)."""
    from numba import njit

    @njit(cache=True, nogil=True)
    def normal_force(overlap, overlap_rate, stiffness, damping_ratio, effective_mass):
        force = stiffness * overlap + 2.0 * damping_ratio * math.sqrt(effective_mass * stiffness) * overlap_rate
        return force if force > 0.0 else 0.0

    @njit(inline="always")
    def force_and_tangent_stiffness(p, overlap, rate, r_eff, m_eff):
        return normal_force(overlap, rate, p[KN], p[DAMP], m_eff), p[KS]

    @njit(inline="always")
    def unit_impact_force(x, v, c):
        """The law in its dimensionless form, x'' = -(x + 2 zeta x'), for the damping of a restitution."""
        return x + 2.0 * c * v

    return {"normal_force": normal_force,
            "force_and_tangent_stiffness": force_and_tangent_stiffness,
            "unit_impact_force": unit_impact_force}


__getattr__ = kernels_on_first_use(__name__, KERNELS, _compiled)
