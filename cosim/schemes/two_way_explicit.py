"""Two-way explicit (staggered): one exchange per window.

The window's mean facet forces (or, with `coupling.load`, the last step's) load the FE body; its displacement becomes the facets' target for the next
window, which the DEM approaches linearly across that window (the facets never jump).
"""
import numpy as np

from .two_way_implicit import FORCE_KEYS


NAME = "two-way-explicit"
DOC = "one exchange per window, the facets move toward the FE displacement across the next window"


class Scheme:
    def __init__(self, coupling):
        self.coupling = coupling
        self.u_target = None
        self.force_key = FORCE_KEYS[coupling.scene.coupling.load_for("two-way-explicit")]

    def run(self) -> None:
        c = self.coupling
        while c.record.windows_done < c.scene.n_windows and not c.stopped:
            reply = c.advance_dem(self.u_target)
            used = self.u_target
            c.facet_displacement = used
            self.u_target = np.ascontiguousarray(c.exchange(reply[self.force_key]))
            # The staggering error: what the DEM assumed against what the FEM answered. It never shrinks by
            # iterating here; a large value at the end says the explicit answer is not a coupled equilibrium.
            residual = float(np.linalg.norm(self.u_target - (0.0 if used is None else used)))
            scale = float(np.linalg.norm(self.u_target))
            relative = residual / scale if scale > 0 else 0.0
            c.log_iteration(1, residual, relative, None, False, c.dem_setup.steps_per_window * c.dem_setup.dt)
            c.record.interface_residual = relative
            c.window_iterations(1, True)
            c.end_window(reply, self)
            if c.stopped:
                break

    def state(self) -> dict:
        return {} if self.u_target is None else {"u_target": self.u_target}

    def load_state(self, state: dict) -> None:
        self.u_target = state.get("u_target")
