"""auto: one-way until the tool's deformation matters, then two-way.

Every `check_every` windows the master measures the feedback the one-way run leaves out: the FE displacement
under the last facet forces is fed to a trial DEM window (from a checkpoint, then discarded), and the relative
change of the facet forces against the rigid window is compared with the threshold. Above it, the run says so
(log, summary `events.auto_switch`) and continues in the two-way mode the scene names.
"""
from __future__ import annotations

import sys

import numpy as np


NAME = "auto"
DOC = "one-way until the measured feedback of the tool's deformation exceeds coupling.auto.threshold, then two-way"


def _scheme(mode: str):
    # the registry holds this module too: asked when a run switches, not at import
    from . import SCHEMES
    return SCHEMES[mode].Scheme


class Scheme:
    def __init__(self, coupling):
        self.coupling = coupling
        self.spec = coupling.scene.coupling.auto
        self.two_way = None
        self.last_force: np.ndarray | None = None
        self.feedback: list[tuple[int, float]] = []

    def run(self) -> None:
        c = self.coupling
        total = c.scene.n_windows
        while self.two_way is None and c.record.windows_done < total:
            w = c.record.windows_done + 1
            if self.last_force is not None and np.any(self.last_force) and w % self.spec.check_every == 0:
                if self._measure() > self.spec.threshold:
                    self._switch()
                    break
            reply = c.advance_dem()
            self.last_force = np.array(reply["vertex_force_last"])
            if c.record.windows_done + 1 == total or reply.stopped:
                c.exchange(self.last_force)
            c.end_window(reply, self)
            if c.stopped:
                return
        if self.two_way is not None:
            self.two_way.run()

    def _measure(self) -> float:
        """Relative change of the facet forces in a trial window with the facets at the FE displacement."""
        c = self.coupling
        u = np.ascontiguousarray(c.exchange(self.last_force))
        c.checkpoint_dem()
        rigid = np.array(c.advance_dem()["vertex_force_last"])
        c.restore_dem()
        flexible = np.array(c.advance_dem(u)["vertex_force_last"])
        c.restore_dem()
        scale = np.linalg.norm(rigid)
        feedback = float(np.linalg.norm(flexible - rigid) / scale) if scale > 0 else 0.0
        self.feedback.append((c.record.windows_done + 1, feedback))
        c.record.events["auto_feedback_max"] = max(c.record.events.get("auto_feedback_max", 0.0), feedback)
        return feedback

    def _switch(self) -> None:
        c = self.coupling
        window, feedback = self.feedback[-1]
        mode = self.spec.switch_to
        reason = (f"feeding the FE displacement back changes the facet forces by {100 * feedback:.3g}% "
                  f"(threshold {100 * self.spec.threshold:.3g}%)")
        c.record.events["auto_switch"] = {"window": window, "time": c.record.time, "to": mode, "feedback": feedback,
                                   "threshold": self.spec.threshold, "reason": reason}
        if not c.quiet:
            print(f"auto: switching to {mode} at window {window} (t = {c.record.time:.4g} s): {reason}",
                  file=sys.stderr, flush=True)
        self.two_way = _scheme(mode)(c)

    def state(self) -> dict:
        state = {"switched": np.array(self.two_way is not None)}
        if self.last_force is not None:
            state["last_force"] = self.last_force
        if self.two_way is not None:
            state.update({f"two_way_{k}": v for k, v in self.two_way.state().items()})
        return state

    def load_state(self, state: dict) -> None:
        self.last_force = state.get("last_force")
        if bool(state["switched"]):
            self.two_way = _scheme(self.spec.switch_to)(self.coupling)
            self.two_way.load_state({k[len("two_way_"):]: v for k, v in state.items() if k.startswith("two_way_")})


