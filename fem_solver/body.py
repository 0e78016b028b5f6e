"""The elastic FE body: mesh, assembled matrices, factorized solver, supports, loads and results (no transport)."""
from __future__ import annotations

import resource
import time

import numpy as np

from cosim_common.scene import FemSpec

from . import mesh as meshing
from .assembly import ElasticityAssembler
from .errors import NonFiniteSolution
from .frame import MovingFrame
from .solve import ElasticSystem
from .stress import StressRecovery, principal, turned, von_mises

PEAK_STRESS_NOTE = ("max_von_mises is the largest nodal value; under a concentrated load it grows without bound "
                    "as the mesh is refined (singular elastic solution): use probes or the footprint mapping")


def peak_memory_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


class ElasticBody:
    def __init__(self, spec: FemSpec, window: float | None = None):
        started = time.perf_counter()
        self.spec = spec
        self.order = spec.order
        self.fe_mesh = meshing.build_mesh(spec.mesh, spec.refine)
        self.mesh = self.fe_mesh.mesh
        self.assembler = ElasticityAssembler(self.mesh.p, self.mesh.t, self.order)
        self.node_coords = meshing.node_coords(self.mesh, self.order)
        self.n_nodes = len(self.node_coords)
        self.n_dofs = 3 * self.n_nodes
        held, values = self._supports()
        self.held_dofs = held
        self.fixed_nodes = np.unique(held // 3)
        self.interface = self.surface(spec.interface)
        material = spec.material
        K = self.assembler.assemble(material.E, material.nu)
        dyn = spec.dynamics
        M = self.assembler.mass(material.rho) if dyn.enabled else None
        if dyn.enabled and window is None:
            raise ValueError("fem.dynamics.enabled needs the coupling window as the time step")
        self.system = ElasticSystem(K, held, values, spec.solver, coords=self.node_coords, M=M, dt=window,
                                    damping=(dyn.damping_alpha, dyn.damping_beta))
        self.stress = StressRecovery(self.assembler, material.E, material.nu)
        self.frame = MovingFrame(spec.motion, self.node_coords)
        self.setup_time = time.perf_counter() - started
        self.solve_times: list[float] = []
        self.f = np.zeros(self.n_dofs)
        if self.system.dynamic:
            # Prescribed displacements act from t = 0 (held at their values, the rest of the body at rest).
            self.u = self.system.u.copy()
        else:
            self.u = self.system.solve(self.f) if np.any(values) else np.zeros(self.n_dofs)
        self._nodal_stress = None

    def surface(self, name: str) -> meshing.Surface:
        facets = meshing.select_facets(self.fe_mesh, name, self.spec.boundaries)
        return meshing.surface(self.mesh, facets, self.order)

    def _supports(self):
        held, values = meshing.support_dofs(self.fe_mesh, self.spec, self.order)
        free = meshing.free_motions(self.node_coords, held)
        if free:
            raise meshing.MeshError(f"the supports (fem.fixed, fem.supports) leave the body free to move "
                                    f"({', '.join(free)}): its stiffness is singular")
        return held, values

    # ---------------------------------------------------------------- loads
    def solve_nodal(self, f: np.ndarray, time: float = 0.0) -> np.ndarray:
        """Solves under nodal forces f (n_dofs,), in the body's axes, at `time` (the end of the step: where
        the moving frame's loads are taken) and returns the full displacement (n_dofs,)."""
        self.f = np.asarray(f, dtype=float).copy()
        frame_load, depends = (self.frame.inertial_load(self.system.M, time) if self.system.dynamic
                               else (None, False))
        u = self.system.solve(self.f, frame_load, depends)
        bad = np.flatnonzero(~np.all(np.isfinite(u.reshape(-1, 3)), axis=1))
        if len(bad):
            x = self.node_coords[bad[0]]
            raise NonFiniteSolution(f"non-finite displacement at FE node {bad[0]} (at {x[0]:.6g}, {x[1]:.6g}, "
                                    f"{x[2]:.6g} m; {len(bad)} of {self.n_nodes} nodes)")
        self.u = u
        self.solve_times.append(self.system.last_solve_time)
        self._nodal_stress = None
        return self.u

    def solve_interface_load(self, interface_force: np.ndarray, time: float = 0.0) -> np.ndarray:
        """Solves under nodal forces on the interface nodes (the body's axes) at `time`; returns their
        displacements."""
        interface_force = np.asarray(interface_force, dtype=float)
        if interface_force.shape != (len(self.interface.nodes), 3):
            raise ValueError(f"interface force of shape {interface_force.shape}, expected "
                             f"({len(self.interface.nodes)}, 3)")
        f = np.zeros(self.n_dofs)
        dofs = 3 * self.interface.nodes[:, None] + np.arange(3)
        f[dofs.ravel()] = np.asarray(interface_force, dtype=float).ravel()
        self.solve_nodal(f, time)
        return self.u.reshape(-1, 3)[self.interface.nodes]

    def interface_response(self, interface_forces: np.ndarray) -> np.ndarray:
        """Interface displacements (k, n_interface, 3) answering each of k extra interface loads (k, n_interface, 3)
        on their own (the compliance of the interface), without changing the body's state."""
        nodes = self.interface.nodes
        loads = np.asarray(interface_forces, dtype=float)
        if loads.ndim != 3 or loads.shape[1:] != (len(nodes), 3):
            raise ValueError(f"interface loads of shape {loads.shape}, expected (k, {len(nodes)}, 3)")
        dofs = (3 * nodes[:, None] + np.arange(3)).ravel()
        f = np.zeros((self.n_dofs, len(loads)))
        f[dofs] = loads.reshape(len(loads), -1).T
        u = self.system.response(f)
        return np.ascontiguousarray(u[dofs].T.reshape(len(loads), len(nodes), 3))

    def commit(self) -> None:
        self.system.commit()

    def state(self) -> dict:
        """Everything a restart needs: the last load and solution, and (dynamic) the committed u, v, a."""
        out = {"u": self.u, "f": self.f}
        if self.system.dynamic:
            out.update(state_u=self.system.u, state_v=self.system.v, state_a=self.system.a)
        return out

    def set_state(self, state: dict) -> None:
        self.u, self.f = np.array(state["u"]), np.array(state["f"])
        if self.system.dynamic:
            self.system.u, self.system.v, self.system.a = (np.array(state[k]) for k in ("state_u", "state_v",
                                                                                          "state_a"))
            self.system.trial = None
        self._nodal_stress = None

    # ---------------------------------------------------------------- results
    def nodal_stress(self) -> np.ndarray:
        if self._nodal_stress is None:
            self._nodal_stress = self.stress.nodal_stress(self.u)
        return self._nodal_stress

    def von_mises(self) -> np.ndarray:
        return von_mises(self.nodal_stress())

    def reactions(self) -> np.ndarray:
        return self.system.reactions(self.u, self.f).reshape(-1, 3)

    def reaction_total(self) -> np.ndarray:
        return self.reactions().sum(axis=0)

    def probes(self) -> dict:
        if not self.spec.probes:
            return {}
        points = np.array([p.point for p in self.spec.probes], dtype=float)
        disp, stress = self.stress.at_points(self.u, points)
        out = {}
        for probe, d, s in zip(self.spec.probes, disp, stress):
            if not np.isfinite(d).all():
                out[probe.name] = {"point": probe.point, "inside": False}
                continue
            out[probe.name] = {"point": probe.point, "inside": True, "displacement": d.tolist(),
                               "von_mises": float(von_mises(s[None])[0]), "stress": s.tolist(),
                               "principal_stress": principal(s[None])[0].tolist()}
        return out

    def results(self) -> dict:
        u = self.u.reshape(-1, 3)
        s = self.nodal_stress()
        vm = von_mises(s)
        p = principal(s)
        out = {"order": self.order, "nodes": int(self.n_nodes), "dofs": int(self.n_dofs),
               "elements": int(self.mesh.t.shape[1]), "E": self.spec.material.E, "nu": self.spec.material.nu,
               "analysis": "dynamic" if self.system.dynamic else "static",
               "max_displacement": float(np.linalg.norm(u, axis=1).max()),
               "max_von_mises": float(vm.max()), "max_von_mises_note": PEAK_STRESS_NOTE,
               "max_principal_stress": float(p[:, 0].max()), "min_principal_stress": float(p[:, 2].min()),
               "reaction_total": self.reaction_total().tolist(),
               "solver": self.system.solver_name, "setup_time_s": self.setup_time,
               "solves": len(self.solve_times),
               "solve_time_mean_s": float(np.mean(self.solve_times)) if self.solve_times else 0.0,
               "memory_peak_mb": peak_memory_mb()}
        probes = self.probes()
        if probes:
            out["probes"] = probes
        return out

    def write_vtu(self, path, time: float = 0.0, extra=None) -> None:
        """The body's fields at its nodes, drawn where its motion has taken it at `time` (the mesh as the scene
        draws it, turned and carried), vectors and the stress in the world's axes; `extra`: more point fields by
        name (the coupling's, e.g. the wear depth)."""
        import meshio
        R = self.frame.rotation(time)
        s = self.nodal_stress()
        fixed = np.zeros(self.n_nodes)
        fixed[self.fixed_nodes] = 1.0
        cell_type = "tetra10" if self.order == 2 else "tetra"
        cells = np.ascontiguousarray(self.assembler.enodes.T)
        points = self.frame.place(time, self.frame.local)

        def world(vectors):
            return vectors.reshape(-1, 3) @ R.T
        meshio.write(path, meshio.Mesh(points, [(cell_type, cells)], point_data={
            "displacement": world(self.u), "von_mises": von_mises(s), "applied_force": world(self.f),
            "fixed": fixed, "stress": turned(s, R), "principal_stress": principal(s),
            "reaction_force": world(self.reactions()), **(extra or {})}))

