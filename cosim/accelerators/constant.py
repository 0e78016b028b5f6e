"""Constant under-relaxation: x_next = x + omega (x~ - x)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cosim_common.scene.core import spec

from . import base

NAME = "constant"
DOC = "constant under-relaxation"
RANK = 0
OFFERS = ""
SMALLER = ("omega",)


@dataclass(kw_only=True)
class Parameters:
    omega: float = spec(0.3, doc="constant: the relaxation factor", gt=0, le=1)


class Accelerator(base.Accelerator):
    def __init__(self, spec: Parameters):
        self.omega = spec.omega

    def update(self, x: np.ndarray, x_tilde: np.ndarray, model=None) -> np.ndarray:
        return x + self.omega * (x_tilde - x)

    @property
    def relaxation(self) -> float:
        return self.omega
