"""Two-way implicit: each window is iterated until the particles and the deformed tool agree.

The DEM keeps a checkpoint of the window's start. Each iteration it restores it, advances the window with
the current guess of the facets' end-of-window displacement x, and returns the window's mean facet forces;
the FEM turns them into the displacement x~ = S(x). The accelerator proposes the next guess from the
residual r = x~ - x until the convergence criterion holds. A predictor gives the first guess of a window.
"""
from __future__ import annotations

import numpy as np

from ..accelerators import make as make_accelerator
from ..convergence import Convergence

DIVERGENCE_GROWTH = 1e3
STALL_ITERATIONS = 6


class CouplingDiverged(RuntimeError):
    """The iteration of a window diverged; the message says where and what to try."""


def _predict(history: list[np.ndarray], kind: str) -> np.ndarray:
    if kind == "linear" and len(history) >= 2:
        return 2.0 * history[-1] - history[-2]
    return history[-1].copy()


def _diverging(norms: list[float]) -> bool:
    """Growth by orders of magnitude, or no decrease over several iterations in a row."""
    if not np.isfinite(norms[-1]) or (norms[0] > 0 and norms[-1] > DIVERGENCE_GROWTH * norms[0]):
        return True
    recent = norms[-(STALL_ITERATIONS + 1):]
    return len(recent) == STALL_ITERATIONS + 1 and all(b >= a for a, b in zip(recent, recent[1:]))


def run(coupling) -> None:
    spec = coupling.scene.coupling
    accelerator = make_accelerator(spec.accelerator)
    convergence = Convergence(spec.convergence)
    n_vertices = coupling.n_facet_vertices
    accepted = [np.zeros((n_vertices, 3))]
    for _ in range(coupling.scene.n_windows):
        x = _predict(accepted, spec.predictor)
        coupling.checkpoint_dem()
        accelerator.start_window()
        convergence.start_window()
        norms: list[float] = []
        for iteration in range(1, spec.convergence.max_iterations + 1):
            if iteration > 1:
                coupling.restore_dem()
            reply = coupling.advance_dem(x)
            x_tilde = coupling.exchange(reply["vertex_force_mean"])
            r_norm, measure, converged = convergence.assess(iteration, x, x_tilde)
            norms.append(r_norm)
            coupling.log_iteration(iteration, r_norm, measure, accelerator.relaxation, converged)
            if converged:
                break
            if _diverging(norms):
                raise CouplingDiverged(
                    f"two-way-implicit iteration diverged in window {coupling.window + 1} at iteration "
                    f"{iteration} (|r| = {r_norm:.3g} m, first {norms[0]:.3g} m, accelerator "
                    f"'{spec.accelerator.type}'): try a smaller coupling.window, coupling.accelerator.type = "
                    f"'iqn-ils' or 'aitken', or a smaller coupling.accelerator.omega")
            if iteration == spec.convergence.max_iterations:
                break
            x = np.ascontiguousarray(accelerator.update(x, x_tilde))
        coupling.window_iterations(iteration, converged)
        if not converged and spec.convergence.on_max_iterations == "stop":
            raise CouplingDiverged(
                f"two-way-implicit window {coupling.window + 1} did not converge in {iteration} iterations "
                f"(|r| = {norms[-1]:.3g} m, measure {measure:.3g} >= tolerance {spec.convergence.tolerance:g}); "
                f"set coupling.convergence.on_max_iterations = 'continue' to go on with the window flagged, or "
                f"raise coupling.convergence.max_iterations")
        accelerator.end_window()
        accepted.append(x)
        del accepted[:-2]
        coupling.end_window(reply)
