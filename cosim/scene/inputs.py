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
    _check_laws(dem, path)
    _check_wear(dem, path)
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
    from dem_solver.timestep import above_critical, critical_dt
    above = above_critical(dem, critical_dt(dem))
    if above is None:
        return []
    if not dem.allow_unstable_dt:
        raise SceneError(f"{above} (set {path}.allow_unstable_dt = true to run anyway)")
    return [f"{above} (allowed by {path}.allow_unstable_dt): the run may blow up"]


def _check_wear(dem, path: str) -> None:
    """Wear counts the contacts' Coulomb slip, which only a law with friction keeps."""
    if dem.wear is None:
        return
    from dem_solver.laws import table
    _, params = table.build(dem)
    if not (table.friction_used(params) or table.volumetric_friction_used(params)):
        raise SceneError(f"{path}.wear counts the contacts' Coulomb slip: it needs friction ({path}.contact.friction, "
                         "or friction_angle and tangential_stiffness for the volumetric law)")


def _check_laws(dem, path: str) -> None:
    """Each contact entry names a registered law and its keys are that law's; polyhedra touch only through a
    law of polyhedra (spheres included), spheres never through one otherwise."""
    from dem_solver import laws
    entries = [(f"{path}.contact", dem.contact)] + [(f"{path}.contact_pairs[{i}]", c)
                                                    for i, c in enumerate(dem.contact_pairs)]
    for where, contact in entries:
        if contact.law not in laws.LAWS.names():
            raise SceneError(f"{where}.law must be one of {', '.join(repr(n) for n in laws.LAWS.names())}, got "
                             f"'{contact.law}'")
        law = laws.LAWS[contact.law]
        own = laws.own_parameters(contact, where)
        if hasattr(law, "check"):
            law.check(dem, contact, own, where)
    poly = {p.material for p in dem.polyhedra}
    spheres = ({s.material for s in dem.spheres} | {f.material for f in dem.sphere_files}
               | {g.material for g in dem.generate})
    both = sorted(poly & spheres)
    if both:
        where = [f"spheres[{i}]" for i, s in enumerate(dem.spheres) if s.material == both[0]] \
            + [f"sphere_files[{i}]" for i, f in enumerate(dem.sphere_files) if f.material == both[0]] \
            + [f"generate[{i}]" for i, g in enumerate(dem.generate) if g.material == both[0]]
        raise SceneError(f"{path}.{where[0]}.material = '{both[0]}' is the material of polyhedra too; give the "
                         "spheres a material of their own (their pair with the polyhedra takes a law of polyhedra, "
                         "their pairs with each other a sphere law)")
    of_polyhedra = [law.NAME for law in laws.LAWS if law.PARTICLES == "polyhedra"]
    others = {dem.facet_material} | {w.material for w in dem.walls} | {m.material for m in dem.meshes}
    for kind, mine, partners in (("polyhedra", poly, poly | spheres | others), ("spheres", spheres,
                                                                                  spheres | others)):
        for a in sorted(mine):
            for b in sorted(partners):
                contact = dem.law_for(a, b)
                if laws.LAWS[contact.law].PARTICLES != kind:
                    where = ("contact" if contact is dem.contact
                             else f"contact_pairs[{dem.contact_pairs.index(contact)}]")
                    need = (f"polyhedra need a law of polyhedra ({', '.join(of_polyhedra)})" if kind == "polyhedra"
                            else "it is a law of polyhedra")
                    raise SceneError(f"{path}.{where}.law = '{contact.law}' applies to {kind} of '{a}' against "
                                     f"'{b}': {need}")


def _placed_spheres(dem, path: str):
    """The centres and radii of the spheres there are at the start before any generation (placed, then read
    from files, in the solver's order), and a function naming sphere k by its key."""
    from cosim_common import spherefiles
    pos = [np.array([s.position for s in dem.spheres], dtype=float).reshape(-1, 3)]
    radius = [np.array([s.radius for s in dem.spheres], dtype=float)]
    starts = [0, len(dem.spheres)]
    for i, f in enumerate(dem.sphere_files):
        try:
            table = spherefiles.read(f.file, f.offset)
        except spherefiles.SphereFileError as exc:
            raise SceneError(f"{path}.sphere_files[{i}].file: {exc}") from None
        if not dem.rotation and table.angular_velocity.any():
            k = int(np.argmax(np.any(table.angular_velocity != 0.0, axis=1)))
            raise SceneError(f"{path}.sphere_files[{i}].file: sphere {k} has an angular velocity, which must be "
                             f"zero with {path}.rotation = false")
        pos.append(table.position)
        radius.append(table.radius)
        starts.append(starts[-1] + len(table))

    def name(k: int) -> str:
        source = int(np.searchsorted(starts, k, side="right")) - 1
        if source == 0:
            return f"{path}.spheres[{k}]"
        return f"{path}.sphere_files[{source - 1}] sphere {k - starts[source]}"

    return np.concatenate(pos), np.concatenate(radius), name


def _check_overlaps(dem, path: str) -> None:
    """Spheres placed into each other (or into a wall) start with a large elastic energy and fly apart."""
    if not (dem.spheres or dem.sphere_files):
        return
    pos, radius, name = _placed_spheres(dem, path)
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
            raise SceneError(f"{name(a)} and {name(b)} overlap by {overlap[worst]:.3g} of the "
                             f"smaller radius at the start (limit {path}.max_initial_overlap = {limit:g})")
    for w, wall in enumerate(dem.walls):
        n = np.asarray(wall.normal, dtype=float)
        n /= np.linalg.norm(n)
        depth = (radius - (pos - np.asarray(wall.point, dtype=float)) @ n) / radius
        worst = int(np.argmax(depth))
        if depth[worst] > limit:
            raise SceneError(f"{name(worst)} starts {depth[worst]:.3g} of its radius inside "
                             f"{path}.walls[{w}] (limit {path}.max_initial_overlap = {limit:g})")


def check_fem(fem, path: str = "fem") -> list[str]:
    """Reads the mesh (a file's, or the block) and selects every boundary the scene names, so that a bad file,
    an empty selection or supports that leave the body free are reported at load with their key.

    A block whose boundaries are all its faces, with a whole face fixed, needs none of that (a face always
    selects triangles, and a face held in x, y, z stops every rigid motion): the master then does not load
    the FE modules at all.
    """
    if fem.solver != "auto":
        from fem_solver.solve import BACKENDS, SolverUnavailable, resolve
        if fem.solver not in BACKENDS:
            raise SceneError(f"{path}.solver must be one of {', '.join(repr(n) for n in ['auto', *BACKENDS])}, "
                             f"got '{fem.solver}'")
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
