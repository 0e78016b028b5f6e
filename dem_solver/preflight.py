"""The DEM's pre-flight face, the one module of the DEM the master imports: what it asks of a scene's [dem]
before any process starts (the checks that need the DEM's knowledge, the effects, the lines `cosim check`
prints, the laws the scene reference lists) and of the DEM's kernels (`cosim warmup`).

Errors are `SceneError`s naming the key; the warnings returned are printed by the caller (an unstable dt the
scene allows). Every run's master loads this module before its solvers start, so it imports the rest of the
DEM (numba among it, ~0.5 s) only where an answer needs it.
"""
from __future__ import annotations

from functools import cached_property

import numpy as np

from cosim_common import spherefiles
from cosim_common.scene import SceneError
from cosim_common.scene.motion import describe_motion

from . import laws, packing
from .laws import LAWS

__all__ = ["LAWS", "Preflight", "kernel_variant", "warm_up_status", "warm_up", "every_kind"]

# Up to this many listed spheres every pair is checked (0.1 s at 1000) instead of through a k-d tree.
BRUTE_FORCE_SPHERES = 1000


class Preflight:
    """A scene's [dem] as the master asks about it: its contact entries read once (laws.read), its law table
    built once where an answer needs it."""

    def __init__(self, dem, path: str = "dem"):
        self.dem, self.path = dem, path
        self.own = laws.read(dem, path)

    @cached_property
    def laws(self):
        from .laws import table
        return table.build(self.dem, self.own)

    @cached_property
    def effects(self) -> dict[str, bool]:
        """The effects the DEM builds in (effects.py)."""
        from .effects import switched_on
        return switched_on(self.dem, self.laws)

    def check(self) -> list[str]:
        """Polyhedra and spheres each touch through a law of their own, wear has friction to count, the mesh
        files are surfaces, no particles overlap at the start, the scene's own step is below the critical one."""
        dem, path = self.dem, self.path
        _check_particle_laws(dem, path)
        if dem.wear is not None and not (self.laws.friction_used() or self.laws.volumetric_friction_used()):
            raise SceneError(f"{path}.wear counts the contacts' Coulomb slip: it needs friction ({path}.contact."
                             "friction, or friction_angle and tangential_stiffness for the volumetric law)")
        _check_surfaces(dem, path)
        _check_overlaps(dem, path)
        if dem.dt is None:
            return []
        # only for a scene's own step: the estimate builds the polyhedra, which costs a run's start-up
        from .timestep import above_critical, critical_dt
        above = above_critical(dem, critical_dt(dem, self.laws))
        if above is None:
            return []
        if not dem.allow_unstable_dt:
            raise SceneError(f"{above} (set {path}.allow_unstable_dt = true to run anyway)")
        return [f"{above} (allowed by {path}.allow_unstable_dt): the run may blow up"]

    def lines(self, window: float, fem=None) -> list[str]:
        """`cosim check`'s lines of the DEM: its particles and law, its time step for a coupling window, its
        kernels (those on the FE body's facets named from `fem`, its [fem] section)."""
        from .timestep import plan
        dem, effects = self.dem, self.effects
        step = plan(dem, window, self.laws)
        contact = dem.contact
        return [f"dem: {len(dem.spheres)} spheres"
                + (f" + {sum(len(spherefiles.read(f.file)) for f in dem.sphere_files)} from files"
                   if dem.sphere_files else "")
                + f" + {sum(g.count for g in dem.generate)} generated"
                + (f" + {sum(len(packing.radii(g)) for g in dem.pack)} packed" if dem.pack else "")
                + (f" + {len(dem.polyhedra)} polyhedra" if dem.polyhedra else "") + ", "
                f"{len(dem.walls)} walls, contact {contact.law} ("
                + LAWS[contact.law].describe(contact, self.laws.own_of(contact))
                + f"), {len(dem.contact_pairs)} per-pair laws",
                f"dem time step: {step.dt:.4g} s ({'scene' if dem.dt else 'automatic'}; "
                f"critical {step.critical_dt:.4g} s), {step.steps_per_window} steps per window"
                + ("; ABOVE the critical step: the run refuses it"
                   if step.above_critical and not dem.allow_unstable_dt else ""),
                f"dem kernels: {'; '.join(self._kernels(fem, effects))}"]

    def _kernels(self, fem, effects: dict[str, bool]) -> list[str]:
        dem = self.dem
        spheres = dem.has_spheres
        kernels = []
        if dem.polyhedra:
            kernels.append("polyhedron-polyhedron (volumetric, " + ("shear history per contact)"
                                                                    if self.laws.volumetric_friction_used()
                                                                    else "no friction: no shear history)"))
            if spheres:
                kernels.append("polyhedron-sphere (volumetric, the cap under the polyhedron's nearest point)")
            motion = ("translation (symplectic Euler)" + (" and rotation with the full inertia tensor"
                                                          if effects["rotation"] else " only (no rotation)"))
        if spheres:
            kernels.append("sphere-sphere (" + ", ".join(sorted({c.law for c in [dem.contact] + dem.contact_pairs
                                                                 if LAWS[c.law].PARTICLES == "spheres"}))
                           + (", Coulomb friction with tangential history" if self.laws.friction_used()
                              else ", frictionless: no tangential history arrays")
                           + (", rolling resistance" if effects["rolling_resistance"] else "") + ")")
            for b in dem.bonds:
                kernels.append(f"parallel bonds {b.materials[0]}-{b.materials[1]} (gap {b.gap:g} m, radius "
                               f"{b.radius_fraction:g} of the smaller sphere's; the pair's contact beside them)")
            if not dem.polyhedra:
                motion = ("translation" + (" and rotation" if effects["rotation"] else " only (no rotation)")
                          + ", symplectic Euler")
        particle = "/".join((["polyhedron"] if dem.polyhedra else []) + (["sphere"] if spheres else []))
        if dem.walls:
            kernels.append(f"{particle}-wall x{len(dem.walls)}")
        if fem:
            facets = (f"own facet mesh {dem.facet_mesh.file}, projected onto FE surface '{fem.interface}'"
                      if dem.facet_mesh else f"FE surface '{fem.interface}'")
            frame = ((", the loads turned into its frame" + (" with the frame's inertial loads"
                                                              if fem.dynamics.enabled else ""))
                     if fem.motion.turns else "")
            moving = (f", {describe_motion(fem.motion)} plus the elastic displacement{frame}" if fem.motion.moves
                      else "")
            kernels.append(f"{particle}-facet (oriented, {facets}{moving})")
        if dem.meshes:
            moving = sum(m.rigid_motion.moves for m in dem.meshes)
            kernels.append(f"{particle}-facet x{len(dem.meshes)} mesh files"
                           + (f" ({moving} moving rigidly, placed every step)" if moving else ""))
        kernels.append("integrator: " + motion + (", gravity" if effects["gravity"] else "")
                       + (f", Cundall damping {dem.cundall_damping:g}" if effects["damping"] else ""))
        return kernels


