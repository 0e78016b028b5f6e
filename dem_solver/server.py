"""The DEM solver process: answers the master's commands (init, advance, output)."""
from __future__ import annotations

from pathlib import Path


from cosim.protocol import Message
from cosim.scene import DemSpec, build
from cosim.checkpoint import load_npz, save_npz
from cosim.transport import CommandError

from . import output
from .shapes import FacetMesh
from .solver import DemSolver


class DemServer:
    def __init__(self):
        self.solver: DemSolver | None = None
        self.saved: dict | None = None

    def handlers(self):
        return {"init": self.init, "advance": self.advance, "output": self.output,
                "checkpoint": self.checkpoint, "restore": self.restore}

    def init(self, msg: Message) -> Message:
        spec = build(DemSpec, msg.fields["dem"], "dem")
        if "facet_vertices" in msg.arrays:
            facets = FacetMesh.build(msg["facet_vertices"], msg["facet_triangles"])
        else:
            facets = FacetMesh.empty()
        self.solver = DemSolver(spec, facets, float(msg.fields["window"]))
        s = self.solver
        return Message("ok", {"dt": s.dt, "critical_dt": s.critical_dt, "steps_per_window": s.steps_per_window,
                              "particles": int(len(s.spheres.radius)), "facets": int(len(facets.triangles)),
                              "total_mass": float(s.spheres.mass.sum())})

    def advance(self, msg: Message) -> Message:
        s = self._solver()
        forces = s.advance(msg.arrays.get("u_end"))
        try:
            s.check_finite()
        except FloatingPointError as exc:
            raise CommandError(str(exc)) from None
        return Message("ok", {"time": s.time, "steps": s.steps, "kinetic_energy": s.spheres.kinetic_energy(),
                              "wall_force": s.wall_force_last.sum(axis=0).tolist()},
                       {"vertex_force_mean": forces, "vertex_force_last": s.vertex_force_last})

    def output(self, msg: Message) -> Message:
        s = self._solver()
        stem = Path(msg.fields["path"])
        stem.parent.mkdir(parents=True, exist_ok=True)
        particles = stem.with_name(stem.name + "_particles.vtu")
        output.write_particles(particles, s.spheres)
        files = [particles.name]
        if len(s.facets.triangles):
            facets = stem.with_name(stem.name + "_facets.vtu")
            output.write_facets(facets, s.facet_positions(), s.facets.triangles, s.vertex_force_last)
            files.append(facets.name)
        return Message("ok", {"files": files})

    def checkpoint(self, msg: Message) -> Message:
        """Saves the state in memory (implicit coupling's window start) or, given a path, to an .npz file."""
        state = self._solver().state()
        path = msg.fields.get("path")
        if path is None:
            self.saved = state
        else:
            save_npz(path, state)
        return Message("ok")

    def restore(self, msg: Message) -> Message:
        path = msg.fields.get("path")
        if path is None:
            if self.saved is None:
                raise CommandError("restore without a checkpoint")
            state = self.saved
        else:
            state = load_npz(path)
        self._solver().load_state(state)
        return Message("ok")

    def _solver(self) -> DemSolver:
        if self.solver is None:
            raise CommandError("dem solver got a command before init")
        return self.solver
