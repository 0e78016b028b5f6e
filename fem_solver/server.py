"""The FEM solver process: answers the master's commands (init, solve, respond, accept, results, output,
checkpoint, restore)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from cosim_common import replies
from cosim_common.protocol import Message
from cosim_common.checkpoint import load_npz, save_npz
from cosim_common.scene import FemSpec, SceneError, build
from cosim_common.transport import CommandError

from .assembly import warm_up
from .body import ElasticBody
from .mesh import MeshError
from .solve import SingularStiffness, SolverUnavailable


class FemServer:
    def __init__(self, threads: int | None = None):
        self.body: ElasticBody | None = None
        self.threads = threads
        self.last_window = None

    def handlers(self):
        return {"init": self.init, "solve": self.solve, "respond": self.respond, "accept": self.accept, "results": self.results,
                "output": self.output, "checkpoint": self.checkpoint, "restore": self.restore}

    def init(self, msg: Message) -> Message:
        warm_up()
        try:
            self.body = ElasticBody(build(FemSpec, msg.fields["fem"], "fem"), msg.fields.get("window"))
        except (MeshError, SolverUnavailable, SceneError, SingularStiffness) as exc:
            raise CommandError(str(exc)) from None
        s = self.body.interface
        return replies.FemStarted(
            nodes=int(self.body.n_nodes), dofs=int(self.body.n_dofs), setup_time_s=self.body.setup_time,
            solver=self.body.system.solver_name, solver_threads=self.threads,
            arrays={"interface_nodes": s.nodes, "interface_coords": s.coords,
                    "interface_triangles": s.triangles.astype(np.int64), "interface_normals": s.normals}).message()

    def solve(self, msg: Message) -> Message:
        """One load case (static) or one time step (dynamic), the interface forces in the body's own axes,
        `time` the step's end (a moving body's frame loads): a solve for a later window than the last one
        first commits the last one's state, so repeated solves of one window (coupling iterations) all start
        from the same state."""
        body = self._body()
        window = msg.fields.get("window")
        if window is not None and self.last_window is not None and window != self.last_window:
            body.commit()
        self.last_window = window
        force = np.asarray(msg["interface_force"], dtype=float)
        finite = np.isfinite(force)
        bad = np.flatnonzero(~(finite.all(axis=1) if force.ndim > 1 else finite))
        if len(bad):
            raise CommandError(f"non-finite interface force at interface node {bad[0]} (FE node "
                               f"{body.interface.nodes[bad[0]] if bad[0] < len(body.interface.nodes) else '?'}; "
                               f"{len(bad)} nodes)")
        try:
            u = body.solve_interface_load(force, float(msg.fields.get("time", 0.0)))
        except ValueError as exc:
            raise CommandError(f"fem solve: {exc}") from None
        return replies.FemSolved(reaction_total=body.reaction_total().tolist(),
                                 arrays={"interface_displacement": u}).message()

    def respond(self, msg: Message) -> Message:
        """The interface displacements answering a stack of interface loads, each on its own: the body's
        compliance, for the coupling's interface Newton step. The body's state is left as it is."""
        try:
            u = self._body().interface_response(msg["interface_forces"])
        except ValueError as exc:
            raise CommandError(f"fem respond: {exc}") from None
        return replies.FemResponse(arrays={"interface_displacements": u}).message()

    def accept(self, msg: Message) -> Message:
        self._body().commit()
        self.last_window = None
        return replies.Done().message()

    def results(self, msg: Message) -> Message:
        return replies.FemResults(results=self._body().results()).message()

    def output(self, msg: Message) -> Message:
        path = Path(msg.fields["path"] + ".vtu")
        path.parent.mkdir(parents=True, exist_ok=True)
        extra = {}
        if "wear_depth" in msg.arrays:
            # the facets' worn depth on the coupling surface (dem.wear), zero elsewhere
            depth = np.zeros(self._body().n_nodes)
            depth[np.asarray(msg.arrays["wear_depth_nodes"], dtype=np.int64)] = msg.arrays["wear_depth"]
            extra["wear_depth"] = depth
        self._body().write_vtu(path, float(msg.fields.get("time", 0.0)), extra)
        return replies.FemOutputs(files=[path.name]).message()

    def checkpoint(self, msg: Message) -> Message:
        body = self._body()
        body.commit()
        self.last_window = None
        save_npz(msg.fields["path"], body.state())
        return replies.Done().message()

    def restore(self, msg: Message) -> Message:
        body = self._body()
        body.set_state(load_npz(msg.fields["path"]))
        self.last_window = None
        return replies.Done().message()

    def _body(self) -> ElasticBody:
        if self.body is None:
            raise CommandError("fem solver got a command before init")
        return self.body
