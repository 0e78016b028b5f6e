"""IQN-ILS: interface quasi-Newton with an inverse Jacobian from least squares (Degroote et al. 2009).

From the differences of residuals V = [dr_i] and of operator outputs W = [dx~_i] of this window's iterations
(and of up to `reuse` past windows, the converged iteration's difference included, as preCICE keeps it),
c = argmin |V c + r_k| and x_next = x~_k + W c. Columns are QR-filtered:
a column whose part orthogonal to the newer ones is below `filter` times its norm is dropped, so
near-dependent columns (and zero residual differences) never reach the least-squares solve. With no usable
column (first iteration of the first window) it falls back to constant relaxation.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cosim_common.scene.core import spec

from . import base
from .secants import Secants

NAME = "iqn-ils"
DOC = "IQN-ILS quasi-Newton"
RANK = 1
OFFERS = ""
SMALLER = ("omega",)


@dataclass(kw_only=True)
class Parameters:
    omega: float = spec(0.1, doc="iqn-ils: the relaxation of an iteration with no usable history", gt=0, le=1)
    reuse: int = spec(8, doc="iqn-ils: past windows whose iterations are reused", ge=0)
    filter: float = spec(1e-2, doc="iqn-ils: QR filter limit (drop near-dependent columns)", gt=0, lt=1)


class Accelerator(base.Accelerator):
    def __init__(self, spec: Parameters):
        self.omega = spec.omega
        self.secants = Secants(spec.reuse, spec.filter)

    def start_window(self) -> None:
        self.secants.start_window()

    def update(self, x: np.ndarray, x_tilde: np.ndarray, model=None) -> np.ndarray:
        r = (x_tilde - x).ravel()
        xt = x_tilde.ravel()
        self.secants.record(r, xt)
        fit = self.secants.least_squares(r)
        if fit is None:
            return x + self.omega * (x_tilde - x)
        return (xt - fit[2]).reshape(x.shape)

    def end_window(self, x: np.ndarray | None = None, x_tilde: np.ndarray | None = None) -> None:
        if x is not None and self.secants.last is not None:
            self.secants.record((x_tilde - x).ravel(), x_tilde.ravel())
        self.secants.end_window()

    @property
    def relaxation(self) -> float:
        return None if self.secants.used_columns else self.omega

    def state(self) -> dict:
        return self.secants.state()

    def load_state(self, state: dict) -> None:
        self.secants.load_state(state)
