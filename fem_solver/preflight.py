"""The FE solver's pre-flight face, the one module of the FE solver the master imports: what it asks of a
scene's [fem] before any process starts (the checks that need the FE solver's knowledge, the lines `cosim
check` prints, the linear solvers there are and the one `auto` takes), the FE kernels for `cosim warmup`, and
the FE body built in the master's own process for `fem-solver solve` (one-way from a force file) with the
errors a user meets.

Errors of the checks are `SceneError`s naming the key; the warnings returned are printed by the caller
(slivers). Every run's master loads this module before its solvers start, so it imports the FE modules
(scikit-fem, scipy) only where an answer needs them.
"""
from __future__ import annotations

from cosim_common.scene import SceneError

from .errors import MeshError, NonFiniteSolution, SolverUnavailable

__all__ = ["check", "lines", "solver_names", "resolve", "warm_up", "elastic_body", "MeshError",
           "NonFiniteSolution", "SolverUnavailable"]


def check(fem, path: str = "fem") -> list[str]:
    """Reads the mesh (a file's, or the block) and selects every boundary the scene names, so that a bad file,
    an empty selection or supports that leave the body free are reported at load with their key.

    A block whose boundaries are all its faces, with a whole face fixed, needs none of that (a face always
    selects triangles, and a face held in x, y, z stops every rigid motion): the master then does not load
    the FE modules at all.
    """
    if fem.solver != "auto":
        if fem.solver not in solver_names():
            raise SceneError(f"{path}.solver must be one of {', '.join(repr(n) for n in solver_names())}, "
                             f"got '{fem.solver}'")
        try:
            resolve(fem.solver)
        except SolverUnavailable as exc:
            raise SceneError(f"{path}.solver: {exc}") from None
    if fem.mesh.type == "block" and not fem.boundaries and fem.fixed:
        return []
    from .mesh import build_mesh, free_motions, select_facets, support_dofs
    try:
        body = build_mesh(fem.mesh, 0)
    except MeshError as exc:
        raise SceneError(f"{path}.mesh.path: {exc}") from None
    named = [(f"{path}.fixed[{i}]", n) for i, n in enumerate(fem.fixed)]
    named += [(f"{path}.supports[{i}].on", s.on) for i, s in enumerate(fem.supports)]
    named.append((f"{path}.interface", fem.interface))
    for key, name in named:
        try:
            select_facets(body, name, fem.boundaries)
        except MeshError as exc:
            raise SceneError(f"{key}: {exc}") from None
    held, _ = support_dofs(body, fem, 1)
    free = free_motions(body.mesh.p.T, held)
    if free:
        raise SceneError(f"{path}.fixed and {path}.supports leave the body free to move ({', '.join(free)})")
    warning = body.sliver_warning()
    return [f"{path}.mesh.path: {warning}"] if warning else []


def lines(fem, iterated: bool) -> list[str]:
    """`cosim check`'s lines of the FE body: its mesh, element, analysis and supports, and its linear solver;
    `iterated`: the coupling solves it once per iteration of a window, not once per exchange."""
    m = fem.mesh
    where = (f"block {m.size[0]:g} x {m.size[1]:g} x {m.size[2]:g} m, {m.divisions[0]}x{m.divisions[1]}"
             f"x{m.divisions[2]} cubes x 6 tets" if m.type == "block" else f"mesh file {m.path}")
    analysis = "dynamic (Newmark, average acceleration)" if fem.dynamics.enabled else "static"
    supports = ", ".join(list(fem.fixed) + [f"{s.on} ({''.join(s.components)})" for s in fem.supports])
    return [f"fem: {where}, refine {fem.refine}, P{fem.order}, {analysis} linear elastic "
            f"(E = {fem.material.E:g} Pa, nu = {fem.material.nu:g}), fixed {supports}, "
            f"interface {fem.interface}" + (f", {len(fem.probes)} probes" if fem.probes else ""),
            f"fem solver: stiffness assembled and factorized once ({resolve(fem.solver)}"
            f"{', auto' if fem.solver == 'auto' else ''}), one "
            + ("solve per coupling iteration" if iterated else "solve per exchange")
            + (" (a Newmark step: the mass matrix is assembled)" if fem.dynamics.enabled
               else " (static: no mass matrix)")]


def solver_names() -> list[str]:
    """The values of fem.solver: `auto`, then every linear solver back-end."""
    from .solve import BACKENDS
    return ["auto", *BACKENDS]


def resolve(solver: str) -> str:
    """The back-end fem.solver names (`auto`: the fastest installed); SolverUnavailable if it is not installed."""
    from . import solve
    return solve.resolve(solver)


def warm_up() -> None:
    """Compiles (or loads from numba's cache) every FE kernel (`cosim warmup`)."""
    from .assembly import warm_up
    warm_up()


def elastic_body(spec):
    """The scene's FE body built in this process (`fem-solver solve`: the master's mapping loads it); a mesh it
    cannot use raises MeshError, a missing back-end SolverUnavailable, a solve to NaN NonFiniteSolution."""
    from .body import ElasticBody
    return ElasticBody(spec)
