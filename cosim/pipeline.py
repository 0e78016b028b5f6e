"""What a scene resolves to: processes, kernels and coupling, as `cosim check` prints it."""
from __future__ import annotations

from dem_solver.timestep import critical_dt

from .scene import Scene


def describe(scene: Scene) -> list[str]:
    dem, fem, cpl = scene.dem, scene.fem, scene.coupling
    dt_crit = critical_dt(dem)
    dt = dem.dt if dem.dt is not None else dem.dt_safety * dt_crit
    steps = max(1, -int(-cpl.window // dt))
    processes = ["dem-solver"] + (["fem-solver"] if fem else [])
    laws = [dem.contact] + dem.contact_pairs
    if dem.polyhedra:
        particle = "polyhedron"
        friction = any(law.friction_angle > 0 for law in laws)
        kernels = ["polyhedron-polyhedron (volumetric, "
                   + ("shear history per contact)" if friction else "no friction)")]
        integrator = "integrator: translation (symplectic Euler) and rotation with the full inertia tensor"
    else:
        particle = "sphere"
        friction = any(law.friction > 0 for law in laws)
        kernels = ["sphere-sphere (" + ", ".join(sorted({law.law for law in laws})) + (", Coulomb friction"
                   if friction else ", frictionless: no tangential history") + ")"]
        integrator = "integrator: translation and rotation, symplectic Euler"
    if dem.walls:
        kernels.append(f"{particle}-wall x{len(dem.walls)}")
    if fem:
        kernels.append(f"{particle}-facet (oriented, FE surface '{fem.interface}')")
    if dem.meshes:
        kernels.append(f"{particle}-facet x{len(dem.meshes)} mesh files")
    kernels.append(integrator + (", gravity" if any(dem.gravity) else "")
                   + (f", Cundall damping {dem.cundall_damping:g}" if dem.cundall_damping else ""))
    lines = [f"scene: {scene.name}",
             f"processes: {', '.join(processes)}",
             f"coupling: {cpl.mode}, window {cpl.window:g} s x {scene.n_windows} windows, mapping {cpl.mapping}"
             + (f", exchange every {cpl.exchange_every} windows" if cpl.mode == "one-way" and cpl.exchange_every
                else ", exchange at the end" if cpl.mode == "one-way" and fem else ""),
             f"dem: {len(dem.spheres)} spheres + {sum(g.count for g in dem.generate)} generated"
             + (f" + {len(dem.polyhedra)} polyhedra" if dem.polyhedra else "") + ", "
             f"{len(dem.walls)} walls, contact {dem.contact.law} ("
             + (f"k_n = {dem.contact.volumetric_stiffness:g} N/m^3" if dem.contact.law == "volumetric" else
                f"e = {dem.contact.restitution:g}" + (f", k = {dem.contact.stiffness:g} N/m" if dem.contact.stiffness
                                                      else ""))
             + f"), {len(dem.contact_pairs)} per-pair laws",
             f"dem time step: {cpl.window / steps:.4g} s ({'scene' if dem.dt else 'automatic'}; "
             f"critical {dt_crit:.4g} s), {steps} steps per window",
             f"dem kernels: {'; '.join(kernels)}"]
    if fem:
        m = fem.mesh
        where = (f"block {m.size[0]:g} x {m.size[1]:g} x {m.size[2]:g} m, {m.divisions[0]}x{m.divisions[1]}"
                 f"x{m.divisions[2]} cubes x 6 tets" if m.type == "block" else f"mesh file {m.path}")
        analysis = "dynamic (Newmark, average acceleration)" if fem.dynamics.enabled else "static"
        supports = ", ".join(list(fem.fixed) + [f"{s.on} ({''.join(s.components)})" for s in fem.supports])
        lines.append(f"fem: {where}, refine {fem.refine}, P{fem.order}, {analysis} linear elastic "
                     f"(E = {fem.material.E:g} Pa, nu = {fem.material.nu:g}), fixed {supports}, "
                     f"interface {fem.interface}" + (f", {len(fem.probes)} probes" if fem.probes else ""))
        from fem_solver.solve import resolve
        lines.append(f"fem solver: stiffness assembled and factorized once ({resolve(fem.solver)}"
                     f"{', auto' if fem.solver == 'auto' else ''}), one solve per exchange")
    else:
        lines.append("fem: none (no FE body: the FEM process is not started)")
    return lines
