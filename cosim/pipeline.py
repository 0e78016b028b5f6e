"""What a scene resolves to: processes, kernels and coupling, as `cosim check` prints it."""
from __future__ import annotations

from dem_solver.preflight import Preflight
from fem_solver import preflight as fem_preflight

from .scene import Scene


LABELS = {"gravity": "gravity", "friction": "friction", "rolling_resistance": "rolling resistance",
          "damping": "damping (Cundall)", "rotation": "particle rotation",
          "deformable_tool": "deformable tool (FE body)",
          "tool_inertia": "tool inertia (FE dynamics)", "two_way_feedback": "two-way feedback",
          "wear": "wear of the facets (Archard)", "bonds": "bonded particles (parallel bonds)"}


def resolved_effects(scene: Scene, dem: Preflight) -> dict[str, bool]:
    """Which effects the scene calls for: the DEM's as the DEM decides them (`dem`, its pre-flight face on the
    scene's [dem]), the FE body's and the coupling's."""
    fem = scene.fem
    decided = {**dem.effects, "deformable_tool": fem is not None,
               "tool_inertia": fem is not None and fem.dynamics.enabled,
               "two_way_feedback": fem is not None and scene.coupling.mode != "one-way"}
    return {key: decided[key] for key in LABELS}


def describe(scene: Scene) -> list[str]:
    fem, cpl = scene.fem, scene.coupling
    dem = Preflight(scene.dem)
    processes = ["dem-solver"] + (["fem-solver"] if fem else [])
    effects = resolved_effects(scene, dem)
    on = [LABELS[k] for k, v in effects.items() if v]
    off = [LABELS[k] for k, v in effects.items() if not v]
    return [f"scene: {scene.name}",
            f"effects on: {', '.join(on) or 'none'}",
            f"effects off: {', '.join(off) or 'none'}",
            f"processes: {', '.join(processes)}",
            f"coupling: {cpl.mode}, window {cpl.window:g} s x {scene.n_windows} windows, mapping {cpl.mapping}"
            + (f", exchange every {cpl.exchange_every} windows" if cpl.mode == "one-way" and cpl.exchange_every
               else ", exchange at the end" if cpl.mode == "one-way" and fem else "")
            + ("; facets rigid: no displacement messages" if not effects["two_way_feedback"]
               else "; FE displacements move the facets every window"),
            *dem.lines(cpl.window, fem),
            *(fem_preflight.lines(fem, iterated=cpl.mode in ("two-way-implicit", "auto")) if fem
              else ["fem: none (no FE body: the FEM process is not started)"])]
