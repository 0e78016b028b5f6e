"""The DEM's kernels compiled ahead of a run: for one scene, or for every kind of scene.

A stand-in of the scene (its own DEM section, so the same laws, particle counts and kernel choices; where the
run has FE facets, one large facet far from everything) advances one step, so every kernel the run calls is
typed as the run will type it and lands in numba's cache. A marker per kernel variant and state of the sources
tells a later run that there is nothing left to compile.
"""
from __future__ import annotations

import time

import numpy as np

from cosim_common.kernel_cache import is_compiled, mark_compiled
from cosim_common.scene import DemSpec, build

from .shapes import FacetMesh, read_surface
from .kernels import PARALLEL_FROM_SPHERES, kernel_variant
from .solver import DemSolver

# Cold compile times of the variants measured alone on 2 cores (BENCHMARKS.md, "One engine for every shape" for
# spheres serial and polyhedra serial; the others grown by the same share from "Start-up, compile and threading
# layers"), for the first run's message; an unmeasured variant says nothing about its length.
COMPILE_SECONDS = {"dem-spheres-serial": 44, "dem-spheres-parallel": 48, "dem-polyhedra-serial": 110,
                   "dem-polyhedra-spheres-serial": 85}
# One step of the stand-in: the window is far below any time step, so steps_per_window is 1.
STAND_IN_WINDOW = 1e-12
FAR = 1e6


def stand_in_facets(spec: DemSpec, fe_body: bool) -> FacetMesh:
    """The run's facet mesh where it is the scene's own file; for an FE body's facets one triangle far away and
    so large that no body fits under it (it must not lower the step of polyhedra)."""
    if spec.facet_mesh is not None:
        m = spec.facet_mesh
        return FacetMesh.build(*read_surface(m.file, m.scale, m.offset, m.flip_normals))
    if fe_body:
        corners = np.array([[FAR, FAR, FAR], [3 * FAR, FAR, FAR], [FAR, 3 * FAR, FAR]])
        return FacetMesh.build(corners, np.array([[0, 1, 2]], dtype=np.int64))
    return FacetMesh.empty()


def status(spec: DemSpec) -> dict:
    variant = kernel_variant(spec)
    # a variant with effects (dem-spheres-serial+wear) compiles their few kernels on top of its kind's
    kind = variant.split("+")[0]
    return {"variant": variant, "compiled": is_compiled(variant), "estimate_s": COMPILE_SECONDS.get(kind)}


def compile_for(spec: DemSpec, fe_body: bool) -> float:
    """Compiles (or loads) every kernel a run of this scene calls; returns the seconds it took."""
    started = time.perf_counter()
    solver = DemSolver(spec, stand_in_facets(spec, fe_body), STAND_IN_WINDOW)
    solver.advance(np.zeros((solver.n_fe_vertices, 3)))
    mark_compiled(kernel_variant(spec))
    return time.perf_counter() - started


def _stand_in_section(polyhedra: int, spheres: int) -> dict:
    """A DEM section of each kind of scene: every law, friction and rolling, a wall, spheres on a lattice."""
    side = max(1, round(spheres ** (1 / 3) + 0.5))
    lattice = [{"radius": 0.004, "material": "grain", "position": [0.01 * (k % side), 0.01 * (k // side % side),
                                                                   0.05 + 0.01 * (k // side ** 2)]}
               for k in range(spheres)]
    volumetric = {"law": "volumetric", "volumetric_stiffness": 5e10, "tangential_stiffness": 1e7,
                  "friction_angle": 0.5}
    section = {"materials": [{"name": "grain", "density": 2600.0, "young": 1e8}, {"name": "rock", "density": 2700.0},
                             {"name": "steel"}],
               "facet_material": "steel",
               "contact": {"law": "hertz_mindlin", "restitution": 0.5, "friction": 0.5, "rolling_friction": 0.1},
               "contact_pairs": [{"materials": ["grain", "steel"], "law": "linear", "stiffness": 1e5,
                                  "restitution": 0.5, "friction": 0.5},
                                 {"materials": ["rock", "steel"], **volumetric},
                                 {"materials": ["rock", "rock"], **volumetric},
                                 {"materials": ["rock", "grain"], **volumetric}],
               "walls": [{"point": [0.0, 0.0, -1.0], "normal": [0.0, 0.0, 1.0]}],
               "spheres": lattice}
    if polyhedra:
        cube = [[x, y, z] for x in (0.0, 0.02) for y in (0.0, 0.02) for z in (0.0, 0.02)]
        section["polyhedra"] = [{"vertices": cube, "position": [0.5, 0.5, 0.5 + 0.1 * k], "material": "rock"}
                                for k in range(polyhedra)]
    return section


def every_kind() -> list[DemSpec]:
    """Stand-ins of every kernel variant: spheres (serial and parallel), one polyhedron or several, alone and
    with spheres."""
    shapes = [(0, 2), (0, PARALLEL_FROM_SPHERES)] + [(rocks, spheres) for rocks in (1, 2)
                                                      for spheres in (0, 2, PARALLEL_FROM_SPHERES)]
    return [build(DemSpec, _stand_in_section(poly, n), "dem") for poly, n in shapes]
