"""A duration in whole steps, its one rounding: the coupling windows of a run, the DEM steps of a window, of a
rest, of the time before the equilibrium checks start."""
from __future__ import annotations

import math

# A hair of tolerance: a window of 0.05 s at 1e-3 s is 50 steps, not the 51 its floating-point ratio
# 50.00000000000001 would round up to.
HAIR = 1e-9


def whole_steps(duration: float, step: float) -> int:
    """The fewest steps of length `step` that cover `duration`: at least one for a duration, none for none."""
    return max(1, math.ceil(duration / step - HAIR)) if duration > 0.0 else 0
