"""The spheres a scene will have, known before the run (placed, read from files, generated, packed): the smallest
of each material and the most there will ever be, which the time step, the bonds' step and the kernel choice
ask."""
from __future__ import annotations

import math

from cosim_common import spherefiles

from . import packing


def smallest_spheres(dem) -> dict[str, tuple[float, float]]:
    """Per material: (smallest radius, density of that sphere) over the placed and generated spheres."""
    out: dict[str, tuple[float, float]] = {}
    items = [(s.material, s.radius, s.density or dem.material(s.material).density) for s in dem.spheres]
    items += [(f.material, float(spherefiles.read(f.file).radius.min()), f.density or dem.material(f.material).density)
              for f in dem.sphere_files]
    items += [(g.material, g.radius_min, dem.material(g.material).density) for g in dem.generate]
    items += [(g.material, float(packing.radii(g).min()), dem.material(g.material).density) for g in dem.pack]
    for name, radius, density in items:
        if density is None:
            continue
        mass = 4.0 / 3.0 * math.pi * radius ** 3 * density
        if name not in out or mass < 4.0 / 3.0 * math.pi * out[name][0] ** 3 * out[name][1]:
            out[name] = (radius, density)
    return out


def sphere_count(dem) -> int:
    """The most spheres the scene will ever have (placed, read, generated, packed)."""
    return (len(dem.spheres) + sum(len(spherefiles.read(f.file)) for f in dem.sphere_files)
            + sum(g.count for g in dem.generate) + sum(len(packing.radii(g)) for g in dem.pack))
