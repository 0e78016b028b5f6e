"""The kernels a scene compiles: serial or parallel, and which shapes' and effects' code (engine.py prunes the
others on their None)."""
from __future__ import annotations

import numba

from cosim_common.scene import DemSpec

from . import poly_phases, sphere_phases
from .sphere_sizes import sphere_count

# Below this many spheres a step is too short for threads to win back what starting them costs each step
# (BENCHMARKS.md, "Serial or parallel kernels"): such scenes run, and compile, the serial kernels only, unless
# they have poly_phases.PARALLEL_FROM_BODIES polyhedra.
PARALLEL_FROM_SPHERES = 2000


def kernel_choice(spec: DemSpec) -> tuple:
    """The engine's compile-time choices for a scene: (sphere_phases.SERIAL or PARALLEL, None when the scene
    never has spheres else True, None when it has fewer than two polyhedra else True)."""
    n = sphere_count(spec)
    many = n >= PARALLEL_FROM_SPHERES or len(spec.polyhedra) >= poly_phases.PARALLEL_FROM_BODIES
    parallel = sphere_phases.PARALLEL if many and numba.get_num_threads() > 1 else sphere_phases.SERIAL
    return parallel, (None if n == 0 else True), (None if len(spec.polyhedra) < 2 else True)


def kernel_variant(spec: DemSpec) -> str:
    """A name for the set of kernels a scene compiles (the same name, the same compiled code): its kind, serial or
    parallel, and the effects whose kernels it compiles (records.Effects)."""
    parallel, spheres, pairs = kernel_choice(spec)
    kind = "spheres"
    if spec.polyhedra:
        kind = "polyhedra" + ("-pairs" if pairs else "") + ("-spheres" if spheres else "")
    effects = "".join(f"+{name}" for name, on in (("wear", spec.wear is not None), ("bonds", bool(spec.bonds)),
                                                   ("loads", bool(spec.loads))) if on)
    return f"dem-{kind}-{'serial' if parallel is None else 'parallel'}{effects}"
