"""The FE body's interface compliance S as the coupling sees it: DEM facet-vertex forces v to the displacement of
the DEM facet vertices, S v = H S_fe H^T v (H the mapping, S_fe the FE body's answer to interface loads, the
`respond` command: a solve with the factorization in hand that changes no FE state). On 6-node faces an
exchange loads the FE through the faces' shape functions at the contact points instead
(`mapping.ConsistentFaceLoads`); S keeps H^T, which moves the same resultants to the same DEM vertices, the faces'
nodes there.

S is asked column by column for the vertex DOFs a contact touches, and the columns are kept: for a static body
(or a dynamic one at a fixed step) S never changes, so every later window and iteration reuses them without a
message. Where the kept columns would pass `budget_bytes` (a large interface), S is applied one vector at a
time, each an FE solve.
"""
from __future__ import annotations

import numpy as np

BUDGET_BYTES = 256 * 2 ** 20
# loads per `respond` message: bounds a message's size on a large interface
BATCH = 128


class InterfaceCompliance:
    def __init__(self, coupling, n_vertices: int, budget_bytes: int = BUDGET_BYTES):
        self.coupling = coupling
        self.n_dofs = 3 * n_vertices
        self.capacity = max(0, budget_bytes // (8 * self.n_dofs))
        self.column_of: dict[int, int] = {}          # vertex DOF -> its column in `columns`
        self.columns = np.zeros((self.n_dofs, 0))
        self.solves = 0

    def _respond(self, vertex_forces: np.ndarray) -> np.ndarray:
        """S of a stack of DEM vertex forces (k, n_dofs) -> (k, n_dofs), through the FE process."""
        c = self.coupling
        k = len(vertex_forces)
        fe = np.array([c.mapping.vertex_forces_to_fe(v.reshape(-1, 3)) for v in vertex_forces])
        u = np.array(c.fem.respond(c.record.windows_done, fe))
        self.solves += k
        return np.array([c.mapping.displacements_to_dem(ui).ravel() for ui in u])

    def keeps(self, dofs: np.ndarray) -> bool:
        """Whether S's columns of these DOFs are (or can be) kept in memory."""
        missing = sum(1 for d in dofs if int(d) not in self.column_of)
        return len(self.column_of) + missing <= self.capacity

    def columns_for(self, dofs: np.ndarray) -> np.ndarray:
        """Where S[:, dofs] sits among the kept columns (fetching those not kept yet): S[:, dofs] is
        self.columns[:, index]."""
        missing = [int(d) for d in dofs if int(d) not in self.column_of]
        if missing:
            new = [self._respond(self._units(missing[start:start + BATCH]))
                   for start in range(0, len(missing), BATCH)]
            first = self.columns.shape[1]
            self.columns = np.hstack([self.columns] + [block.T for block in new])
            for i, d in enumerate(missing):
                self.column_of[d] = first + i
        return np.array([self.column_of[int(d)] for d in dofs], dtype=np.int64)

    def _units(self, dofs: list[int]) -> np.ndarray:
        unit = np.zeros((len(dofs), self.n_dofs))
        unit[np.arange(len(dofs)), dofs] = 1.0
        return unit

    def times(self, index: np.ndarray, v: np.ndarray) -> np.ndarray:
        """S[:, dofs] @ v with `index` from columns_for: the kept columns times v scattered over them (no copy of
        the columns)."""
        spread = np.zeros(self.columns.shape[1])
        spread[index] = v
        return self.columns @ spread

    def apply(self, vertex_force: np.ndarray) -> np.ndarray:
        """S v for one vertex force vector (n_dofs,), as one FE solve."""
        return self._respond(vertex_force[None])[0]