def _check_particle_laws(dem, path: str) -> None:
    """Polyhedra touch only through a law of polyhedra (spheres included), spheres never through one otherwise."""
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
    of_polyhedra = [law.NAME for law in LAWS if law.PARTICLES == "polyhedra"]
    others = {dem.facet_material} | {w.material for w in dem.walls} | {m.material for m in dem.meshes}
    for kind, mine, partners in (("polyhedra", poly, poly | spheres | others), ("spheres", spheres,
                                                                                  spheres | others)):
        for a in sorted(mine):
            for b in sorted(partners):
                contact = dem.law_for(a, b)
                if LAWS[contact.law].PARTICLES != kind:
                    where = ("contact" if contact is dem.contact
                             else f"contact_pairs[{dem.contact_pairs.index(contact)}]")
                    need = (f"polyhedra need a law of polyhedra ({', '.join(of_polyhedra)})" if kind == "polyhedra"
                            else "it is a law of polyhedra")
                    raise SceneError(f"{path}.{where}.law = '{contact.law}' applies to {kind} of '{a}' against "
                                     f"'{b}': {need}")


def _check_surfaces(dem, path: str) -> None:
    """Each mesh file (dem.meshes, the generators that fill a mesh) is a surface the DEM can read."""
    for key, items in (("meshes", dem.meshes), ("generate", [g for g in dem.generate if g.region == "mesh"])):
        for i, item in enumerate(items):
            from .shapes import SurfaceError, read_surface
            index = dem.generate.index(item) if key == "generate" else i
            try:
                read_surface(item.file)
            except SurfaceError as exc:
                raise SceneError(f"{path}.{key}[{index}].file: {exc}") from None


def _placed_spheres(dem, path: str):
    """The centres and radii of the spheres there are at the start before any generation (placed, then read
    from files, in the solver's order), and a function naming sphere k by its key."""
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


def kernel_variant(dem) -> str:
    """The name of the set of kernels a run of the scene compiles (`cosim warmup` compiles each set once)."""
    from . import kernels
    return kernels.kernel_variant(dem)


def warm_up_status(dem) -> dict:
    """The scene's kernel set: its variant, whether it is in numba's cache, its compile estimate."""
    from . import warmup
    return warmup.status(dem)


def warm_up(dem, fe_body: bool) -> float:
    """Compiles (or loads) every kernel a run of the scene calls, on a stand-in; the seconds it took."""
    from . import warmup
    return warmup.compile_for(dem, fe_body)


def every_kind() -> list:
    """A [dem] section of each kernel set there is (`cosim warmup` without scenes)."""
    from . import warmup
    return warmup.every_kind()
