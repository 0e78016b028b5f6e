"""The `absolute` convergence measure: the residual's norm |r| (m)."""
NAME = "absolute"
DOC = "the residual's norm |r| (m)"


def measure(r_norm: float, x_norm: float, r0_norm: float) -> float:
    return r_norm
