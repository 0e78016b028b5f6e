"""Constant under-relaxation: x_next = x + omega (x~ - x)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cosim_common.scene.core import spec

NAME = "constant"
DOC = "constant under-relaxation"


@dataclass(kw_only=True)
class Parameters:
    omega: float = spec(0.3, doc="constant: the relaxation factor", gt=0, le=1)


class Accelerator:
    uses_tangent = False

    def __init__(self, spec: Parameters):
        self.omega = spec.omega

    def start_window(self) -> None:
        pass

    def update(self, x: np.ndarray, x_tilde: np.ndarray, model=None) -> np.ndarray:
        return x + self.omega * (x_tilde - x)

    def end_window(self, x: np.ndarray | None = None, x_tilde: np.ndarray | None = None) -> None:
        pass

    @property
    def relaxation(self) -> float:
        return self.omega

    def state(self) -> dict:
        return {}

    def load_state(self, state: dict) -> None:
        pass
