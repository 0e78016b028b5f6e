"""The measures and the per-window bookkeeping of min/max iterations."""
from __future__ import annotations

import numpy as np


def absolute(r_norm: float, x_norm: float, r0_norm: float) -> float:
    return r_norm


def relative(r_norm: float, x_norm: float, r0_norm: float) -> float:
    return r_norm / x_norm if x_norm > 0.0 else (0.0 if r_norm == 0.0 else np.inf)


def residual_relative(r_norm: float, x_norm: float, r0_norm: float) -> float:
    return r_norm / r0_norm if r0_norm > 0.0 else 0.0


CRITERIA = {"absolute": absolute, "relative": relative, "residual-relative": residual_relative}


class Convergence:
    def __init__(self, spec):
        self.measure = CRITERIA[spec.measure]
        self.tolerance = spec.tolerance
        self.min_iterations = spec.min_iterations
        self.max_iterations = spec.max_iterations
        self.r0_norm = 0.0

    def start_window(self) -> None:
        self.r0_norm = 0.0

    def assess(self, iteration: int, x: np.ndarray, x_tilde: np.ndarray) -> tuple[float, float, bool]:
        """(|r|, the measure's value, converged?) for iteration `iteration` (1-based)."""
        r_norm = float(np.linalg.norm(x_tilde - x))
        if iteration == 1:
            self.r0_norm = r_norm
        value = self.measure(r_norm, float(np.linalg.norm(x_tilde)), self.r0_norm)
        return r_norm, value, iteration >= self.min_iterations and value < self.tolerance
