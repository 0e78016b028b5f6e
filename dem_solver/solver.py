"""The DEM solver's state and its window-by-window advance (no transport here)."""
from __future__ import annotations

import math

import numpy as np

from cosim.scene import DemSpec

from . import stepper
from .shapes import FacetMesh, Spheres, Walls
from .timestep import critical_dt_linear, damping_ratio


class DemSolver:
    def __init__(self, spec: DemSpec, facets: FacetMesh, window: float):
        self.spec = spec
        self.spheres = Spheres.from_specs(spec.spheres)
        self.walls = Walls.from_specs(spec.walls)
        self.facets = facets
        self.gravity = np.array(spec.gravity, dtype=float)
        self.stiffness = spec.contact.stiffness
        self.damping_ratio = damping_ratio(spec.contact.restitution)
        self.depth = spec.facet_depth if spec.facet_depth is not None else 2.0 * self.spheres.radius.max()
        self.critical_dt = critical_dt_linear(spec)
        dt_wanted = spec.dt if spec.dt is not None else spec.dt_safety * self.critical_dt
        self.steps_per_window = max(1, math.ceil(window / dt_wanted - 1e-9))
        self.dt = window / self.steps_per_window
        self.window = window
        self.time = 0.0
        self.steps = 0
        nv = len(facets.vertices)
        self.u_start = np.zeros((nv, 3))
        self.vertex_force_last = np.zeros((nv, 3))
        self.wall_force_last = np.zeros((len(self.walls.point), 3))

    def advance(self, u_end: np.ndarray | None) -> np.ndarray:
        """One window with the facets moving to `u_end`; returns the window's mean facet vertex forces."""
        u_end = self.u_start if u_end is None else np.ascontiguousarray(u_end, dtype=float)
        force_sum = np.zeros_like(self.u_start)
        s = self.spheres
        stepper.advance_window(s.pos, s.vel, s.radius, s.mass, s.inv_mass, self.gravity, self.stiffness,
                               self.damping_ratio, self.walls.point, self.walls.normal, self.facets.vertices,
                               self.facets.triangles, self.facets.vf_start, self.facets.vf_list, self.depth,
                               self.u_start, u_end, self.dt, self.steps_per_window,
                               force_sum, self.vertex_force_last, self.wall_force_last)
        self.u_start = u_end.copy()
        self.steps += self.steps_per_window
        self.time = self.steps * self.dt
        return force_sum / self.steps_per_window

    def state(self) -> dict[str, np.ndarray]:
        """Everything that evolves, as arrays: restoring it continues bit-identically."""
        return {"pos": self.spheres.pos.copy(), "vel": self.spheres.vel.copy(), "u_start": self.u_start.copy(),
                "vertex_force_last": self.vertex_force_last.copy(), "wall_force_last": self.wall_force_last.copy(),
                "steps": np.array(self.steps)}

    def load_state(self, state: dict[str, np.ndarray]) -> None:
        self.spheres.pos[:] = state["pos"]
        self.spheres.vel[:] = state["vel"]
        self.u_start = np.array(state["u_start"])
        self.vertex_force_last[:] = state["vertex_force_last"]
        self.wall_force_last[:] = state["wall_force_last"]
        self.steps = int(state["steps"])
        self.time = self.steps * self.dt

    def facet_positions(self) -> np.ndarray:
        return self.facets.vertices + self.u_start

    def check_finite(self) -> None:
        for name, arr in (("position", self.spheres.pos), ("velocity", self.spheres.vel),
                          ("facet force", self.vertex_force_last)):
            bad = np.argwhere(~np.isfinite(arr))
            if len(bad):
                what = "particle" if name != "facet force" else "facet vertex"
                raise FloatingPointError(f"non-finite {name} of {what} {bad[0][0]} at t = {self.time:.6g} s")
