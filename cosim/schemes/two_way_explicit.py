"""Two-way explicit (staggered): one exchange per window.

The window's mean facet forces load the FE body; its displacement becomes the facets' target for the next
window, which the DEM approaches linearly across that window (the facets never jump).
"""
import numpy as np


def run(coupling) -> None:
    u_target = None
    for _ in range(coupling.scene.n_windows):
        reply = coupling.advance_dem(u_target)
        u_target = np.ascontiguousarray(coupling.exchange(reply["vertex_force_mean"]))
        coupling.end_window(reply)
        if coupling.stopped:
            break
