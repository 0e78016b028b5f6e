"""The `[dem]` section: particles, walls, contact laws, time step."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, Optional

from .core import SceneError, spec


@dataclass(kw_only=True)
class ContactSpec:
    law: Literal["linear"] = spec("linear", doc="normal contact law: linear spring-dashpot")
    stiffness: float = spec(doc="normal spring stiffness", unit="N/m", gt=0)
    restitution: float = spec(0.5, doc="coefficient of normal restitution", gt=0, le=1)


@dataclass(kw_only=True)
class SphereSpec:
    radius: float = spec(doc="sphere radius", unit="m", gt=0)
    density: float = spec(doc="sphere density", unit="kg/m^3", gt=0)
    position: list[float] = spec(doc="centre", unit="m", length=3)
    velocity: list[float] = spec(doc="initial velocity", unit="m/s", length=3, factory=lambda: [0.0, 0.0, 0.0])


@dataclass(kw_only=True)
class WallSpec:
    point: list[float] = spec(doc="a point of the plane", unit="m", length=3)
    normal: list[float] = spec(doc="outward normal (towards the particles)", length=3)

    def check(self, path: str) -> None:
        if math.hypot(*self.normal) == 0.0:
            raise SceneError(f"{path}.normal must not be the zero vector")


@dataclass(kw_only=True)
class DemSpec:
    dt: Optional[float] = spec(None, doc="time step; left out: automatic from the critical step", unit="s", gt=0)
    dt_safety: float = spec(0.2, doc="automatic time step = dt_safety x critical step", gt=0, le=1)
    allow_unstable_dt: bool = spec(False, doc="accept a dt above the critical step (with a warning)")
    gravity: list[float] = spec(doc="gravitational acceleration", unit="m/s^2", length=3,
                                factory=lambda: [0.0, 0.0, -9.81])
    facet_depth: Optional[float] = spec(None, doc="depth behind each facet in which a particle is still "
                                        "pushed out; left out: the largest particle diameter", unit="m", gt=0)
    contact: ContactSpec = spec(doc="contact law of every pair")
    spheres: list[SphereSpec] = spec(doc="explicitly placed spheres", factory=list)
    walls: list[WallSpec] = spec(doc="infinite rigid planes", factory=list)

    def check(self, path: str) -> None:
        if not self.spheres:
            raise SceneError(f"{path}.spheres must name at least one particle")
        from dem_solver.timestep import critical_dt_linear
        dt_crit = critical_dt_linear(self)
        if self.dt is not None and self.dt > dt_crit and not self.allow_unstable_dt:
            raise SceneError(f"{path}.dt = {self.dt:g} s is above the critical time step {dt_crit:.3g} s "
                             f"(set {path}.allow_unstable_dt = true to run anyway)")
