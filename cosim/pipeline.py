"""What a scene resolves to: processes, kernels and coupling, as `cosim check` prints it."""
from __future__ import annotations

from dataclasses import dataclass, field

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


@dataclass
class Check:
    """What `cosim check` prints, as data: the effects on and off, the processes, the coupling, the DEM's and the
    FE body's resolved settings (as lines), the warnings of the scene's inputs."""
    scene: str
    effects: dict[str, bool]
    processes: list[str]
    coupling: dict
    dem: list[str]
    fem: list[str]
    warnings: list[str] = field(default_factory=list)

    def lines(self) -> list[str]:
        cpl = self.coupling
        on = [LABELS[k] for k, v in self.effects.items() if v]
        off = [LABELS[k] for k, v in self.effects.items() if not v]
        one_way = cpl["mode"] == "one-way"
        return [f"scene: {self.scene}",
                f"effects on: {', '.join(on) or 'none'}",
                f"effects off: {', '.join(off) or 'none'}",
                f"processes: {', '.join(self.processes)}",
                f"coupling: {cpl['mode']}, window {cpl['window']:g} s x {cpl['windows']} windows, mapping "
                f"{cpl['mapping']}"
                + (f", exchange every {cpl['exchange_every']} windows" if one_way and cpl["exchange_every"]
                   else ", exchange at the end" if one_way and "fem-solver" in self.processes else "")
                + ("; facets rigid: no displacement messages" if not self.effects["two_way_feedback"]
                   else "; FE displacements move the facets every window"),
                *self.dem, *self.fem]

    def __str__(self) -> str:
        return "\n".join(self.lines())


def check(scene: Scene, warnings: list[str] = ()) -> Check:
    fem, cpl = scene.fem, scene.coupling
    dem = Preflight(scene.dem)
    return Check(scene=scene.name, effects=resolved_effects(scene, dem),
                 processes=["dem-solver"] + (["fem-solver"] if fem else []),
                 coupling={"mode": cpl.mode, "window": cpl.window, "windows": scene.n_windows,
                           "mapping": cpl.mapping, "exchange_every": cpl.exchange_every},
                 dem=dem.lines(cpl.window, fem),
                 fem=(fem_preflight.lines(fem, iterated=cpl.mode in ("two-way-implicit", "auto")) if fem
                      else ["fem: none (no FE body: the FEM process is not started)"]),
                 warnings=list(warnings))
