"""The `relative` convergence measure: |r| / |x~|, the residual against the displacement."""
import numpy as np

NAME = "relative"
DOC = "|r| / |x~|, the residual against the displacement"


def measure(r_norm: float, x_norm: float, r0_norm: float) -> float:
    return r_norm / x_norm if x_norm > 0.0 else (0.0 if r_norm == 0.0 else np.inf)
