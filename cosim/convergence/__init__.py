"""Convergence criteria of the implicit coupling, chosen by name (`coupling.convergence.measure`).

Each looks at the residual r_k = x~_k - x_k of iteration k (1-based) in a window and says whether it is small
enough: absolute |r_k| < tol, relative |r_k| / |x~_k| < tol, residual-relative |r_k| / |r_1| < tol.
"""
from .criteria import CRITERIA, Convergence

__all__ = ["CRITERIA", "Convergence"]
