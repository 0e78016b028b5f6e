"""Aitken's dynamic relaxation (Irons-Tuck form), with a safe first factor in each window.

omega_k = -omega_{k-1} r_{k-1}.(r_k - r_{k-1}) / |r_k - r_{k-1}|^2. The first factor of a window is
sign(omega_prev) min(omega_0, |omega_prev|), so a large factor that suited the end of the last window is not
applied blindly to the first, largest residual of the next. Every factor is bounded to [-OMEGA_BOUND, OMEGA_BOUND]:
the residual differences of a granular load are noisy (contacts open and close), and a near-zero denominator
would otherwise blow the factor up.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cosim_common.scene.core import spec

from . import base

OMEGA_BOUND = 2.0
NAME = "aitken"
DOC = "Aitken dynamic relaxation"
RANK = 0
OFFERS = ""
SMALLER = ("omega",)


@dataclass(kw_only=True)
class Parameters:
    omega: float = spec(0.5, doc="aitken: the first factor (omega_0)", gt=0, le=1)


class Accelerator(base.Accelerator):
    def __init__(self, spec: Parameters):
        self.omega0 = spec.omega
        self.omega = spec.omega
        self.previous_residual: np.ndarray | None = None

    def start_window(self) -> None:
        self.omega = float(np.sign(self.omega) * min(self.omega0, abs(self.omega)))
        self.previous_residual = None

    def update(self, x: np.ndarray, x_tilde: np.ndarray, model=None) -> np.ndarray:
        r = (x_tilde - x).ravel()
        if self.previous_residual is not None:
            dr = r - self.previous_residual
            denom = float(dr @ dr)
            if denom > 0.0:
                omega = -self.omega * float(self.previous_residual @ dr) / denom
                self.omega = float(np.clip(omega, -OMEGA_BOUND, OMEGA_BOUND))
        self.previous_residual = r.copy()
        return x + self.omega * (x_tilde - x)

    def end_window(self, x: np.ndarray | None = None, x_tilde: np.ndarray | None = None) -> None:
        self.previous_residual = None

    @property
    def relaxation(self) -> float:
        return self.omega

    def state(self) -> dict:
        return {"omega": self.omega}

    def load_state(self, state: dict) -> None:
        self.omega = float(state["omega"])
