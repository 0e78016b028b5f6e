"""Two-way implicit: each window is iterated until the particles and the deformed tool agree.

The DEM keeps a checkpoint of the window's start. Each iteration it restores it, advances the window with
the current guess of the facets' end-of-window displacement x, and returns the window's mean facet forces;
the FEM turns them into the displacement x~ = S(x). The accelerator proposes the next guess from the
residual r = x~ - x until the convergence criterion holds. A predictor gives the first guess of a window.

By default the FEM is loaded with the facet forces of the window's last step: x is the displacement at the
window's end, and a static (massless) tool's displacement answers the load of the same instant, so a
converged window is in equilibrium at its end. Impact-dominated scenes may prefer the window mean
(`coupling.load`), which a single step's force spike does not dominate.

With `coupling.adapt` a window that does not converge in max_iterations, or diverges, is restored and run again
as two halves (whole DEM steps, down to coupling.min_window); after grow_after converged pieces in a row they
double again where the coarser cut allows, never beyond coupling.window. The predictor extrapolates in time
over the unequal windows. A coupling window stays the unit of the outputs and checkpoints, which fall at its
end only.
"""
from __future__ import annotations

import numpy as np

from cosim_common.steps import whole_steps

from ..accelerators import advice as accelerator_advice, make as make_accelerator
from ..accelerators.interface_newton import InterfaceModel
from ..convergence import Convergence, stalled

NAME = "two-way-implicit"
DOC = "each window iterated until the particles and the deformed tool agree"


FORCE_KEYS = {"window-end": "vertex_force_last", "window-mean": "vertex_force_mean"}
DIVERGENCE_GROWTH = 1e3
STALL_ITERATIONS = 6


class CouplingDiverged(RuntimeError):
    """The iteration of a window diverged; the message says where and what to try."""


def _predict(history: list[tuple[int, np.ndarray]], kind: str, end_step: int) -> np.ndarray:
    """The first guess of the window ending at DEM step `end_step`, from the accepted (end step, x) before it:
    linear extrapolation in time (windows of unequal length under coupling.adapt) or the last one."""
    last_step, last = history[-1]
    if kind == "linear" and len(history) >= 2:
        before_step, before = history[-2]
        ratio = (end_step - last_step) / (last_step - before_step)
        return 2.0 * last - before if ratio == 1.0 else last + ratio * (last - before)
    return last.copy()


def boundary(n_steps: int, level: int, i: int) -> int:
    """Where piece i of a window of n_steps DEM steps cut into 2^level pieces starts (whole steps)."""
    return (i * n_steps) >> level


