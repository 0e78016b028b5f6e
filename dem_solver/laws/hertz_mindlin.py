"""Hertz normal law with Tsuji-type damping, and the Mindlin no-slip tangential stiffness.

F_n = k_h delta^(3/2) + alpha sqrt(m* k_h) delta^(1/4) d(delta)/dt with k_h = 4/3 E* sqrt(R*); this damping
makes the restitution independent of the impact speed, and alpha is solved once per restitution with the
no-tension clamp in place (`restitution.py`). The dashpot takes the velocity of `dashpot.py` and, in the step a
contact starts, its impulse since that start, so the measured restitution is the input one at the automatic
step (within 1 % on average and 3 % at any arrival phase, e = 0.1 to 0.95: tests/test_restitution_phases.py).
Tangential stiffness k_t = 8 G* sqrt(R* delta).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cosim_common.scene import SceneError

from .columns import DAMP, E_STAR, G_STAR, MU, MU_ROLL
from .lazy import kernels_on_first_use

NAME = "hertz_mindlin"
ID = 1
PARTICLES = "spheres"
DOC = "Hertz-Mindlin (no-slip) from the materials' young and poisson"


@dataclass(kw_only=True)
class Parameters:
    """None of its own: E and nu are the materials'."""


def _inverse_modulus(material) -> tuple[float, float]:
    """(1 - nu^2)/E and 2 (2 - nu)(1 + nu)/E of one side of a contact (0 when rigid)."""
    if material.young is None:
        return 0.0, 0.0
    nu = material.poisson
    return (1.0 - nu * nu) / material.young, 2.0 * (2.0 - nu) * (1.0 + nu) / material.young


def fill(row, contact, own: Parameters, material_a, material_b, damping) -> None:
    ea, ga = _inverse_modulus(material_a)
    eb, gb = _inverse_modulus(material_b)
    # two rigid materials (e.g. the implicit 'default' no particle uses) make no Hertz contact
    row[E_STAR] = 1.0 / (ea + eb) if ea + eb > 0 else 0.0
    row[G_STAR] = 1.0 / (ga + gb) if ga + gb > 0 else 0.0
    row[DAMP] = damping(ID, contact.sphere_restitution)
    row[MU] = contact.friction
    row[MU_ROLL] = contact.rolling_friction


def check(dem, contact, own: Parameters, path: str) -> None:
    materials = contact.materials or dem.material_names()
    if all(dem.material(m).young is None for m in materials):
        raise SceneError(f"{path}: the Hertz-Mindlin law needs materials.young")


def describe(contact, own: Parameters) -> str:
    return f"e = {contact.sphere_restitution:g}"


def critical_dt(rows, particle) -> float:
    """The Rayleigh-wave time of the smallest sphere, pi R sqrt(rho/G)/(0.1631 nu + 0.8766)."""
    material = particle.material
    if not len(rows) or material.young is None:
        return math.inf
    shear = material.young / (2.0 * (1.0 + material.poisson))
    return math.pi * particle.radius * math.sqrt(particle.density / shear) / (0.1631 * material.poisson + 0.8766)


def tangent(rows, contacts):
    """(dF_n/d delta = 2 E* sqrt(R* delta), the dashpot's alpha sqrt(m* k_h) delta^(1/4), k_t = 8 G* sqrt(R* delta))
    of touching contacts."""
    r, delta = contacts.radius, contacts.overlap
    k_h = 4.0 / 3.0 * rows[:, E_STAR] * np.sqrt(r)
    return (2.0 * rows[:, E_STAR] * np.sqrt(r * delta), rows[:, DAMP] * np.sqrt(contacts.mass * k_h) * delta ** 0.25,
            8.0 * rows[:, G_STAR] * np.sqrt(r * delta))


KERNELS = ("normal_force", "tangential_stiffness", "force_and_tangent_stiffness", "unit_impact_force",
           "elastic_energy")


def _compiled() -> dict:
    """The law's kernels, compiled on first use (`lazy.py`)."""
    from numba import njit

    from . import dashpot

    @njit(cache=True, nogil=True, no_cpython_wrapper=True)
    def normal_force(overlap, overlap_rate, e_star, r_star, alpha, effective_mass, dt):
        k_h = 4.0 / 3.0 * e_star * math.sqrt(r_star)
        root = math.sqrt(overlap)
        viscous = alpha * math.sqrt(effective_mass * k_h)  # the dashpot is viscous delta^(1/4) d(delta)/dt
        rate = dashpot.velocity(overlap_rate, viscous * math.sqrt(root), effective_mass, dt)
        if dashpot.starts_this_step(overlap, overlap_rate, dt):
            # its impulse from the contact's start to the step's end, 4/5 viscous delta^(5/4), over the step
            reached = overlap + 0.5 * dt * rate
            damping = 0.8 * viscous * reached * math.sqrt(math.sqrt(reached)) / dt
        else:
            damping = viscous * math.sqrt(root) * rate
        force = k_h * overlap * root + damping
        return force if force > 0.0 else 0.0

    @njit(cache=True, nogil=True, no_cpython_wrapper=True)
    def tangential_stiffness(overlap, g_star, r_star):
        return 8.0 * g_star * math.sqrt(r_star * overlap)

    @njit(inline="always")
    def force_and_tangent_stiffness(p, overlap, rate, r_eff, m_eff, dt):
        return (normal_force(overlap, rate, p[E_STAR], r_eff, p[DAMP], m_eff, dt),
                tangential_stiffness(overlap, p[G_STAR], r_eff))

    @njit(inline="always", no_cpython_wrapper=True)
    def unit_impact_force(x, v, c):
        """The law in its dimensionless form, x'' = -(x^1.5 + alpha x^0.25 x'), for the damping of a restitution."""
        xp = x if x > 0.0 else 0.0
        return xp * math.sqrt(xp) + c * math.sqrt(math.sqrt(xp)) * v

    @njit(inline="always")
    def elastic_energy(p, overlap, r_eff):
        """The Hertzian spring's stored energy 2/5 k_h delta^(5/2) (k_h delta^(3/2) its gradient) and the
        tangential spring's stiffness at this overlap."""
        k_h = 4.0 / 3.0 * p[E_STAR] * math.sqrt(r_eff)
        return 0.4 * k_h * overlap * overlap * math.sqrt(overlap), tangential_stiffness(overlap, p[G_STAR], r_eff)

    return {"normal_force": normal_force,
            "tangential_stiffness": tangential_stiffness,
            "force_and_tangent_stiffness": force_and_tangent_stiffness,
            "unit_impact_force": unit_impact_force,
            "elastic_energy": elastic_energy}


__getattr__ = kernels_on_first_use(__name__, KERNELS, _compiled)
