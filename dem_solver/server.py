"""The DEM solver process: answers the master's commands (init, advance, output, checkpoint, restore)."""
from __future__ import annotations

import resource
from pathlib import Path

import numpy as np

from cosim_common import replies
from cosim_common.protocol import Message
from cosim_common.scene import DemSpec, build
from cosim_common.scene.motion import MotionSpec
from cosim_common.transport import CommandError

from . import bonds, output, warmup
from .shapes import FacetMesh, read_surface
from .guard import GuardTrip
from .solver import DemSolver


class DemServer:
    def __init__(self, threading: dict):
        self.solver: DemSolver | None = None
        self.threading = threading

    def handlers(self):
        return {"kernels": self.kernels, "compile": self.compile, "init": self.init, "advance": self.advance,
                "output": self.output, "checkpoint": self.checkpoint, "restore": self.restore}

    def kernels(self, msg: Message) -> Message:
        """Whether the scene's kernels are in the cache already, and roughly how long compiling them takes."""
        return replies.DemKernels(**warmup.status(build(DemSpec, msg.fields["dem"], "dem"))).message()

    def compile(self, msg: Message) -> Message:
        spec = build(DemSpec, msg.fields["dem"], "dem")
        try:
            seconds = warmup.compile_for(spec, bool(msg.fields["fe_body"]))
        except (OSError, ValueError) as exc:
            raise CommandError(f"dem compile: {exc}") from None
        return replies.DemCompiled(seconds=seconds).message()

    def init(self, msg: Message) -> Message:
        spec = build(DemSpec, msg.fields["dem"], "dem")
        try:
            if spec.facet_mesh is not None:
                m = spec.facet_mesh
                facets = FacetMesh.build(*read_surface(m.file, m.scale, m.offset, m.flip_normals))
            elif "facet_vertices" in msg.arrays:
                facets = FacetMesh.build(msg["facet_vertices"], msg["facet_triangles"])
            else:
                facets = FacetMesh.empty()
            # the FE body's rigid motion, on top of the elastic displacement
            motion = build(MotionSpec, msg.fields.get("fe_motion") or {}, "fem.motion")
            self.solver = DemSolver(spec, facets, float(msg.fields["window"]),
                                    bool(msg.fields.get("contacts_output", False)), motion)
        except (OSError, ValueError) as exc:
            raise CommandError(f"dem init: {exc}") from None
        s = self.solver
        return replies.DemStarted(
            dt=s.dt, critical_dt=s.critical_dt, steps_per_window=s.steps_per_window, particles=s.n_particles,
            facets=int(len(facets.triangles)), facets_total=int(len(s.facets.triangles)), total_mass=s.total_mass,
            friction=s.friction, effects=s.effects(),
            threading={**self.threading, "kernels": "serial" if s.parallel is None else "parallel",
                       # serial kernels run on the calling thread alone
                       "threads_in_use": 1 if s.parallel is None else self.threading["threads"]},
            arrays={"facet_vertices": facets.vertices, "facet_triangles": facets.triangles}).message()

    def advance(self, msg: Message) -> Message:
        s = self._solver()
        try:
            forces = s.advance(msg.arrays.get("u_end"), msg.fields.get("steps"))
        except GuardTrip:
            # the window undone: the reply's guard_trip stops the run, its forces are the last good step's
            forces = s.coupling_force_last
        try:
            s.check_finite()
        except FloatingPointError as exc:
            raise CommandError(str(exc)) from None
        # the coupling's forces in the FE body's own axes; the tool's force for the history in the world's
        arrays = {"vertex_force_mean": forces, "vertex_force_last": s.coupling_force_last}
        if s.contacts_output:
            arrays.update(s.coupling_contacts())
        # the load's jitter (DemSolver.jitter), measured before the tangent: the re-runs leave the state as this
        # window left it; not for a window that stopped or that the guard undid
        if (msg.fields.get("jitter") and msg.arrays.get("u_end") is not None and not s.stop_reason
                and s.guard_trip is None):
            load = msg.fields["jitter_load"]
            answer = arrays["vertex_force_mean" if load == "window-mean" else "vertex_force_last"]
            arrays["force_jitter"] = s.jitter(msg.arrays["u_end"], msg.fields.get("steps"),
                                              float(msg.fields["jitter"]), load, answer)
        if msg.fields.get("tangent"):
            k = s.facet_tangent(msg.fields["tangent"])
            arrays.update(tangent_indptr=k.indptr.astype(np.int64), tangent_indices=k.indices.astype(np.int64),
                          tangent_data=k.data)
        return replies.DemWindow(
            time=s.time, fe_motion_time=s.fe_motion_time(), steps=s.steps, particles=s.n_particles, total_mass=s.total_mass,
            max_penetration=s.max_penetration, wall_force=s.state["wall_force_last"].sum(axis=0).tolist(),
            tool_force=s.vertex_force_last.sum(axis=0).tolist() if s.n_fe_facets else None,
            stopped=bool(s.stop_reason), stop_reason=s.stop_reason, guard_trip=s.guard_message(),
            tangential_history_rows=s.tangential_history_rows(), state_mb=s.state_bytes() / 2 ** 20,
            memory_peak_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
            history=s.history_columns(), summaries=s.effect_summaries(), arrays=arrays).message()

    def output(self, msg: Message) -> Message:
        s = self._solver()
        stem = Path(msg.fields["path"])
        stem.parent.mkdir(parents=True, exist_ok=True)
        files = []
        if s.poly:
            rocks = stem.with_name(stem.name + "_polyhedra.vtu")
            output.write_polyhedra(rocks, s.poly, s.state)
            files.append(rocks.name)
        if not s.poly or len(s.state["radius"]):
            particles = stem.with_name(stem.name + "_particles.vtu")
            output.write_particles(particles, s.state)
            files.append(particles.name)
        if len(s.walls.point):
            walls = stem.with_name(stem.name + "_walls.vtu")
            output.write_walls(walls, s.state["wall_point"], s.walls.normal, s.state["wall_force_last"])
            files.append(walls.name)
        if len(s.state["bond_pair"]):
            bonded = stem.with_name(stem.name + "_bonds.vtu")
            ends = np.concatenate([bonds.wall_ends(s.state["pos"], s.state["bond_pair"], s.state["wall_point"],
                                                   s.walls.normal),
                                   bonds.facet_ends(s.state["bond_pair"], s.bond_weight, len(s.walls.point),
                                                    s.facet_positions(), s.facets.triangles)])
            output.write_bonds(bonded, s.state, ends)
            files.append(bonded.name)
        csv_files = []
        if len(s.facets.triangles):
            facets = stem.with_name(stem.name + "_facets.vtu")
            output.write_facets(facets, s.facet_positions(), s.facets.triangles, s.vertex_force_last_all,
                                s.state["wear"] if s.spec.wear is not None else None, s.facet_areas())
            files.append(facets.name)
            if s.poly:
                footprints = stem.with_name(stem.name + "_footprints.vtu")
                polygons, forces = s.footprints()
                output.write_footprints(footprints, polygons, forces)
                files.append(footprints.name)
            instant = stem.name.rsplit("_", 1)[-1]
            csv_files = output.write_force_csvs(stem.parent, instant, s.facet_contacts(), s.facet_forces())
        arrays = {}
        if s.spec.wear is not None and s.n_fe_facets:
            arrays["fe_vertex_wear_depth"] = s.fe_vertex_wear_depth()
        return replies.DemOutputs(files=files, csv_files=csv_files, arrays=arrays).message()

    def checkpoint(self, msg: Message) -> Message:
        s = self._solver()
        try:
            s.checkpoint(msg.fields.get("path"))
        except OSError as exc:
            raise CommandError(f"dem checkpoint: {exc}") from None
        return replies.DemClock(time=s.time, steps=s.steps).message()

    def restore(self, msg: Message) -> Message:
        s = self._solver()
        try:
            s.restore(msg.fields.get("path"))
        except (OSError, ValueError) as exc:
            raise CommandError(f"dem restore: {exc}") from None
        return replies.DemClock(time=s.time, steps=s.steps).message()

    def _solver(self) -> DemSolver:
        if self.solver is None:
            raise CommandError("dem solver got a command before init")
        return self.solver
