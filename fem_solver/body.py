"""The elastic FE body: mesh, assembled stiffness, factorized solver, loads and results (no transport)."""
from __future__ import annotations

import time

import meshio
import numpy as np

from cosim.scene import FemSpec

from . import assembly, mesh as meshing
from .solve import StaticSolver
from .stress import StressRecovery, von_mises


class ElasticBody:
    def __init__(self, spec: FemSpec):
        started = time.perf_counter()
        self.spec = spec
        self.order = spec.order
        self.mesh = meshing.build_mesh(spec.mesh, spec.refine)
        self.basis = assembly.vector_basis(self.mesh, self.order)
        self.node_coords = meshing.node_coords(self.mesh, self.order)
        self.n_nodes = len(self.node_coords)
        self.n_dofs = 3 * self.n_nodes
        fixed_nodes = np.unique(np.concatenate([
            meshing.surface(self.mesh, meshing.face_facets(self.mesh, face), self.order).nodes
            for face in spec.fixed]))
        self.fixed_nodes = fixed_nodes
        self.interface = meshing.surface(self.mesh, meshing.face_facets(self.mesh, spec.interface), self.order)
        K = assembly.stiffness(self.basis, spec.material.E, spec.material.nu)
        self.solver = StaticSolver(K, (3 * fixed_nodes[:, None] + np.arange(3)).ravel())
        self.stress = StressRecovery(self.basis, self.order, spec.material.E, spec.material.nu)
        self.setup_time = time.perf_counter() - started
        self.f = np.zeros(self.n_dofs)
        self.u = np.zeros(self.n_dofs)
        self._von_mises = None

    def solve_interface_load(self, interface_force: np.ndarray) -> np.ndarray:
        """Static solve under nodal forces on the interface nodes; returns their displacements."""
        self.f = np.zeros(self.n_dofs)
        dofs = 3 * self.interface.nodes[:, None] + np.arange(3)
        self.f[dofs.ravel()] = interface_force.ravel()
        self.u = self.solver.solve(self.f)
        self._von_mises = None
        return self.u.reshape(-1, 3)[self.interface.nodes]

    def von_mises(self) -> np.ndarray:
        if self._von_mises is None:
            self._von_mises = von_mises(self.stress.nodal_stress(self.u))
        return self._von_mises

    def reaction_total(self) -> np.ndarray:
        return self.solver.reactions(self.u, self.f).reshape(-1, 3).sum(axis=0)

    def results(self) -> dict:
        u = self.u.reshape(-1, 3)
        vm = self.von_mises()
        return {"order": self.order, "nodes": int(self.n_nodes), "dofs": int(self.n_dofs),
                "E": self.spec.material.E, "nu": self.spec.material.nu,
                "max_displacement": float(np.linalg.norm(u, axis=1).max()),
                "max_von_mises": float(vm.max()), "reaction_total": self.reaction_total().tolist(),
                "setup_time_s": self.setup_time}

    def write_vtu(self, path) -> None:
        u = self.u.reshape(-1, 3)
        vm = self.von_mises()
        fixed = np.zeros(self.n_nodes)
        fixed[self.fixed_nodes] = 1.0
        cell_type = "tetra10" if self.order == 2 else "tetra"
        cells = self.basis.element_dofs[::3].T // 3 if self.order == 2 else self.mesh.t.T
        meshio.write(path, meshio.Mesh(self.node_coords, [(cell_type, np.ascontiguousarray(cells))], point_data={
            "displacement": u, "von_mises": vm, "applied_force": self.f.reshape(-1, 3), "fixed": fixed}))
