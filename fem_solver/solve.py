"""Static solves with the stiffness factorized once per run and reused for every load."""
from __future__ import annotations

import numpy as np
from scipy.sparse.linalg import splu


class StaticSolver:
    def __init__(self, K, fixed_dofs: np.ndarray):
        self.K = K.tocsr()
        n = K.shape[0]
        self.fixed = np.asarray(fixed_dofs, dtype=np.int64)
        free = np.ones(n, dtype=bool)
        free[self.fixed] = False
        self.free = np.flatnonzero(free)
        # MMD on A^T+A is far better than the default ordering for these symmetric 3-D systems.
        self.lu = splu(self.K[self.free][:, self.free].tocsc(), permc_spec="MMD_AT_PLUS_A")

    def solve(self, f: np.ndarray) -> np.ndarray:
        u = np.zeros_like(f)
        u[self.free] = self.lu.solve(f[self.free])
        return u

    def reactions(self, u: np.ndarray, f: np.ndarray) -> np.ndarray:
        """Nodal forces the supports exert on the body (zero at free DOFs)."""
        r = np.zeros_like(f)
        r[self.fixed] = self.K[self.fixed] @ u - f[self.fixed]
        return r
