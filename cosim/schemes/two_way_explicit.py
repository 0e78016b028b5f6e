"""Two-way explicit (staggered): one exchange per window.

The window's mean facet forces load the FE body; its displacement becomes the facets' target for the next
window, which the DEM approaches linearly across that window (the facets never jump).
"""
import numpy as np


class TwoWayExplicit:
    def __init__(self, coupling):
        self.coupling = coupling
        self.u_target = None

    def run(self) -> None:
        c = self.coupling
        while c.window < c.scene.n_windows:
            reply = c.advance_dem(self.u_target)
            self.u_target = np.ascontiguousarray(c.exchange(reply["vertex_force_mean"]))
            c.window_iterations(1, True)
            c.end_window(reply, self)
            if c.stopped:
                break

    def state(self) -> dict:
        return {} if self.u_target is None else {"u_target": self.u_target}

    def load_state(self, state: dict) -> None:
        self.u_target = state.get("u_target")
