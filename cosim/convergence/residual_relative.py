"""The `residual-relative` convergence measure: |r_k| / |r_1|, against the window's first residual."""
NAME = "residual-relative"
DOC = "|r_k| / |r_1|, against the window's first residual"


def measure(r_norm: float, x_norm: float, r0_norm: float) -> float:
    return r_norm / r0_norm if r0_norm > 0.0 else 0.0
