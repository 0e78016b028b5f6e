"""Stresses: exact element stresses of the FE solution, their volume-weighted average at the nodes, von Mises
and principal stresses.

The peak of a nodal stress under a concentrated (point or nodal) load grows without bound as the mesh is refined
(the elastic solution is singular there): report it as a mesh-dependent number, and use probe points away from
the load, or the `footprint` mapping, for stresses that converge.
"""
from __future__ import annotations

import numpy as np

from .assembly import ElasticityAssembler, shape_functions
from cosim_common.fe_numbering import TET_EDGES

VOIGT = ("xx", "yy", "zz", "yz", "xz", "xy")


class StressRecovery:
    def __init__(self, assembler: ElasticityAssembler, E: float, nu: float):
        self.assembler = assembler
        self.E, self.nu = E, nu

    def element_stress(self, u: np.ndarray) -> np.ndarray:
        """(nel, 4, 6): the FE stress at each element's vertices (linear inside a P2 element)."""
        return self.assembler.vertex_stress(u, self.E, self.nu)

    def nodal_stress(self, u: np.ndarray) -> np.ndarray:
        """Six stress components (xx, yy, zz, yz, xz, xy) at each node, shape (n_nodes, 6): the exact element
        stresses at the node averaged over the elements around it, weighted by their volumes.

        Local and exact for a uniform stress; a global L2 projection costs a factorization of the mass matrix
        (or a CG solve per component) for no gain in the values that matter (use probes for those)."""
        a = self.assembler
        at_vertices = self.element_stress(u)                                     # (nel, 4, 6)
        if a.order == 2:
            at_edges = 0.5 * (at_vertices[:, TET_EDGES[:, 0]] + at_vertices[:, TET_EDGES[:, 1]])
            at_nodes = np.concatenate([at_vertices, at_edges], axis=1)          # (nel, 10, 6)
        else:
            at_nodes = at_vertices
        weights = np.repeat(a.vol, at_nodes.shape[1])
        nodes = a.enodes.T.ravel()
        total = np.zeros((a.n_nodes, 6))
        np.add.at(total, nodes, at_nodes.reshape(-1, 6) * weights[:, None])
        volume = np.bincount(nodes, weights=weights, minlength=a.n_nodes)
        return total / volume[:, None]

    def at_points(self, u: np.ndarray, points: np.ndarray):
        """Displacement (n, 3) and exact FE stress (n, 6) at points inside the body; NaN rows outside."""
        elements, bary = self.assembler.locate(points, tol=1e-9)
        inside = elements >= 0
        disp = np.full((len(points), 3), np.nan)
        stress = np.full((len(points), 6), np.nan)
        if inside.any():
            e = elements[inside]
            phi = shape_functions(bary[inside], self.assembler.order)           # (n, nloc)
            nodes = self.assembler.enodes[:, e].T                                # (n, nloc)
            disp[inside] = np.einsum("na,nac->nc", phi, u.reshape(-1, 3)[nodes])
            stress[inside] = np.einsum("nk,nkc->nc", bary[inside], self.element_stress(u)[e])
        return disp, stress


def tensor(stress: np.ndarray) -> np.ndarray:
    xx, yy, zz, yz, xz, xy = stress.T
    return np.stack([np.stack([xx, xy, xz], -1), np.stack([xy, yy, yz], -1), np.stack([xz, yz, zz], -1)], -2)


def turned(stress: np.ndarray, R: np.ndarray) -> np.ndarray:
    """The six components of R sigma R^T: the stresses in axes turned by R."""
    if np.array_equal(R, np.eye(3)):
        return stress
    t = R @ tensor(stress) @ R.T
    return np.c_[t[:, 0, 0], t[:, 1, 1], t[:, 2, 2], t[:, 1, 2], t[:, 0, 2], t[:, 0, 1]]


def von_mises(stress: np.ndarray) -> np.ndarray:
    xx, yy, zz, yz, xz, xy = stress.T
    return np.sqrt(0.5 * ((xx - yy) ** 2 + (yy - zz) ** 2 + (zz - xx) ** 2) + 3.0 * (yz ** 2 + xz ** 2 + xy ** 2))


def principal(stress: np.ndarray) -> np.ndarray:
    """Principal stresses (n, 3), largest first."""
    return np.linalg.eigvalsh(tensor(stress))[:, ::-1]
