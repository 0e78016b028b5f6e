"""Convergence criteria of the implicit coupling, chosen by name (`coupling.convergence.measure`); a new one is a
module declaring NAME, DOC and `measure(r_norm, x_norm, r0_norm)`, and its line in CRITERIA.

Each looks at the residual r_k = x~_k - x_k of iteration k (1-based) in a window and says whether it is small
enough; `Convergence` keeps the per-window bookkeeping (the first residual, min/max iterations).

A window map that is not a smooth function of x (the DEM's answer jitters with contacts that start a step
earlier or later) cannot be iterated below its own jitter, its noise floor. `Convergence.at_floor` accepts a
window whose residual has come down to its measured floor (within FLOOR_FACTOR) and stopped decreasing: the
state `converged_at_floor`, distinct from `converged`.
"""
from __future__ import annotations

import numpy as np

from cosim_common.registry import Registry

from . import absolute, relative, residual_relative

CRITERIA = Registry("convergence measure", (absolute, relative, residual_relative))
# A residual at the floor is itself a few jitters (the iterate came from an earlier noisy answer, and its answer
# is noisy): within 3 floors it is at the floor.
FLOOR_FACTOR = 3.0
# Stopped decreasing: the last residual is not below half of the smallest before it.
STALL_RATIO = 0.5


def stalled(norms: list[float]) -> bool:
    """Whether the last residual of a window did not halve the smallest before it."""
    return len(norms) >= 2 and norms[-1] > STALL_RATIO * min(norms[:-1])


class Convergence:
    def __init__(self, spec):
        self.measure = CRITERIA[spec.measure].measure
        self.tolerance = spec.tolerance
        self.min_iterations = spec.min_iterations
        self.max_iterations = spec.max_iterations
        self.r0_norm = 0.0

    def start_window(self) -> None:
        self.r0_norm = 0.0

    def at_floor(self, norms: list[float], floor: float) -> bool:
        """Whether the residuals `norms` (m) of the window so far reached the noise floor `floor` (m) and stopped
        decreasing there."""
        return len(norms) >= self.min_iterations and norms[-1] <= FLOOR_FACTOR * floor and stalled(norms)

    def scale(self, r_norm: float, measure: float, tolerance: float) -> float:
        """The residual norm (m) at which the measure would reach `tolerance` (each measure is |r| over a scale)."""
        return tolerance * r_norm / measure if measure > 0.0 else tolerance

    def assess(self, iteration: int, x: np.ndarray, x_tilde: np.ndarray) -> tuple[float, float, bool]:
        """(|r|, the measure's value, converged?) for iteration `iteration` (1-based)."""
        r_norm = float(np.linalg.norm(x_tilde - x))
        if iteration == 1:
            self.r0_norm = r_norm
        value = self.measure(r_norm, float(np.linalg.norm(x_tilde)), self.r0_norm)
        return r_norm, value, iteration >= self.min_iterations and value < self.tolerance