def piece(n_steps: int, level: int, start: int) -> int | None:
    """The length (>= 1 step) of the piece at `level` that starts at step `start` of the window (None: no cut
    of that level there). Where 2^level exceeds the steps some pieces are empty: the last of the cuts at
    `start` begins the piece."""
    i = -(-((start + 1) << level) // n_steps) - 1
    return boundary(n_steps, level, i + 1) - start if boundary(n_steps, level, i) == start else None


def _stagnating(norms: list[float]) -> bool:
    """No new smallest residual over several iterations (a residual bouncing at a level counts)."""
    return (len(norms) > STALL_ITERATIONS
            and min(norms[-STALL_ITERATIONS:]) >= min(norms[:-STALL_ITERATIONS]))


def _diverging(norms: list[float]) -> bool:
    """Growth by orders of magnitude, or no decrease over several iterations in a row of a residual that never
    fell a thousandfold (one that did converges to something: it stagnates, _stagnating, and is not called
    diverged)."""
    if not np.isfinite(norms[-1]) or (norms[0] > 0 and norms[-1] > DIVERGENCE_GROWTH * norms[0]):
        return True
    recent = norms[-(STALL_ITERATIONS + 1):]
    return (len(recent) == STALL_ITERATIONS + 1 and all(b >= a for a, b in zip(recent, recent[1:]))
            and min(norms) * DIVERGENCE_GROWTH > norms[0])


def _stagnation(norms: list[float], floor: float | None) -> str:
    """What a stagnating residual is, for the message: against its noise floor where that was measured."""
    where = f"stagnates at |r| = {norms[-1]:.3g} m after falling {norms[0] / max(min(norms), 1e-300):.3g}-fold"
    if floor is None:
        return where
    return (f"{where}, {norms[-1] / floor:.3g} x its noise floor ({floor:.3g} m): the DEM's answer is smoother "
            "than that, the accelerator does not find the fixed point")


def advice(spec) -> str:
    """What to try when a window will not converge, leaving out what the run already does."""
    tries = ["a smaller coupling.min_window"] if spec.adapt else [
        "coupling.adapt = true (halves the windows that do not converge)", "a smaller coupling.window"]
    tries += accelerator_advice(spec.accelerator)
    return ", ".join(tries[:-1]) + " or " + tries[-1] if len(tries) > 1 else tries[0]


def _tangent(reply):
    """The DEM's contact tangent of the reply, a CSR matrix over the facet vertex DOFs."""
    import scipy.sparse as sp
    indptr = np.array(reply["tangent_indptr"])
    n = len(indptr) - 1
    return sp.csr_matrix((np.array(reply["tangent_data"]), np.array(reply["tangent_indices"]), indptr), shape=(n, n))


class Scheme:
    def __init__(self, coupling):
        self.coupling = coupling
        spec = coupling.scene.coupling
        self.accelerator = make_accelerator(spec.accelerator)
        self.convergence = Convergence(spec.convergence)
        self.accepted: list[tuple[int, np.ndarray]] = [(0, np.zeros((coupling.n_facet_vertices, 3)))]
        self.load = spec.load_for("two-way-implicit")
        self.force_key = FORCE_KEYS[self.load]
        self.level = 0              # coupling.adapt: windows of 1/2^level of coupling.window
        self.in_a_row = 0           # converged windows in a row at this level

    def run(self) -> None:
        c = self.coupling
        while c.record.windows_done < c.scene.n_windows and not c.stopped:
            reply = self._adaptive_window() if c.scene.coupling.adapt else self._window(None, False)
            c.end_window(reply, self)
            if c.stopped:
                break

    def _adaptive_window(self):
        """One coupling window as pieces of 1/2^level of it: a piece that does not converge is restored and
        run again as two halves (down to coupling.min_window), and after grow_after converged pieces in a row
        the pieces double again where the coarser cut allows."""
        c = self.coupling
        spec = c.scene.coupling
        n = c.dem_setup.steps_per_window
        dt = c.dem_setup.dt
        shortest = whole_steps(spec.shortest_window(), dt)
        start = 0
        c.smallest_window = n * dt
        while start < n:
            size = piece(n, self.level, start)
            finer = piece(n, self.level + 1, start)
            reply = self._window(size, finer is not None and shortest <= finer < size)
            if reply is None:
                self.level += 1
                self.in_a_row = 0
                c.record.window_halvings += 1
                continue
            start += size
            c.smallest_window = min(c.smallest_window, size * dt)
            if reply.stopped:
                break
            c.record.time = float(reply.time)
            self.in_a_row += 1
            if (self.in_a_row >= spec.grow_after and self.level > 0
                    and piece(n, self.level - 1, start) is not None):
                self.level -= 1
                self.in_a_row = 0
        return reply

    def _window(self, steps: int | None, can_halve: bool):
        """One window of `steps` DEM steps (None: the coupling window) iterated to convergence; None where it
        did not converge and can be halved (the DEM is back at the window's start)."""
        c = self.coupling
        spec = c.scene.coupling
        n_steps = c.dem_setup.steps_per_window if steps is None else steps
        end_step = self.accepted[-1][0] + n_steps
        x = _predict(self.accepted, spec.predictor, end_step)
        c.checkpoint_dem()
        self.accelerator.start_window()
        self.convergence.start_window()
        norms: list[float] = []
        size = n_steps * c.dem_setup.dt
        floor = None        # the window map's noise floor (m), once measured
        probe = None        # the scale (m) of the next advance's jitter measurement
        for iteration in range(1, spec.convergence.max_iterations + 1):
            if iteration > 1:
                c.restore_dem()
            reply = c.advance_dem(x, self.load if self.accelerator.uses_tangent else None, steps,
                                  None if probe is None else (probe, self.load))
            x_tilde = c.exchange(reply[self.force_key])
            measured = None if probe is None else c.noise_floor(reply)
            floor = floor if measured is None else measured
            r_norm, measure, converged = self.convergence.assess(iteration, x, x_tilde)
            norms.append(r_norm)
            at_floor = not converged and floor is not None and self.convergence.at_floor(norms, floor)
            converged = converged or at_floor
            last = converged or iteration == spec.convergence.max_iterations
            diverging = not converged and _diverging(norms)
            stagnating = not (converged or diverging) and _stagnating(norms)
            halve = can_halve and (diverging or stagnating or last) and not converged
            state = ("converged_at_floor" if at_floor else "converged" if converged else "halved" if halve
                     else "unconverged" if last or stagnating else "")
            c.log_iteration(iteration, r_norm, measure, self.accelerator.relaxation, converged, size, measured,
                            state)
            if converged:
                break
            if halve:
                c.record.iterations_total += iteration
                c.restore_dem()
                self.accelerator.end_window()
                return None
            if diverging:
                raise CouplingDiverged(
                    f"two-way-implicit iteration diverged in window {c.record.windows_done + 1} at iteration "
                    f"{iteration} (|r| = {r_norm:.3g} m, first {norms[0]:.3g} m, accelerator "
                    f"'{spec.accelerator.type}'): try {advice(spec)}")
            if last or stagnating:
                break
            # the jitter at the tolerance's scale: the question is whether the map resolves the tolerance (at
            # the scale of a large residual the second difference would measure the map's curvature instead)
            probe = self.convergence.scale(r_norm, measure, spec.convergence.tolerance) if (
                spec.convergence.floor == "every-iteration") or (
                spec.convergence.floor == "when-stalled" and floor is None and stalled(norms)) else None
            model = InterfaceModel(_tangent(reply), c.compliance) if self.accelerator.uses_tangent else None
            x = np.ascontiguousarray(self.accelerator.update(x, x_tilde, model))
        c.window_iterations(iteration, converged, floor if at_floor else None)
        c.record.interface_residual = measure
        if not converged and spec.convergence.on_max_iterations == "stop":
            why = (_stagnation(norms, floor) if stagnating else
                   f"did not converge in {iteration} iterations (|r| = {norms[-1]:.3g} m, measure {measure:.3g} >= "
                   f"tolerance {spec.convergence.tolerance:g})")
            raise CouplingDiverged(
                f"two-way-implicit window {c.record.windows_done + 1} {why}; try {advice(spec)}, raise "
                f"coupling.convergence.max_iterations, or set coupling.convergence.on_max_iterations = "
                f"'continue' to go on with the window flagged")
        self.accelerator.end_window(x, x_tilde)
        self.accepted.append((end_step, x))
        del self.accepted[:-2]
        c.facet_displacement = x
        return reply

    def state(self) -> dict:
        state = {f"accepted_{i}": a for i, (_, a) in enumerate(self.accepted)}
        state["accepted_steps"] = np.array([step for step, _ in self.accepted], dtype=np.int64)
        state["adapt"] = np.array([self.level, self.in_a_row], dtype=np.int64)
        for key, value in self.accelerator.state().items():
            state[f"accelerator_{key}"] = value
        return state

    def load_state(self, state: dict) -> None:
        x = [state[k] for k in sorted(k for k in state if k.startswith("accepted_") and k != "accepted_steps")]
        self.accepted = list(zip((int(step) for step in state["accepted_steps"]), x))
        self.level, self.in_a_row = (int(v) for v in state["adapt"])
        self.accelerator.load_state({k[len("accelerator_"):]: v for k, v in state.items()
                                     if k.startswith("accelerator_")})
