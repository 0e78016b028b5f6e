"""Critical time steps of the explicit integrator, from the scene's contact laws and particle masses."""
from __future__ import annotations

import math

import numpy as np

from .laws import table
from .laws.volumetric import critical_time_step
from .laws.restitution import LINEAR


def _smallest_spheres(dem) -> dict[str, tuple[float, float]]:
    """Per material: (smallest radius, density of that sphere) over the placed and generated spheres."""
    out: dict[str, tuple[float, float]] = {}
    items = [(s.material, s.radius, s.density or dem.material(s.material).density) for s in dem.spheres]
    items += [(g.material, g.radius_min, dem.material(g.material).density) for g in dem.generate]
    for name, radius, density in items:
        if density is None:
            continue
        mass = 4.0 / 3.0 * math.pi * radius ** 3 * density
        if name not in out or mass < 4.0 / 3.0 * math.pi * out[name][0] ** 3 * out[name][1]:
            out[name] = (radius, density)
    return out


def critical_dt(dem, facet_area: float = 0.0) -> float:
    """Stability limit of the step for the stiffest contact the scene can form; facet_area: the typical (median)
    area of the scene's facets once they are known (0: not known), which sets how many of them a polyhedron
    can rest on at once.

    Linear law: a mass on a spring, with the smaller of two equal spheres' effective mass m/2, and the
    tangential spring with the rotation (omega^2 = 3.5 k_t/m*); the dashpot lowers it to 2/w (sqrt(1+z^2) - z).
    Hertz: the Rayleigh-wave time of the smallest sphere, pi R sqrt(rho/G)/(0.1631 nu + 0.8766).
    """
    names, params = table.build(dem)
    smallest = _smallest_spheres(dem)
    several = len(dem.spheres) + sum(g.count for g in dem.generate) > 1
    best = math.inf
    for a, (radius, density) in smallest.items():
        mass = 4.0 / 3.0 * math.pi * radius ** 3 * density
        m_eff = mass / (2.0 if several else 1.0)
        for j, b in enumerate(names):
            p = params[names.index(a), j]
            if p[table.LAW] == table.VOLUMETRIC:
                continue
            if p[table.LAW] == LINEAR:
                omega = math.sqrt(max(p[table.KN], 3.5 * p[table.KS] if p[table.MU] > 0 else 0.0) / m_eff)
                zeta = p[table.DAMP]
                best = min(best, 2.0 / omega * (math.sqrt(1.0 + zeta ** 2) - zeta))
            else:
                mat = dem.material(a)
                if mat.young is None:
                    continue
                shear = mat.young / (2.0 * (1.0 + mat.poisson))
                best = min(best, math.pi * radius * math.sqrt(density / shear) / (0.1631 * mat.poisson + 0.8766))
    return min(best, _polyhedra_dt(dem, names, params, facet_area))


def _polyhedra_dt(dem, names, params, facet_area: float) -> float:
    """Volumetric law: tangent stiffness k_n A with A = pi r^2 (bounds any cross-section), plus the shear
    springs of the simultaneous contacts (three, or as many facets as fit under the body's cross-section),
    halved when two equal bodies can meet; the same for the smallest sphere against a polyhedron."""
    from .polyhedra.bodies import shapes_of
    best = math.inf
    pair = 2.0 if len(dem.polyhedra) > 1 else 1.0
    for p, (shape, _, _) in zip(dem.polyhedra, shapes_of(dem)):
        density = dem.material(p.material).density
        row = params[names.index(p.material)]
        laws = row[row[:, table.LAW] == table.VOLUMETRIC]
        if not len(laws):
            continue
        r = shape.radius
        # a plate cut into facets smaller than the body: a contact (and a shear spring) on each facet under it
        contacts = max(3.0, math.ceil(math.pi * r * r / facet_area)) if facet_area > 0.0 else 3.0
        best = min(best, critical_time_step(density * shape.volume / pair,
                                            density * float(np.diag(shape.inertia).min()) / pair, r,
                                            float(laws[:, table.KN].max()), math.pi * r * r,
                                            contacts * float(laws[:, table.KS].max())))
    poly = [names.index(p.material) for p in dem.polyhedra]
    for a, (radius, density) in _smallest_spheres(dem).items():
        row = params[names.index(a), poly]
        laws = row[row[:, table.LAW] == table.VOLUMETRIC]
        if not len(laws):
            continue
        # A sphere against a polyhedron: the cap's cross-section is at most pi r^2 and its normal force passes
        # through the centre (no rocking); three shear springs act at the surface, a lever of r on I = 0.4 m r^2
        # (omega^2 = 3.5 k_s / m each).
        mass = 4.0 / 3.0 * math.pi * radius ** 3 * density
        omega2 = (float(laws[:, table.KN].max()) * math.pi * radius ** 2
                  + 3.0 * 3.5 * float(laws[:, table.KS].max())) / mass
        best = min(best, 2.0 / math.sqrt(omega2))
    return best
