"""The effects a scene's [dem] switches on, decided once from its law table (a law no material pair uses does
not count): those the solver builds in and reports, and those `cosim check` prints."""
from __future__ import annotations


def switched_on(dem, laws) -> dict[str, bool]:
    return {"gravity": any(g != 0.0 for g in dem.gravity),
            "friction": laws.friction_used() or (bool(dem.polyhedra) and laws.volumetric_friction_used()),
            "rolling_resistance": laws.rolling_used(), "damping": dem.cundall_damping > 0.0,
            "rotation": dem.rotation, "wear": dem.wear is not None, "bonds": bool(dem.bonds)}
