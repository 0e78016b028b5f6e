"""What every accelerator answers, with the answers of one that keeps nothing across iterations."""
from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np


class Accelerator(ABC):
    """Takes the current guess x (the interface displacement the DEM was driven with) and the operator's answer
    x~ (the displacement the FEM returned), and proposes the next guess. One with `uses_tangent` is also given
    the DEM's contact tangent and the FE compliance (`interface_newton.InterfaceModel`); the others get None.
    `start_window`/`end_window` bracket each coupling window (end_window with the converged iteration's x and
    x~); `state`/`load_state` carry everything across a restart."""
    uses_tangent = False

    def start_window(self) -> None:
        pass

    @abstractmethod
    def update(self, x: np.ndarray, x_tilde: np.ndarray, model=None) -> np.ndarray: ...

    def end_window(self, x: np.ndarray | None = None, x_tilde: np.ndarray | None = None) -> None:
        pass

    @property
    @abstractmethod
    def relaxation(self) -> float | None:
        """The factor of the last step where it was a relaxation, None where it was not."""

    def state(self) -> dict:
        return {}

    def load_state(self, state: dict) -> None:
        pass
