"""Critical time steps of the explicit integrator."""
from __future__ import annotations

import math


def damping_ratio(restitution: float) -> float:
    """Viscous damping ratio of a linear spring-dashpot that gives the coefficient of restitution e."""
    log_e = math.log(restitution)
    return -log_e / math.sqrt(math.pi ** 2 + log_e ** 2)


def critical_dt_linear(dem) -> float:
    """Stability limit of the central-difference step for the stiffest linear contact of the scene.

    A sphere against a rigid facet (effective mass m) and two equal spheres (m/2) bound the pairs; the
    dashpot lowers the limit to 2/w0 (sqrt(1+z^2) - z).
    """
    masses = [4.0 / 3.0 * math.pi * s.radius ** 3 * s.density for s in dem.spheres]
    m_eff = min(masses) / (2.0 if len(masses) > 1 else 1.0)
    omega = math.sqrt(dem.contact.stiffness / m_eff)
    zeta = damping_ratio(dem.contact.restitution)
    return 2.0 / omega * (math.sqrt(1.0 + zeta ** 2) - zeta)
