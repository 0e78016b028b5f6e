"""Checks of what a scene points at, made once at load so that a bad input stops before anything starts: the
mesh files (readable; tetrahedra neither degenerate nor inverted; surfaces with facets of non-zero area,
oriented consistently), the FE body's boundaries, supports and linear solver, particles that overlap at the
start, and a scene's own time step against the critical one. These need the solvers' knowledge, so they are the
master's pre-flight, not the schema's (the solvers build their sections from the ground floor alone).

Errors are `SceneError`s naming the key; the warnings returned are printed by the caller (slivers, an unstable
dt the scene allows).
"""
from __future__ import annotations

import numpy as np

from cosim_common.scene import SceneError

# Up to this many listed spheres every pair is checked (0.1 s at 1000) instead of through a k-d tree.
BRUTE_FORCE_SPHERES = 1000


def check_inputs(scene) -> list[str]:
    warnings = check_dem(scene.dem)
    if scene.fem is not None:
        warnings += check_fem(scene.fem)
    return warnings


def check_dem(dem, path: str = "dem") -> list[str]:
    # The solvers' modules (and numba, ~0.5 s) only where a check needs them: every run pays this before its
    # solvers start.
    for key, items in (("meshes", dem.meshes), ("generate", [g for g in dem.generate if g.region == "mesh"])):
        for i, item in enumerate(items):
            from dem_solver.shapes import SurfaceError, read_surface
            index = dem.generate.index(item) if key == "generate" else i
            try:
                read_surface(item.file)
            except SurfaceError as exc:
                raise SceneError(f"{path}.{key}[{index}].file: {exc}") from None
    _check_overlaps(dem, path)
    if dem.dt is None:
        return []
    # only for a scene's own step: the estimate builds the polyhedra, which costs a run's start-up
    from dem_solver.timestep import critical_dt
    dt_crit = critical_dt(dem)
    if dem.dt <= dt_crit:
        return []
    if not dem.allow_unstable_dt:
        raise SceneError(f"{path}.dt = {dem.dt:g} s is above the critical time step {dt_crit:.3g} s "
                         f"(set {path}.allow_unstable_dt = true to run anyway)")
    return [f"{path}.dt = {dem.dt:g} s is above the critical time step {dt_crit:.3g} s (allowed "
            f"by {path}.allow_unstable_dt): the run may blow up"]


def _check_overlaps(dem, path: str) -> None:
    """Spheres placed into each other (or into a wall) start with a large elastic energy and fly apart."""
    if not dem.spheres:
        return
    pos = np.array([s.position for s in dem.spheres], dtype=float)
    radius = np.array([s.radius for s in dem.spheres], dtype=float)
    limit = dem.max_initial_overlap
    if len(pos) <= BRUTE_FORCE_SPHERES:
        pairs = np.array(np.triu_indices(len(pos), 1)).T
    else:
        from scipy.spatial import cKDTree  # 0.7 s to import: for many spheres only
        pairs = cKDTree(pos).query_pairs(2.0 * radius.max(), output_type="ndarray")
    if len(pairs):
        i, j = pairs[:, 0], pairs[:, 1]
        overlap = (radius[i] + radius[j] - np.linalg.norm(pos[i] - pos[j], axis=1)) / np.minimum(radius[i],
                                                                                                 radius[j])
        worst = int(np.argmax(overlap))
        if overlap[worst] > limit:
            a, b = sorted((int(i[worst]), int(j[worst])))
            raise SceneError(f"{path}.spheres[{a}] and {path}.spheres[{b}] overlap by {overlap[worst]:.3g} of the "
                             f"smaller radius at the start (limit {path}.max_initial_overlap = {limit:g})")
    for w, wall in enumerate(dem.walls):
        n = np.asarray(wall.normal, dtype=float)
        n /= np.linalg.norm(n)
        depth = (radius - (pos - np.asarray(wall.point, dtype=float)) @ n) / radius
        worst = int(np.argmax(depth))
        if depth[worst] > limit:
            raise SceneError(f"{path}.spheres[{worst}] starts {depth[worst]:.3g} of its radius inside "
                             f"{path}.walls[{w}] (limit {path}.max_initial_overlap = {limit:g})")


def check_fem(fem, path: str = "fem") -> list[str]:
    """Reads the mesh (a file's, or the block) and selects every boundary the scene names, so that a bad file,
    an empty selection or supports that leave the body free are reported at load with their key.

    A block whose boundaries are all its faces, with a whole face fixed, needs none of that (a face always
    selects triangles, and a face held in x, y, z stops every rigid motion): the master then does not load
    the FE modules at all.
    """
    if fem.solver != "auto":
        from fem_solver.solve import SolverUnavailable, resolve
        try:
            resolve(fem.solver)
        except SolverUnavailable as exc:
            raise SceneError(f"{path}.solver: {exc}") from None
    if fem.mesh.type == "block" and not fem.boundaries and fem.fixed:
        return []
    from fem_solver.mesh import MeshError, build_mesh, free_motions, select_facets, support_dofs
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
