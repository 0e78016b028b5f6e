"""Convergence criteria of the implicit coupling, chosen by name (`coupling.convergence.measure`); a new one is a
module declaring NAME, DOC and `measure(r_norm, x_norm, r0_norm)`, and its line in CRITERIA.

Each looks at the residual r_k = x~_k - x_k of iteration k (1-based) in a window and says whether it is small
enough; `Convergence` keeps the per-window bookkeeping (the first residual, min/max iterations).
"""
from __future__ import annotations

import numpy as np

from cosim_common.registry import Registry

from . import absolute, relative, residual_relative

CRITERIA = Registry("convergence measure", (absolute, relative, residual_relative))


class Convergence:
    def __init__(self, spec):
        self.measure = CRITERIA[spec.measure].measure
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
