"""The FEM solver process: answers the master's commands (init, solve, results, output)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from cosim.protocol import Message
from cosim.scene import FemSpec, build
from cosim.checkpoint import load_npz, save_npz
from cosim.transport import CommandError

from .body import ElasticBody


class FemServer:
    def __init__(self):
        self.body: ElasticBody | None = None

    def handlers(self):
        return {"init": self.init, "solve": self.solve, "results": self.results, "output": self.output,
                "checkpoint": self.checkpoint, "restore": self.restore}

    def init(self, msg: Message) -> Message:
        self.body = ElasticBody(build(FemSpec, msg.fields["fem"], "fem"))
        s = self.body.interface
        return Message("ok", {"nodes": int(self.body.n_nodes), "dofs": int(self.body.n_dofs),
                              "setup_time_s": self.body.setup_time},
                       {"interface_nodes": s.nodes, "interface_coords": s.coords,
                        "interface_triangles": s.triangles.astype(np.int64), "interface_normals": s.normals})

    def solve(self, msg: Message) -> Message:
        body = self._body()
        u = body.solve_interface_load(np.asarray(msg["interface_force"], dtype=float))
        if not np.all(np.isfinite(u)):
            raise CommandError("non-finite displacement in the FE solution")
        return Message("ok", {"reaction_total": body.reaction_total().tolist()}, {"interface_displacement": u})

    def results(self, msg: Message) -> Message:
        return Message("ok", self._body().results())

    def output(self, msg: Message) -> Message:
        path = Path(msg.fields["path"] + ".vtu")
        path.parent.mkdir(parents=True, exist_ok=True)
        self._body().write_vtu(path)
        return Message("ok", {"files": [path.name]})

    def checkpoint(self, msg: Message) -> Message:
        body = self._body()
        save_npz(msg.fields["path"], {"u": body.u, "f": body.f})
        return Message("ok")

    def restore(self, msg: Message) -> Message:
        body = self._body()
        state = load_npz(msg.fields["path"])
        body.u, body.f = np.array(state["u"]), np.array(state["f"])
        body._von_mises = None
        return Message("ok")

    def _body(self) -> ElasticBody:
        if self.body is None:
            raise CommandError("fem solver got a command before init")
        return self.body
