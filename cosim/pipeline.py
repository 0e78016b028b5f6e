"""What a scene resolves to: processes, kernels and coupling, as `cosim check` prints it."""
from __future__ import annotations

from cosim_common import spherefiles
from cosim_common.scene.motion import describe_motion
from dem_solver import packing
from dem_solver.laws import LAWS, own_parameters, table
from dem_solver.timestep import plan

from .scene import Scene


LABELS = {"gravity": "gravity", "friction": "friction", "rolling_resistance": "rolling resistance",
          "damping": "damping (Cundall)", "rotation": "particle rotation",
          "deformable_tool": "deformable tool (FE body)",
          "tool_inertia": "tool inertia (FE dynamics)", "two_way_feedback": "two-way feedback",
          "wear": "wear of the facets (Archard)", "bonds": "bonded particles (parallel bonds)"}


def resolved_effects(scene: Scene) -> dict[str, bool]:
    """Which effects the scene calls for, decided the way the solvers decide them (the DEM from its per-pair
    law table, so a law no material pair uses does not count)."""
    dem, fem = scene.dem, scene.fem
    _, params = table.build(dem)
    return {"gravity": any(g != 0.0 for g in dem.gravity),
            "friction": table.friction_used(params) or table.volumetric_friction_used(params),
            "rolling_resistance": table.rolling_used(params), "damping": dem.cundall_damping > 0.0,
            "rotation": dem.rotation, "deformable_tool": fem is not None,
            "tool_inertia": fem is not None and fem.dynamics.enabled,
            "two_way_feedback": fem is not None and scene.coupling.mode != "one-way", "wear": dem.wear is not None,
            "bonds": bool(dem.bonds)}


def describe(scene: Scene) -> list[str]:
    dem, fem, cpl = scene.dem, scene.fem, scene.coupling
    step = plan(dem, cpl.window)
    processes = ["dem-solver"] + (["fem-solver"] if fem else [])
    effects = resolved_effects(scene)
    contacts = [dem.contact] + dem.contact_pairs
    spheres = dem.has_spheres
    _, params = table.build(dem)
    kernels = []
    if dem.polyhedra:
        poly_friction = table.volumetric_friction_used(params)
        kernels.append("polyhedron-polyhedron (volumetric, "
                       + ("shear history per contact)" if poly_friction else "no friction: no shear history)"))
        if spheres:
            kernels.append("polyhedron-sphere (volumetric, the cap under the polyhedron's nearest point)")
        motion = ("translation (symplectic Euler)" + (" and rotation with the full inertia tensor"
                                                      if effects["rotation"] else " only (no rotation)"))
    if spheres:
        kernels.append("sphere-sphere (" + ", ".join(sorted({c.law for c in contacts
                                                             if LAWS[c.law].PARTICLES == "spheres"}))
                       + (", Coulomb friction with tangential history" if table.friction_used(params)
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
        frame = ((", the loads turned into its frame" + (" with the frame's inertial loads" if fem.dynamics.enabled
                                                          else ""))
                 if fem.motion.turns else "")
        moving = f", {describe_motion(fem.motion)} plus the elastic displacement{frame}" if fem.motion.moves else ""
        kernels.append(f"{particle}-facet (oriented, {facets}{moving})")
    if dem.meshes:
        moving = sum(m.rigid_motion.moves for m in dem.meshes)
        kernels.append(f"{particle}-facet x{len(dem.meshes)} mesh files"
                       + (f" ({moving} moving rigidly, placed every step)" if moving else ""))
    kernels.append("integrator: " + motion + (", gravity" if effects["gravity"] else "")
                   + (f", Cundall damping {dem.cundall_damping:g}" if effects["damping"] else ""))
    on = [LABELS[k] for k, v in effects.items() if v]
    off = [LABELS[k] for k, v in effects.items() if not v]
    lines = [f"scene: {scene.name}",
             f"effects on: {', '.join(on) or 'none'}",
             f"effects off: {', '.join(off) or 'none'}",
             f"processes: {', '.join(processes)}",
             f"coupling: {cpl.mode}, window {cpl.window:g} s x {scene.n_windows} windows, mapping {cpl.mapping}"
             + (f", exchange every {cpl.exchange_every} windows" if cpl.mode == "one-way" and cpl.exchange_every
                else ", exchange at the end" if cpl.mode == "one-way" and fem else "")
             + ("; facets rigid: no displacement messages" if not effects["two_way_feedback"]
                else "; FE displacements move the facets every window"),
             f"dem: {len(dem.spheres)} spheres"
             + (f" + {sum(len(spherefiles.read(f.file)) for f in dem.sphere_files)} from files"
                if dem.sphere_files else "")
             + f" + {sum(g.count for g in dem.generate)} generated"
             + (f" + {sum(len(packing.radii(g)) for g in dem.pack)} packed" if dem.pack else "")
             + (f" + {len(dem.polyhedra)} polyhedra" if dem.polyhedra else "") + ", "
             f"{len(dem.walls)} walls, contact {dem.contact.law} ("
             + LAWS[dem.contact.law].describe(dem.contact, own_parameters(dem.contact))
             + f"), {len(dem.contact_pairs)} per-pair laws",
             f"dem time step: {step.dt:.4g} s ({'scene' if dem.dt else 'automatic'}; "
             f"critical {step.critical_dt:.4g} s), {step.steps_per_window} steps per window"
             + ("; ABOVE the critical step: the run refuses it"
                if step.above_critical and not dem.allow_unstable_dt else ""),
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
                     f"{', auto' if fem.solver == 'auto' else ''}), one "
                     + ("solve per coupling iteration" if cpl.mode in ("two-way-implicit", "auto")
                        else "solve per exchange")
                     + (" (a Newmark step: the mass matrix is assembled)" if fem.dynamics.enabled
                        else " (static: no mass matrix)"))
    else:
        lines.append("fem: none (no FE body: the FEM process is not started)")
    return lines
