"""Stresses: from the displacement's gradient at quadrature points, L2-projected to the nodes."""
from __future__ import annotations

import numpy as np
from scipy.sparse.linalg import splu
from skfem import Basis, BilinearForm, LinearForm, asm

from .assembly import element


@BilinearForm
def _mass(u, v, w):
    return u * v


@LinearForm
def _load(v, w):
    return w.field * v


class StressRecovery:
    def __init__(self, vector_basis: Basis, order: int, E: float, nu: float):
        self.vector_basis = vector_basis
        self.scalar_basis = Basis(vector_basis.mesh, element(order), quadrature=vector_basis.quadrature)
        self.mass_lu = splu(asm(_mass, self.scalar_basis).tocsc())
        self.lam = E * nu / ((1 + nu) * (1 - 2 * nu))
        self.mu = E / (2 * (1 + nu))

    def nodal_stress(self, u: np.ndarray) -> np.ndarray:
        """Six stress components (xx, yy, zz, yz, xz, xy) at each node, shape (n_nodes, 6)."""
        grad = self.vector_basis.interpolate(u).grad  # (3, 3, elements, points)
        strain = 0.5 * (grad + grad.transpose(1, 0, 2, 3))
        trace = strain[0, 0] + strain[1, 1] + strain[2, 2]
        sigma = 2 * self.mu * strain
        for i in range(3):
            sigma[i, i] += self.lam * trace
        comps = [sigma[0, 0], sigma[1, 1], sigma[2, 2], sigma[1, 2], sigma[0, 2], sigma[0, 1]]
        out = np.empty((self.scalar_basis.N, 6))
        for c, values in enumerate(comps):
            out[:, c] = self.mass_lu.solve(asm(_load, self.scalar_basis, field=values))
        return out


def von_mises(stress: np.ndarray) -> np.ndarray:
    xx, yy, zz, yz, xz, xy = stress.T
    return np.sqrt(0.5 * ((xx - yy) ** 2 + (yy - zz) ** 2 + (zz - xx) ** 2) + 3.0 * (yz ** 2 + xz ** 2 + xy ** 2))
