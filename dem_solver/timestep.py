"""The DEM's time step, its one owner: the critical step of the explicit integrator (from the scene's contact
laws and particle masses), the scene's step checked against it, and the steps of a coupling window."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cosim_common.steps import whole_steps

from . import bonds
from .laws import LAWS, table
from .sphere_sizes import smallest_spheres, sphere_count


@dataclass(frozen=True)
class Particle:
    """What a law's critical step needs of the particle it holds: the smallest sphere of a material, or one
    polyhedron. pair_mass and pair_inertia: halved when two equal bodies can meet."""
    kind: str  # "sphere" or "polyhedron"
    material: object
    radius: float
    density: float
    mass: float
    pair_mass: float
    pair_inertia: float = 0.0
    contacts: float = 0.0  # shear springs of the simultaneous contacts of a polyhedron


# A polyhedron's simultaneous contacts: each wall, body or patch of facets it rests on is one contact with one
# shear spring (poly_facet.patch_forces), however finely the facets are cut; three hold a body in place.
SIMULTANEOUS_CONTACTS = 3.0


def _particles(dem) -> list[Particle]:
    several = sphere_count(dem) > 1
    out = []
    for name, (radius, density) in smallest_spheres(dem).items():
        mass = 4.0 / 3.0 * math.pi * radius ** 3 * density
        out.append(Particle("sphere", dem.material(name), radius, density, mass, mass / (2.0 if several else 1.0)))
    if dem.polyhedra:
        from .polyhedra.bodies import shapes_of
        pair = 2.0 if len(dem.polyhedra) > 1 else 1.0
        for p, (shape, _, _) in zip(dem.polyhedra, shapes_of(dem)):
            density = dem.material(p.material).density
            out.append(Particle("polyhedron", dem.material(p.material), shape.radius, density,
                                density * shape.volume, density * shape.volume / pair,
                                density * float(np.diag(shape.inertia).min()) / pair, SIMULTANEOUS_CONTACTS))
    return out


def critical_dt(dem, laws: table.LawTable) -> float:
    """Stability limit of the step for the stiffest contact the scene can form: the smallest of every law's
    own limit (its module's critical_dt) over the particles it holds, and the bonds' (bonds.py). It does not
    depend on the facets: a polyhedron on a finely cut tool makes one contact with it.

    A sphere meets a law of polyhedra only on a polyhedron: those rows are its pairs with the polyhedra's
    materials; every other law acts on a particle through any row of its material.
    """
    names, params = laws.names, laws.params
    poly = [names.index(p.material) for p in dem.polyhedra]
    best = math.inf
    for particle in _particles(dem):
        rows = params[names.index(particle.material.name)]
        for law in LAWS:
            if particle.kind == "sphere" and law.PARTICLES == "polyhedra":
                mine = rows[poly]
            elif particle.kind == "polyhedron" and law.PARTICLES == "spheres":
                continue
            else:
                mine = rows
            best = min(best, law.critical_dt(mine[mine[:, table.LAW] == law.ID], particle))
    return min(best, bonds.critical_dt(dem))


@dataclass(frozen=True)
class StepPlan:
    critical_dt: float
    dt: float
    steps_per_window: int
    above_critical: str | None  # why the scene's own step is above the critical one, or None


def plan(dem, window: float, laws: table.LawTable) -> StepPlan:
    """The run's step for a coupling window: the scene's own, or dt_safety x the critical one, shortened to
    a whole number of steps per window (the fewest whose length is at most the one wanted)."""
    dt_crit = critical_dt(dem, laws)
    dt_wanted = dem.dt if dem.dt is not None else dem.dt_safety * dt_crit
    steps = whole_steps(window, dt_wanted)
    return StepPlan(dt_crit, window / steps, steps, above_critical(dem, dt_crit))


def above_critical(dem, dt_crit: float) -> str | None:
    """Why the scene's own step is above the critical one, or None (no step of its own, or a stable one)."""
    if dem.dt is not None and dem.dt > dt_crit:
        return f"dem.dt = {dem.dt:g} s is above the critical time step {dt_crit:.3g} s"
    return None
